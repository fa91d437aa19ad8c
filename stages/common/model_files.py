"""Fitted models as files: a joblib pickle and beside it `NAME.joblib.json`, saying what it holds.

A joblib file is code: loading one runs whatever it was made to run. So a model file is loaded
only when its sidecar names its class and the file still has the digest recorded there (a file
Dexter wrote, unchanged since), or when the user says they trust it. The sidecar also records the
versions of Dexter and of the libraries whose objects the pickle holds, since a pickle loads
reliably only under the versions that wrote it.
"""

from __future__ import annotations

import json
from importlib import metadata
from pathlib import Path
from typing import Any

import joblib

from schemas.errors import InputError
from stages.common.atomic import AtomicFile
from stages.common.digests import file_digest

SIDECAR = ".json"  # `models/x.joblib` is described by `models/x.joblib.json`
PICKLED_LIBRARIES = ("dexter", "numpy", "scipy", "scikit-learn", "hmmlearn")  # whose versions a sidecar records


def save_model(model: Any, path: Path) -> Path:
    """Write `model` to `path` (joblib) and its sidecar, each atomically; returns `path`."""
    path = Path(path)
    with AtomicFile(path) as out:
        joblib.dump(model, out.file)
    kind = type(model)
    description = {"class": f"{kind.__module__}.{kind.__qualname__}", "sha256": file_digest(path), "format": "joblib",
                   "versions": library_versions()}
    with AtomicFile(sidecar_of(path)) as out:
        out.file.write((json.dumps(description, indent=2) + "\n").encode())
    return path


def load_model(path: Path, trust: bool = False, expected: type | tuple[type, ...] = object) -> Any:
    """The model in `path`, of class `expected`.

    Args:
        trust: load a file without a matching sidecar too (one made elsewhere): only for files
            whose origin the user knows, since unpickling can run any code.

    Raises:
        InputError: naming the file: no sidecar or another digest than it records (without
            `trust`), a file that does not unpickle, or a model of another class.
    """
    path = Path(path)
    if not trust:
        check_model_file(path)
    elif not path.is_file():
        raise InputError("model file not found", source=path, field="model")
    try:
        model = joblib.load(path)
    except Exception as error:  # unpickling a foreign file raises whatever it raises
        raise InputError(f"cannot load the model ({type(error).__name__}: {error})", source=path,
                         field="model") from None
    if not isinstance(model, expected):
        raise InputError(f"holds a {type(model).__name__}, not the model asked for", source=path, field="model")
    return model


def check_model_file(path: Path) -> None:
    """Raise an `InputError` naming `path` unless it is a model file Dexter wrote, unchanged since:
    it exists, its sidecar does, and the file has the digest the sidecar records."""
    if not path.is_file():
        raise InputError("model file not found", source=path, field="model")
    try:
        recorded = json.loads(sidecar_of(path).read_text())["sha256"]
    except (OSError, ValueError, KeyError, TypeError):
        raise InputError(f"no {sidecar_of(path).name} beside it: not a model file Dexter wrote. A joblib file is "
                         "code; load it only if you trust it (--set trust_model=true)", source=path,
                         field="model") from None
    if recorded != file_digest(path):
        raise InputError("changed since Dexter wrote it (its digest differs from its sidecar's); load it only if "
                         "you trust it (--set trust_model=true)", source=path, field="model")


def library_versions() -> dict[str, str]:
    """The installed versions of `PICKLED_LIBRARIES` (those installed)."""
    versions = {}
    for name in PICKLED_LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return versions


def sidecar_of(path: Path) -> Path:
    return Path(path).with_name(Path(path).name + SIDECAR)
