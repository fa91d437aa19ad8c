"""Whether a run may write into its `--out` folder, checked before Prefect starts.

A folder that holds files is another run's (or the user's): writing into it would mix its old
recordings with the new ones, and a later `--from` would re-process both. So a non-empty folder
is refused unless the user says what to do with it: `resume` continues a run of the same flow
and config (finished stages are cache hits), `overwrite` empties the folder first.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

from schemas.errors import InputError

MODES = ("new", "resume", "overwrite")


def prepare_run_folder(out: Path, flow: str, config: dict[str, Any], mode: str = "new",
                       from_dir: Path | None = None) -> None:
    """Check (and with `overwrite`, empty) the run folder `out`, so that a run writes only into
    an empty folder or its own.

    Args:
        config: the run's resolved config, as its manifest will hold it.
        mode: `new` (the folder must be empty or absent), `resume` (a run of the same flow and
            config) or `overwrite` (whatever is there is deleted).
        from_dir: the run folder the recordings are re-processed from, which `overwrite` must
            not delete.

    Raises:
        InputError: naming `--out`: a file, a folder that cannot be written, a non-empty folder
            in mode `new`, another flow's or config's run in mode `resume`, or the `--from`
            folder itself in mode `overwrite`.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("is a file, not a run folder", source=out, field="--out")
    if out.is_dir() and any(out.iterdir()):
        if mode == "new":
            raise InputError(f"holds {_what(out)}: give --resume to continue it or --overwrite to empty it first",
                             source=out, field="--out")
        if mode == "resume":
            _check_same_run(out, flow, config)
        else:
            if from_dir is not None and _inside(Path(from_dir), out):
                raise InputError("is the --from folder (or holds it): overwriting would delete the recordings "
                                 "to re-process", source=out, field="--out")
            _empty(out)
    _check_writable(out)


def _what(out: Path) -> str:
    manifest = _manifest(out)
    return f"a run of flow '{manifest['flow']}'" if manifest else "files of no run (no manifest.json)"


def _manifest(out: Path) -> dict | None:
    try:
        manifest = json.loads((out / "manifest.json").read_text())
    except (OSError, ValueError):
        return None
    return manifest if isinstance(manifest, dict) and "flow" in manifest else None


def _check_same_run(out: Path, flow: str, config: dict[str, Any]) -> None:
    manifest = _manifest(out)
    if manifest is None:
        raise InputError("holds files of no run (no readable manifest.json): nothing to resume", source=out,
                         field="--out")
    if manifest["flow"] != flow:
        raise InputError(f"holds a run of flow '{manifest['flow']}', not '{flow}'", source=out, field="--out")
    old, new = manifest.get("config", {}), json.loads(json.dumps(config, default=str))
    differing = sorted(key for key in set(old) | set(new) if old.get(key) != new.get(key))
    if differing:
        raise InputError(f"holds a run with another config ('{differing[0]}' differs): resume it with the same "
                         "config, or give --overwrite", source=out, field="--out")


def _inside(path: Path, folder: Path) -> bool:
    path, folder = path.resolve(), folder.resolve()
    return path == folder or folder in path.parents


def _empty(out: Path) -> None:
    for entry in out.iterdir():
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def _check_writable(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.touch()
        probe.unlink()
    except OSError as error:
        raise InputError(f"cannot be written: {error.strerror or error}", source=out, field="--out") from None
