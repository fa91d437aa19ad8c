"""The `--runner` choices: where a flow's stages run."""

from __future__ import annotations

from schemas.errors import InputError

RUNNERS = ("local", "threads", "dask", "dask:ADDRESS")


def check_runner(spec: str, workers: int) -> None:
    """Reject a runner spec or worker count before anything starts."""
    if workers < 1:
        raise InputError("must be at least 1", source="--workers")
    if spec not in ("local", "threads", "dask") and not (spec.startswith("dask:") and len(spec) > 5):
        raise InputError(f"unknown runner '{spec}' (choose from {', '.join(RUNNERS)})", source="--runner")


def check_cron(expression: str) -> None:
    """Reject a cron expression that Prefect's scheduler could not read."""
    from prefect.schedules import validate_cron_string

    try:
        validate_cron_string(expression)
    except ValueError:
        raise InputError(f"not a valid cron expression: '{expression}'", source="--cron") from None


def make_task_runner(spec: str, workers: int):
    """A Prefect task runner for `local`, `threads`, `dask` (a LocalCluster) or `dask:tcp://host:port`.

    `local` runs one stage at a time in the flow's process; `threads` runs `workers` at once in
    threads; `dask` starts `workers` single-threaded worker processes, or joins a running scheduler.
    """
    check_runner(spec, workers)
    from prefect.task_runners import ThreadPoolTaskRunner

    if spec == "local":
        return ThreadPoolTaskRunner(max_workers=1)
    if spec == "threads":
        return ThreadPoolTaskRunner(max_workers=workers)
    if spec == "dask" or spec.startswith("dask:"):
        from prefect_dask import DaskTaskRunner

        address = spec.partition(":")[2]
        if address:
            return DaskTaskRunner(address=address)
        # The scheduler's HTTP server on any free local port: on its default, 8787, it warns on the
        # console whenever another cluster (or anything) holds that port.
        return DaskTaskRunner(cluster_kwargs={"n_workers": workers, "threads_per_worker": 1,
                                              "processes": True, "dashboard_address": "127.0.0.1:0"})
