"""Fitted models as files: a joblib pickle and beside it `NAME.joblib.json`, saying what it holds.

A joblib file is code: loading one runs whatever it was made to run. So a model file is loaded
only when its sidecar names its class and the file still has the digest recorded there, signed
with the key of this Dexter home (`DEXTER_HOME/model-key`, made on first use and readable only
by its owner): a file this home's Dexter wrote, unchanged since. Anyone can write a digest beside
a file, but not its signature. Other files load only when the user says they trust them. The
sidecar also records the versions of Dexter and of the libraries whose objects the pickle holds,
since a pickle loads reliably only under the versions that wrote it.
"""

from __future__ import annotations

import hmac
import json
import os
import secrets
from importlib import metadata
from pathlib import Path
from typing import Any

import joblib

from schemas.errors import InputError
from stages.common.atomic import AtomicFile, temporary_beside
from stages.common.digests import file_digest
from stages.common.home import dexter_home

SIDECAR = ".json"  # `models/x.joblib` is described by `models/x.joblib.json`
PICKLED_LIBRARIES = ("dexter", "numpy", "scipy", "scikit-learn", "hmmlearn")  # whose versions a sidecar records


def save_model(model: Any, path: Path) -> Path:
    """Write `model` to `path` (joblib) and its sidecar, each atomically; returns `path`."""
    path = Path(path)
    with AtomicFile(path) as out:
        joblib.dump(model, out.file)
    kind = type(model)
    digest = file_digest(path)
    description = {"class": f"{kind.__module__}.{kind.__qualname__}", "sha256": digest, "signature": signature(digest),
                   "format": "joblib", "versions": library_versions()}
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
    """Raise an `InputError` naming `path` unless it is a model file this Dexter home wrote,
    unchanged since: it exists, its sidecar does, the file has the digest the sidecar records, and
    the sidecar's signature of that digest is this home's."""
    if not path.is_file():
        raise InputError("model file not found", source=path, field="model")
    trust = "A joblib file is code; load it only if you trust it (--set trust_model=true)"
    try:
        sidecar = json.loads(sidecar_of(path).read_text())
        recorded, signed = str(sidecar["sha256"]), str(sidecar.get("signature", ""))
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise InputError(f"no {sidecar_of(path).name} beside it: not a model file Dexter wrote. {trust}",
                         source=path, field="model") from None
    if recorded != file_digest(path):
        raise InputError(f"changed since Dexter wrote it (its digest differs from its sidecar's). {trust}",
                         source=path, field="model")
    if not hmac.compare_digest(signed, signature(recorded)):
        raise InputError(f"its sidecar is not signed by this Dexter home ({dexter_home()}): written elsewhere or "
                         f"forged. {trust}", source=path, field="model")


def signature(digest: str) -> str:
    """This home's HMAC-SHA256 of a model file's digest."""
    return hmac.new(_model_key(), digest.encode(), "sha256").hexdigest()


def _model_key() -> bytes:
    """This home's secret signing key, made on first use: written whole beside its place and linked
    there, so that runs starting at once agree on one key."""
    path = dexter_home() / "model-key"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = temporary_beside(path)
        descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(descriptor, "wb") as out:
            out.write(secrets.token_bytes(32))
        try:
            os.link(temporary, path)
        except FileExistsError:  # another run made it first: its key stands
            pass
        finally:
            temporary.unlink()
    return path.read_bytes()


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
