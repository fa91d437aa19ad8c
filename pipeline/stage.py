"""Stages as cached Prefect tasks whose outputs live in a content-addressed cache.

A stage is a pure function from `stages/` with the signature
`fn(out_dir: Path, inputs: dict[str, list[Path]], **params) -> dict` (the dict is a small JSON
summary: counts, figures). It writes its files under `out_dir` using run-folder relative paths
(`episodes/…`, `tables/…`, `rerun/…`).

Its cache key is the SHA-256 of the stage name, the digest of the stage's code (see `codehash`),
the canonical JSON of its parameters and the content digests of its input files (never their
paths). Prefect caches the task's result under that key; the files themselves go to
`<cache>/<stage>/<key>/`, written to a temporary folder and renamed when complete, so an interrupted
stage leaves nothing half-written, and a run folder anywhere can be filled from the cache by links.
Since a run file and its cache object are one file, a run file damaged in place damages the cache:
a hit is served only if every file still has its recorded size (and, when asked, its digest), and
is computed again otherwise.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import shutil
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from pipeline.codehash import code_digest
from stages.common.atomic import process_alive, temporary_beside
from stages.common.digests import file_digest


@dataclass(frozen=True)
class StageCall:
    """One invocation of a stage function: what to run, with what, and the key that names it."""

    stage: str
    function: str  # "module:qualname", importable in any worker process
    params: dict[str, Any]
    inputs: dict[str, list[str]]
    key: str


PARTIAL = ".partial-"  # a stage's scratch folder: KEY.partial-HOST-PID


def function_path(fn: Callable) -> str:
    """The importable name of a module-level function."""
    return f"{fn.__module__}:{fn.__qualname__}"


def make_call(stage: str, fn: Callable, params: dict[str, Any], inputs: dict[str, list[Path]],
              digests: dict[str, str]) -> StageCall:
    """Name a stage invocation by its cache key.

    Args:
        stage: stage name as shown in the manifest (`simulate`, `simulate[3]`, `extract`).
        fn: the stage function.
        params: JSON-ready parameters (the part of the config this stage reads).
        inputs: input files by role.
        digests: content digests of input files, by absolute path.
    """
    paths = {role: [str(Path(p).resolve()) for p in files] for role, files in inputs.items()}
    missing = [p for files in paths.values() for p in files if p not in digests]
    if missing:
        raise KeyError(f"no content digest for input {missing[0]}")
    hashed_inputs = {role: [digests[p] for p in files] for role, files in paths.items()}
    material = json.dumps(
        {"stage": stage.split("[")[0], "function": function_path(fn), "code": code_digest(fn.__module__),
         "params": params, "inputs": hashed_inputs},
        sort_keys=True, default=str,
    )
    key = hashlib.sha256(material.encode()).hexdigest()
    return StageCall(stage, function_path(fn), params, paths, key)


def object_dir(cache_root: Path, call: StageCall) -> Path:
    """Where the outputs of `call` live in the cache."""
    return Path(cache_root) / call.stage.split("[")[0] / call.key


def execute(call: StageCall, cache_root: str) -> dict[str, Any]:
    """Run a stage into its cache folder (the body of the Prefect task).

    Returns:
        `{"key", "files": {relative path: sha256}, "summary", "seconds"}`, plus `"reused": True`
        when the outputs were already complete in the cache; JSON-serialisable so Prefect can
        persist it as the cached result.
    """
    final = object_dir(Path(cache_root), call)
    done_marker = final / ".complete.json"
    if done_marker.is_file():  # outputs survived while Prefect's result did not (e.g. a killed run)
        survived = _completed_result(done_marker, call.key)
        if survived is not None:
            return {**survived, "reused": True}
        discard(Path(cache_root), call)  # a damaged marker vouches for nothing: compute again
    scratch = final.with_name(f"{call.key}{PARTIAL}{socket.gethostname()}-{os.getpid()}")
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir(parents=True)
    module_name, _, qualname = call.function.partition(":")
    fn = getattr(importlib.import_module(module_name), qualname)
    started = time.perf_counter()
    try:
        summary = fn(scratch, {role: [Path(p) for p in files] for role, files in call.inputs.items()},
                     **call.params) or {}
    except BaseException:
        shutil.rmtree(scratch, ignore_errors=True)
        raise
    files, sizes = {}, {}
    for path in sorted(scratch.rglob("*")):
        if path.is_file():
            files[str(path.relative_to(scratch))] = file_digest(path)
            sizes[str(path.relative_to(scratch))] = path.stat().st_size
            path.chmod(0o444)  # cache objects are shared by links: nobody edits them in place
    result = {"key": call.key, "files": files, "sizes": sizes, "summary": summary,
              "seconds": round(time.perf_counter() - started, 4)}
    (scratch / ".complete.json").write_text(json.dumps(result, sort_keys=True))
    try:
        os.replace(scratch, final)
    except OSError:  # another worker finished the same key first; its outputs are identical
        shutil.rmtree(scratch, ignore_errors=True)
    return result


def _completed_result(marker: Path, key: str) -> dict[str, Any] | None:
    """The result a `.complete.json` recorded, or None when it is not one `execute` wrote for `key`."""
    try:
        result = json.loads(marker.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    fields_ok = isinstance(result, dict) and result.get("key") == key and \
        all(isinstance(result.get(name), dict) for name in ("files", "sizes", "summary"))
    return result if fields_ok else None


def outputs_intact(cache_root: Path, call: StageCall, result: dict[str, Any], verify: bool = False) -> bool:
    """True when every file of a cached result is still in the cache folder with its recorded
    size, and with `verify` its recorded digest (a full read of every file)."""
    folder = object_dir(cache_root, call)
    sizes = result.get("sizes", {})
    for rel, digest in result["files"].items():
        path = folder / rel
        if not path.is_file() or (rel in sizes and path.stat().st_size != sizes[rel]):
            return False
        if verify and file_digest(path) != digest:
            return False
    return True


def discard(cache_root: Path, call: StageCall) -> None:
    """Remove a stage's cache object (a damaged one), so that the stage is computed again."""
    folder = object_dir(cache_root, call)
    doomed = folder.with_name(f"{call.key}.discarded-{os.getpid()}")
    try:
        os.replace(folder, doomed)
    except FileNotFoundError:
        return
    shutil.rmtree(doomed, ignore_errors=True)


def sweep_partials(cache_root: Path) -> int:
    """Remove the scratch folders of stages whose process on this host has died (killed runs);
    returns how many. Another host's, and a live process's, are left alone."""
    prefix = f"{PARTIAL}{socket.gethostname()}-"
    swept = 0
    for scratch in Path(cache_root).glob(f"*/*{prefix}*"):
        pid = scratch.name.rpartition("-")[2]
        if pid.isdigit() and not process_alive(int(pid)):
            shutil.rmtree(scratch, ignore_errors=True)
            swept += 1
    return swept


def materialise(cache_root: Path, call: StageCall, result: dict[str, Any], run_dir: Path) -> list[Path]:
    """Place a stage's outputs into the run folder by hard link (copy across file systems).

    Each file is linked to a temporary name and renamed over the target, so a reader never sees a
    half-written file.
    """
    folder = object_dir(cache_root, call)
    placed = []
    for rel, digest in result["files"].items():
        target = run_dir / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        if not (target.is_file() and target.stat().st_size == (folder / rel).stat().st_size
                and os.path.samefile(target, folder / rel)):
            temporary = temporary_beside(target)
            try:
                os.link(folder / rel, temporary)
            except OSError:
                shutil.copy2(folder / rel, temporary)
            os.replace(temporary, target)
        placed.append(target)
    return placed
