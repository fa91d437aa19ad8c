"""The run folder of one flow run: its layout, its manifest and the stages it runs.

A flow body asks its `RunContext` to `submit` stages and `wait` for them; the context turns each
into a cached Prefect task (see `pipeline.stage`), links the outputs into the run folder, and keeps
`manifest.json` up to date after every stage, so an interrupted run still says what it finished.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from prefect import task
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from pipeline import stage as stagelib
from pipeline.home import PROJECT_ROOT, cache_dir
from stages.common.atomic import AtomicFile, sweep_temporaries

RUN_FOLDERS = ("episodes", "tables", "models", "rerun", "figures")


def _cache_key(_context, parameters: dict[str, Any]) -> str:
    # A cached result is only valid next to its object store, so the store is part of the key.
    return hashlib.sha256(f"{parameters['call'].key}:{parameters['cache_root']}".encode()).hexdigest()


@task(cache_key_fn=_cache_key, persist_result=True, result_serializer="json")
def stage_task(call: stagelib.StageCall, cache_root: str) -> dict[str, Any]:
    """Prefect task around `pipeline.stage.execute`; its cache key is the call's key."""
    return stagelib.execute(call, cache_root)


@dataclass
class Handle:
    """A submitted stage: the call and its Prefect future."""

    call: stagelib.StageCall
    future: Any
    submitted: float = field(default_factory=time.perf_counter)


class RunContext:
    """Everything a flow body needs: the run folder, the digests of known files, the manifest."""

    def __init__(self, flow: str, out_dir: Path, config: dict[str, Any], runner: str,
                 from_dir: Path | None = None, show_progress: bool = True, verify_cache: bool = False):
        self.flow = flow
        self.out = Path(out_dir).resolve()
        self.from_dir = from_dir
        self.cache_root = cache_dir()
        self.show_progress = show_progress
        self.verify_cache = verify_cache
        stagelib.sweep_partials(self.cache_root)
        sweep_temporaries(self.out)  # a killed run's half-written files, on --resume
        self.digests: dict[str, str] = {}
        for folder in RUN_FOLDERS:
            (self.out / folder).mkdir(parents=True, exist_ok=True)
        self.manifest: dict[str, Any] = {
            "flow": flow,
            "config": config,
            "runner": runner,
            "from": str(from_dir) if from_dir else None,
            "code_version": code_version(),
            "started": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "stages": {},
        }
        self._started = time.perf_counter()
        self.write_manifest()

    def digest_files(self, paths: list[Path]) -> list[Path]:
        """Register files that come from outside the run (e.g. `--from` recordings) by content."""
        resolved = [Path(p).resolve() for p in paths]
        for path in resolved:
            if str(path) not in self.digests:
                self.digests[str(path)] = stagelib.file_digest(path)
        return resolved

    def submit(self, stage: str, fn: Callable, params: dict[str, Any] | None = None,
               inputs: dict[str, list[Path]] | None = None) -> Handle:
        """Submit a stage to the flow's task runner; a stage with a known key is a cache hit."""
        call = stagelib.make_call(stage, fn, params or {}, inputs or {}, self.digests)
        named = stage_task.with_options(name=stage.split("[")[0], task_run_name=stage)
        return Handle(call, named.submit(call, str(self.cache_root)))

    def wait(self, handles: list[Handle], label: str | None = None) -> list[dict[str, Path]]:
        """Wait for stages in turn, place their outputs in the run folder and record each in the
        manifest as it is placed, so that a run stopped in the middle lists what it finished.

        Returns:
            For each handle, its outputs as `{relative path: absolute path in the run folder}`.
        """
        results = [None] * len(handles)
        with self._progress(label or handles[0].call.stage.split("[")[0], len(handles)) as bar:
            for index, handle in enumerate(handles):
                results[index] = self._finish(handle)
                self.write_manifest()
                bar()
        return results

    def run(self, stage: str, fn: Callable, params: dict[str, Any] | None = None,
            inputs: dict[str, list[Path]] | None = None) -> dict[str, Path]:
        """Submit one stage and wait for it."""
        return self.wait([self.submit(stage, fn, params, inputs)], label=stage)[0]

    def _finish(self, handle: Handle) -> dict[str, Path]:
        state = handle.future.wait() or handle.future.state
        result = handle.future.result()
        cached = state.name == "Cached" or result.get("reused", False)
        if not stagelib.outputs_intact(self.cache_root, handle.call, result, self.verify_cache):
            # The cache folder was cleaned while Prefect kept the result, or a file was damaged in
            # place (a run file is its cache object): compute again.
            stagelib.discard(self.cache_root, handle.call)
            retry = stage_task.with_options(name=handle.call.stage, refresh_cache=True)
            result = retry.submit(handle.call, str(self.cache_root)).result()
            cached = False
        placed = stagelib.materialise(self.cache_root, handle.call, result, self.out)
        outputs, digests = {}, {}
        for path, digest in zip(placed, result["files"].values()):
            self.digests[str(path)] = digest
            outputs[str(path.relative_to(self.out))] = path
            digests[str(path.relative_to(self.out))] = digest
        self.manifest["stages"][handle.call.stage] = {
            "key": handle.call.key,
            "cache_hit": cached,
            "seconds": round(time.perf_counter() - handle.submitted, 4),
            "compute_seconds": result["seconds"],
            "outputs": sorted(outputs),
            "digests": dict(sorted(digests.items())),  # SHA-256 of each output: `dexter report` checks its tables
            "summary": result["summary"],
        }
        return outputs

    def _progress(self, label: str, total: int):
        return _ProgressBar(label, total, enabled=self.show_progress)

    def write_manifest(self) -> None:
        """Write `manifest.json` atomically with the stages finished so far."""
        stages = self.manifest["stages"].values()
        self.manifest["timings"] = {
            "wall_seconds": round(time.perf_counter() - self._started, 3),
            "stage_seconds": round(sum(s["seconds"] for s in stages), 3),
            "cache_hits": sum(s["cache_hit"] for s in stages),
            "stages_run": sum(not s["cache_hit"] for s in stages),
        }
        write_json_atomic(self.out / "manifest.json", self.manifest)


class _ProgressBar:
    """A rich progress bar over a group of stages, silent when disabled."""

    def __init__(self, label: str, total: int, enabled: bool):
        self.label, self.total, self.enabled = label, total, enabled

    def __enter__(self):
        if not self.enabled:
            return lambda: None
        self._progress = Progress(TextColumn("{task.description:<12}"), BarColumn(), MofNCompleteColumn(),
                                  TimeElapsedColumn(), transient=False)
        self._progress.start()
        task_id = self._progress.add_task(self.label, total=self.total)
        return lambda: self._progress.advance(task_id)

    def __exit__(self, *exc):
        if self.enabled:
            self._progress.stop()


def write_json_atomic(path: Path, payload: Any) -> None:
    """Write JSON to a temporary file beside `path`, then rename it over `path`."""
    with AtomicFile(path) as out:
        out.file.write((json.dumps(payload, indent=2, default=str) + "\n").encode())


def code_version() -> str:
    """The git commit of the project (with `+dirty` for local edits), or `unknown` outside git."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=PROJECT_ROOT,
                                capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=PROJECT_ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("+dirty" if dirty else "")
