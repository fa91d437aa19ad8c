"""The `dexter` command: list, run, report, view and schedule flows.

Bad input (unknown flow or key, wrong type, missing folder, a file with the wrong schema) ends
with a one-line reason on stderr and exit status 2. Everything that can be checked is checked
before Prefect starts, so a typo costs milliseconds, not a server start.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from schemas.errors import InputError

EXIT_BAD_INPUT = 2


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        return args.handler(args)
    except InputError as error:
        print(f"dexter: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("dexter: interrupted; finished stages are cached and will not be redone", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)


def _interrupt(signum, frame) -> None:
    """SIGTERM, as a batch scheduler ends a job, stops a run as Ctrl-C does: its stages and its
    Prefect server shut down, and the stages that finished stay cached."""
    raise KeyboardInterrupt


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dexter", description=__doc__.split("\n\n")[0])
    verbs = parser.add_subparsers(dest="verb", required=True, metavar="VERB")

    flows = verbs.add_parser("flows", help="list the flows with one-line help")
    flows.set_defaults(handler=_flows)

    run = verbs.add_parser("run", help="run a flow into a run folder")
    run.add_argument("flow", help="flow name (see `dexter flows`)")
    _add_config_arguments(run)
    run.add_argument("--out", type=Path, help="run folder (default runs/FLOW/TIMESTAMP)")
    run.add_argument("--from", dest="from_dir", type=Path, help="re-process the recordings of this run folder")
    run.add_argument("--runner", default="local", help="local | threads | dask | dask:ADDRESS (default local)")
    run.add_argument("--workers", type=int, default=2, help="workers for threads and dask (default 2)")
    run.add_argument("--quiet", action="store_true", help="no progress bars")
    run.add_argument("--verbose", action="store_true",
                     help="Prefect's log on the console too (the run folder keeps it in logs/prefect.log)")
    run.add_argument("--verify-cache", action="store_true",
                     help="re-read cached outputs and check their digests before use (default: sizes only)")
    existing = run.add_mutually_exclusive_group()
    existing.add_argument("--resume", dest="existing", action="store_const", const="resume", default="new",
                          help="continue the run in --out (same flow and config): finished stages are not redone")
    existing.add_argument("--overwrite", dest="existing", action="store_const", const="overwrite",
                          help="empty --out first (its recordings and tables are deleted)")
    run.set_defaults(handler=_run)

    report = verbs.add_parser("report", help="rebuild report.md from the tables of a run")
    report.add_argument("dir", type=Path, help="run folder")
    report.set_defaults(handler=_report)

    view = verbs.add_parser("view", help="list a run's Rerun recordings and open the viewer if possible")
    view.add_argument("dir", type=Path, help="run folder")
    view.add_argument("--no-open", action="store_true", help="only print, never start the viewer")
    view.set_defaults(handler=_view)

    bench = verbs.add_parser("bench", help="print the performance figures (benchmarks, not tests)")
    bench.add_argument("name", nargs="?", help="one benchmark (default: all)")
    bench.add_argument("--trials", type=int, default=8, help="push-sim: trials without camera per worker")
    bench.add_argument("--camera-trials", type=int, default=1, help="push-sim: trials with camera per worker")
    bench.add_argument("--poe-trials", type=int, default=900, help="push-poe: training pushes to simulate")
    bench.add_argument("--poe-test-pushes", type=int, default=20, help="push-poe: held-out pushes predicted")
    bench.add_argument("--bandwidth-trials", type=int, default=90, help="kde-bandwidth: pushes to simulate")
    bench.add_argument("--grasp-attempts", type=int, default=10, help="grasp-sim: grasps per worker")
    bench.add_argument("--from", dest="from_dir", type=Path,
                       help="push-poe, kde-bandwidth, grasp-classify: learn from this run's tables instead")
    bench.add_argument("--save", type=Path, help="also write the figures to this JSON file")
    bench.add_argument("--against", type=Path,
                       help="print each speed beside the same row's in a file --save wrote (an earlier version's)")
    bench.set_defaults(handler=_bench)

    serve = verbs.add_parser("serve", help="serve a flow as a Prefect deployment on a cron schedule")
    serve.add_argument("flow", help="flow name")
    serve.add_argument("--cron", required=True, help='cron expression, e.g. "0 3 * * *"')
    _add_config_arguments(serve)
    serve.set_defaults(handler=_serve)
    return parser


def _add_config_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML file with config values")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override one config value (repeatable; dotted keys reach into sections)")


def _resolved_config(args) -> dict:
    from pipeline import config as configlib
    from pipeline.flows import get_flow

    spec = get_flow(args.flow)
    return configlib.to_dict(configlib.resolve(spec.config, args.config, args.overrides))


def _flows(_args) -> int:
    from pipeline.flows import FLOWS

    width = max(len(name) for name in FLOWS)
    for name, spec in sorted(FLOWS.items()):
        print(f"{name:<{width}}  {spec.help}")
    return 0


def _run(args) -> int:
    from pipeline.flows import get_flow
    from pipeline.runners import check_runner

    config = _resolved_config(args)
    check_runner(args.runner, args.workers)
    if args.from_dir is None and get_flow(args.flow).needs_from:
        raise InputError(f"flow '{args.flow}' replays recordings: give a run folder with --from DIR", source="--from")
    if args.from_dir is not None:
        if not args.from_dir.is_dir():
            raise InputError("run folder not found", source=args.from_dir, field="--from")
        check_from = get_flow(args.flow).check_from
        if check_from is None:
            raise InputError(f"flow '{args.flow}' does not re-process recordings", source="--from")
        check_from(args.from_dir)
    from pipeline.engine import run_flow

    out = run_flow(args.flow, config, args.out, args.from_dir, args.runner, args.workers,
                   show_progress=not args.quiet, existing=args.existing, verify_cache=args.verify_cache,
                   verbose=args.verbose)
    manifest = json.loads((out / "manifest.json").read_text())
    timings = manifest["timings"]
    print(f"{args.flow}: {timings['stages_run']} stages run, {timings['cache_hits']} cache hits, "
          f"{timings['wall_seconds']:.1f} s → {out}")
    print(f"report: {out / 'report.md'}   recordings: dexter view {out}")
    return 0


def _report(args) -> int:
    from pipeline.report import write_report

    print(write_report(args.dir))
    return 0


def _view(args) -> int:
    folder = args.dir / "rerun"
    if not folder.is_dir():
        raise InputError("no rerun/ folder: not a run folder", source=args.dir, field="rerun")
    files = sorted(folder.glob("*.rrd"))
    if not files:
        raise InputError("no .rrd recordings", source=folder)
    from stages.common.rerun_log import rerun_executable

    viewer = rerun_executable()
    # Files of one stage family share a recording id, so the viewer shows them as one recording.
    print(f"{viewer} {' '.join(map(str, files))}")
    mcaps = sorted((args.dir / "episodes").glob("*.mcap"))
    if mcaps:
        print(f"# the MCAP recordings open in Rerun too: {viewer} {mcaps[0]}")
    has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform == "darwin"
    if has_display and not args.no_open and shutil.which(str(viewer)):
        subprocess.Popen([str(viewer), *map(str, files)], start_new_session=True)
        print("viewer started")
    elif not args.no_open:
        print("no display here: copy the files to a machine with one, or run `rerun --serve-web FILE`")
    return 0


def _bench(args) -> int:
    from pipeline.bench import BENCHMARKS, against, load_saved, print_rows, save_rows

    if args.name is not None and args.name not in BENCHMARKS:
        raise InputError(f"unknown benchmark '{args.name}' (known: {', '.join(BENCHMARKS)})", source="bench")
    needed = "grasps.parquet" if args.name == "grasp-classify" else "push_steps.parquet"
    if args.from_dir is not None and not (args.from_dir / "tables" / needed).is_file():
        raise InputError(f"no tables/{needed}", source=args.from_dir, field="--from")
    if args.poe_test_pushes < 1:
        raise InputError("must be at least 1", source="bench", field="--poe-test-pushes")
    options = {"push-sim": dict(trials=args.trials, camera_trials=args.camera_trials),
               "push-poe": dict(poe_trials=args.poe_trials, from_dir=args.from_dir,
                                test_pushes=args.poe_test_pushes),
               "kde-bandwidth": dict(bandwidth_trials=args.bandwidth_trials, from_dir=args.from_dir),
               "track-fps": {}, "grasp-sim": dict(grasp_attempts=args.grasp_attempts),
               "grasp-classify": dict(from_dir=args.from_dir), "grasp-plan": {}}
    saved = load_saved(args.against) if args.against else {}
    figures = {}
    for name in [args.name] if args.name else list(BENCHMARKS):
        figures[name] = BENCHMARKS[name](**options[name])
        print_rows(name, against(name, figures[name], saved))
    if args.save:
        save_rows(args.save, figures)
    return 0


def _serve(args) -> int:
    config = _resolved_config(args)
    from pipeline.runners import check_cron

    check_cron(args.cron)
    if not os.environ.get("PREFECT_API_URL"):
        raise InputError("schedules need a running Prefect server: start `prefect server start` and set "
                         "PREFECT_API_URL=http://127.0.0.1:4200/api", source="PREFECT_API_URL")
    from pipeline.engine import dexter_flow

    print(f"serving {args.flow} on cron '{args.cron}' (Ctrl-C to stop)")
    dexter_flow.serve(name=args.flow, cron=args.cron,
                      parameters={"flow_name": args.flow, "config": config, "show_progress": False})
    return 0


if __name__ == "__main__":
    sys.exit(main())
