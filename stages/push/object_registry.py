"""Object models registered by name: the shapes of imported data sets.

A recording of real pushes names its objects ("mit_rect1") and carries their meshes as MCAP
attachments. Extraction registers them here, in `DEXTER_HOME/objects/`, so that every later stage
loads a registered name like a built-in one, and no table holds a path of this machine. A name is
registered once: the same mesh again is a no-op, a different mesh under a taken name an error.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from schemas.errors import InputError
from stages.common.atomic import AtomicFile
from stages.common.home import dexter_home
from stages.common.mcap_io import RecordingReader

NAME = re.compile(r"^[a-z][a-z0-9_]*$")


def registry_dir() -> Path:
    """`DEXTER_HOME/objects` (`DEXTER_HOME` defaults to the project's `.dexter/`)."""
    return dexter_home() / "objects"


def register_object(name: str, mesh_obj: bytes, mass: float, source: str | Path) -> Path:
    """Keep `mesh_obj` (Wavefront OBJ text, metres) as object `name`; returns the mesh's path.

    Raises:
        InputError: a malformed name, or `name` already registered with another mesh or mass.
    """
    if not NAME.match(name):
        raise InputError(f"'{name}' is not an object name (lower-case letters, digits, _)", source=source,
                         field="object")
    folder = registry_dir()
    mesh, info = folder / f"{name}.obj", folder / f"{name}.json"
    described = json.dumps({"mass": mass, "source": source}, sort_keys=True).encode()
    if mesh.is_file() and info.is_file():
        if mesh.read_bytes() != mesh_obj or json.loads(info.read_text())["mass"] != mass:
            raise InputError(f"object '{name}' is registered already with another mesh or mass ({mesh})",
                             source=source, field="object")
        return mesh
    for path, data in ((mesh, mesh_obj), (info, described)):  # the description last: it marks it complete
        with AtomicFile(path) as out:
            out.file.write(data)
    return mesh


def registered(name: str) -> tuple[Path, float] | None:
    """The mesh file and mass of a registered object, or None."""
    if not NAME.match(name):
        return None
    folder = registry_dir()
    info = folder / f"{name}.json"
    if not info.is_file():
        return None
    return folder / f"{name}.obj", float(json.loads(info.read_text())["mass"])


def register_recorded_objects(reader: RecordingReader) -> list[str]:
    """Register every object a recording carries: each metadata record `object/NAME` names the
    attachment holding its mesh and gives its mass. Returns the names.

    Raises:
        InputError: a record whose attachment is missing, or a name taken by another mesh.
    """
    attachments = None
    names = []
    for record, fields in sorted(reader.metadata().items()):
        if not record.startswith("object/"):
            continue
        attachments = reader.attachments() if attachments is None else attachments
        name = record.removeprefix("object/")
        if fields.get("attachment") not in attachments:
            raise InputError(f"object '{name}' names attachment '{fields.get('attachment')}', which is missing",
                             source=reader.path, field=record)
        register_object(name, attachments[fields["attachment"]][1], float(fields["mass"]), str(reader.path))
        names.append(name)
    return names
