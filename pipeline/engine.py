"""Running a flow: one Prefect flow that opens a run folder and calls the Dexter flow's body.

A single module-level Prefect flow (`dexter_flow`) serves every Dexter flow, so deployments made by
`dexter serve` can load it by its entry point; the Dexter flow's name is a parameter and the run's
name in Prefect.
"""

from __future__ import annotations

import contextlib
import datetime
import logging
from pathlib import Path
from typing import Any

from pipeline import config as configlib
from pipeline.flows import get_flow
from pipeline.home import configure_prefect
from pipeline.prefect_server import flow_server
from pipeline.run_folder import prepare_run_folder

configure_prefect()

from prefect import flow  # noqa: E402

from pipeline.run import RunContext  # noqa: E402
from pipeline.runners import make_task_runner  # noqa: E402


def default_out_dir(flow_name: str) -> Path:
    """`runs/<flow>/<UTC timestamp>` under the working directory."""
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%d-%H%M%S")
    return Path("runs") / flow_name / stamp


@flow(name="dexter", flow_run_name="{flow_name}", validate_parameters=False, log_prints=False)
def dexter_flow(flow_name: str, config: dict[str, Any], out: str | None = None, from_dir: str | None = None,
                runner: str = "local", show_progress: bool = True, verify_cache: bool = False) -> str:
    """Run the Dexter flow `flow_name` with a resolved config; returns the run folder."""
    from pipeline.report import write_report

    spec = get_flow(flow_name)
    typed = configlib.resolve_dict(spec.config, config)
    out_dir = Path(out) if out else default_out_dir(flow_name)
    ctx = RunContext(flow_name, out_dir, configlib.to_dict(typed), runner,
                     Path(from_dir).resolve() if from_dir else None, show_progress, verify_cache)
    spec.load_body()(ctx, typed)
    ctx.write_manifest()
    write_report(ctx.out)
    return str(ctx.out)


def run_flow(flow_name: str, config: dict[str, Any], out: Path | None = None, from_dir: Path | None = None,
             runner: str = "local", workers: int = 2, show_progress: bool = True, existing: str = "new",
             verify_cache: bool = False, verbose: bool = False) -> Path:
    """Run a flow on the chosen runner; returns the run folder.

    Args:
        existing: what to do with a run folder that holds files (`pipeline.run_folder`): `new`
            refuses it, `resume` continues a run of the same flow and config, `overwrite`
            empties it first.
        verify_cache: re-read every cached output and check its digest before using it (by
            default only its size is checked).
        verbose: show Prefect's log on the console too; it is always kept in the run folder's
            `logs/prefect.log`.
    """
    out = Path(out) if out else default_out_dir(flow_name)
    resolved = configlib.to_dict(configlib.resolve_dict(get_flow(flow_name).config, config, validate=False))
    prepare_run_folder(out, flow_name, resolved, existing, from_dir)
    task_runner = make_task_runner(runner, workers)
    with _prefect_log_in(out / "logs", verbose), flow_server(runner):
        result = dexter_flow.with_options(task_runner=task_runner)(
            flow_name, config, str(out), str(from_dir) if from_dir else None, runner,
            show_progress, verify_cache)
    return Path(result)


class _LogFile(logging.FileHandler):
    """A log file (and its folder) made only when there is something to log."""

    def __init__(self, path: Path):
        super().__init__(path, encoding="utf-8", delay=True)
        self.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))

    def _open(self):
        Path(self.baseFilename).parent.mkdir(parents=True, exist_ok=True)
        return super()._open()


QUIETED = ("prefect", "distributed")  # loggers kept off the console unless verbose


class _NotPrefect(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not record.name.startswith(QUIETED)


@contextlib.contextmanager
def _prefect_log_in(folder: Path, verbose: bool):
    """Prefect's log of a run (a failed stage's traceback among it) goes to `folder/prefect.log`;
    Prefect's and the Dask runner's records reach the console only if `verbose`: bad input found
    inside a stage reaches the user as the CLI's one line, not after a screen of Prefect's
    traceback, and a Dask run does not open with a page of its scheduler's start-up."""
    from prefect.logging.configuration import PROCESS_LOGGING_CONFIG, setup_logging

    if not PROCESS_LOGGING_CONFIG:
        setup_logging()  # now, so that the flow's own set-up only adds to it
    log_file, quiet = _LogFile(folder / "prefect.log"), _NotPrefect()
    logging.getLogger("prefect").addHandler(log_file)
    consoles = [] if verbose else list(logging.getLogger().handlers)
    for handler in consoles:
        handler.addFilter(quiet)
    try:
        yield
    finally:
        for handler in consoles:
            handler.removeFilter(quiet)
        logging.getLogger("prefect").removeHandler(log_file)
        log_file.close()
