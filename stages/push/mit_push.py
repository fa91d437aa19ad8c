"""Files of the MIT pushing data set (Yu, Bauza, Fazeli and Rodriguez, IROS 2016), as Dexter reads them.

Each HDF5 file is one push of a flat object over a surface by a cylindrical tip: `object_pose` and
`tip_pose` rows of (unix time s, x m, y m, yaw rad) from motion capture, and `ft_wrench` rows of
(time, fx N, fy N, torque N·m) at the tip. The file name carries the push: surface, shape,
acceleration `a`, velocity `v` (mm/s), contact parameter `i`, side/position `s` and angle `t` (rad).
A file that cannot be read, or whose data sets do not have that form, is an `InputError` naming the
file and the data set. So is a pose that jumps between two consecutive samples further than a
pushed object or the tip can move (`MAX_JUMP`, `MAX_TURN`): HDF5 keeps no checksum of its data,
and a damaged sample is otherwise imported as a real motion.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from schemas.errors import InputError

FILE_NAME = re.compile(r"^motion_surface=(?P<surface>[a-z0-9]+)_shape=(?P<shape>[a-z0-9]+)_a=(?P<a>[-0-9.e]+)"
                       r"_v=(?P<v>[-0-9.e]+)_i=(?P<i>[-0-9.e]+)_s=(?P<s>[-0-9.e]+)_t=(?P<t>[-0-9.e]+)\.h5$")
DATA_SETS = ("object_pose", "tip_pose", "ft_wrench")
# Between two consecutive motion-capture samples no push of the data set moves more than 1 mm or
# turns more than 0.02 rad; twenty times that is a damaged sample, not a motion.
MAX_JUMP = 0.02  # m
MAX_TURN = 0.3  # rad
TIP_RADIUS = 0.0047
"""m: the pushing tip's radius (the data set's `tip.obj`)."""


@dataclass(frozen=True)
class MitPush:
    """One push as recorded, its rows in time order."""

    path: Path
    surface: str
    shape: str
    params: dict[str, float]  # a, v (mm/s), i, s, t (rad), from the file name
    object_pose: np.ndarray  # (N, 4): unix time s, x m, y m, yaw rad
    tip_pose: np.ndarray  # (M, 4): the same for the tip
    wrench: np.ndarray  # (K, 4): unix time s, fx N, fy N, torque N·m
    reordered: int  # rows whose stamp went back in the file, put in time order here


def parse_name(path: Path) -> dict:
    """Surface, shape and the push parameters from a file name.

    Raises:
        InputError: a name not of the data set's form.
    """
    match = FILE_NAME.match(Path(path).name)
    if match is None:
        raise InputError("not a push file name of the form motion_surface=S_shape=S_a=A_v=V_i=I_s=S_t=T.h5",
                         source=path, field="file name")
    fields = match.groupdict()
    try:
        params = {key: float(fields[key]) for key in ("a", "v", "i", "s", "t")}
    except ValueError as error:
        raise InputError(f"a push parameter is not a number ({error})", source=path, field="file name") from None
    return {"surface": fields["surface"], "shape": fields["shape"], "params": params}


def read_mit_push(path: str | Path) -> MitPush:
    """One push file, checked: three data sets of at least two finite rows of four columns, the
    tip seen while the object is.

    Raises:
        InputError: naming the file and the data set at fault.
    """
    path = Path(path)
    name = parse_name(path)
    arrays, reordered = {}, 0
    try:
        with h5py.File(path, "r") as file:
            for key in DATA_SETS:
                if key not in file:
                    raise InputError(f"no data set '{key}' (has: {', '.join(sorted(file)) or 'none'})",
                                     source=path, field=key)
                rows = np.asarray(file[key][()], dtype=float)
                if rows.ndim != 2 or rows.shape[1] != 4 or len(rows) < 2:
                    raise InputError(f"expected rows of (time, x, y, yaw), at least two; got shape {rows.shape}",
                                     source=path, field=key)
                if not np.isfinite(rows).all():
                    raise InputError("holds NaN or infinite values", source=path, field=key)
                order = np.argsort(rows[:, 0], kind="stable")
                reordered += int((order != np.arange(len(rows))).sum()) if key == "object_pose" else 0
                arrays[key] = rows[order]
                if key != "ft_wrench":
                    _check_continuous(arrays[key], path, key)
    except OSError as error:  # not HDF5, truncated, or unreadable
        raise InputError(f"not a readable HDF5 file ({error})", source=path) from None
    objects, tip = arrays["object_pose"], arrays["tip_pose"]
    if tip[0, 0] > objects[-1, 0] or tip[-1, 0] < objects[0, 0]:
        raise InputError("the tip's time stamps do not overlap the object's", source=path, field="tip_pose")
    return MitPush(path, name["surface"], name["shape"], name["params"], objects, tip, arrays["ft_wrench"], reordered)


def _check_continuous(rows: np.ndarray, path: Path, key: str) -> None:
    """Refuse a pose track (time-ordered rows) that jumps between consecutive samples."""
    jumps = np.linalg.norm(np.diff(rows[:, 1:3], axis=0), axis=1)
    turns = np.abs(np.angle(np.exp(1j * np.diff(rows[:, 3]))))
    for values, limit, unit in ((jumps, MAX_JUMP, "m"), (turns, MAX_TURN, "rad")):
        if values.max() > limit:
            row = int(values.argmax())
            raise InputError(f"moves {values[row]:.3g} {unit} between rows {row} and {row + 1}, more than "
                             f"{limit:g} {unit}: a damaged sample", source=path, field=key)


def tip_at(push: MitPush, times: np.ndarray) -> np.ndarray:
    """(len(times), 2) the tip's x, y at `times`, linearly interpolated (held at the ends)."""
    return np.column_stack([np.interp(times, push.tip_pose[:, 0], push.tip_pose[:, k]) for k in (1, 2)])


def outline_distance(points: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """(N,) distance of each 2-D point to a closed polygon `outline` (V, 2), m."""
    start, end = outline, np.roll(outline, -1, axis=0)
    edge = end - start
    length2 = np.maximum((edge**2).sum(axis=1), 1e-18)
    offset = points[:, None, :] - start[None]
    along = np.clip((offset * edge[None]).sum(axis=2) / length2, 0.0, 1.0)
    nearest = start[None] + along[..., None] * edge[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)


def tip_in_object(push: MitPush, turn: float = 0.0) -> np.ndarray:
    """(N, 2) the tip at the object's time stamps, in the object's frame turned by `turn` (rad)."""
    tip = tip_at(push, push.object_pose[:, 0])
    offset = tip - push.object_pose[:, 1:3]
    angle = push.object_pose[:, 3] + turn
    cos, sin = np.cos(angle), np.sin(angle)
    return np.column_stack([cos * offset[:, 0] + sin * offset[:, 1], -sin * offset[:, 0] + cos * offset[:, 1]])


def outline_turn(pushes: list[MitPush], outline: np.ndarray, tip_radius: float = TIP_RADIUS,
                 margin: float = 0.002) -> int:
    """Quarter turns (0–3) that take a shape's outline into the motion capture's object frame.

    Meshes redistributed with the data set do not all share the motion capture's axes (an
    ellipse's long axis along x where the capture has it along y). The tip touches the object in
    every push, so the right turn is the one whose outline the tip comes closest to: per push the
    10th percentile of the tip's gap, over the pushes its median. A turn wins only by `margin` (m),
    so a symmetric shape stays as it is.
    """
    gaps = [float(np.median([np.percentile(outline_distance(tip_in_object(push, k * np.pi / 2), outline), 10)
                             for push in pushes])) - tip_radius for k in range(4)]
    best = next(k for k in range(4) if gaps[k] <= min(gaps) + 1e-4)  # of turns alike, the smallest
    return best if gaps[best] < gaps[0] - margin else 0


@dataclass(frozen=True)
class MitPushFiles:
    """What an import reads from a data set folder."""

    pushes: list[Path]  # the readable push files, each in its data set's folder
    meshes: list[Path]  # each shape's SHAPE.obj and, where there is one, its outline SHAPE_ext.npy
    skipped: dict[str, str]  # unreadable file → why, when the user asked to skip them


def scan_mit_push(folder: str | Path, skip_bad: bool = False) -> MitPushFiles:
    """The push files under `folder` (its sub-folders are the data sets: `train/`, `test_butter/`, …),
    each read and checked, and the meshes of their shapes in `folder/obj/`.

    Raises:
        InputError: no folder or no push file; an unreadable file unless `skip_bad`; a shape without mesh.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("data set folder not found", source=folder, field="path")
    files = sorted(folder.glob("*.h5")) + sorted(folder.glob("*/*.h5"))
    if not files:
        raise InputError("no push files (*.h5) in the folder or its sub-folders", source=folder, field="path")
    pushes, skipped, shapes = [], {}, set()
    for path in files:
        try:
            shapes.add(read_mit_push(path).shape)
        except InputError as error:
            if not skip_bad:
                raise InputError(f"{error.reason}; skip such files with --set skip_bad=true", source=error.source,
                                 field=error.field) from None
            skipped[str(path.relative_to(folder))] = error.reason
            continue
        pushes.append(path)
    if not pushes:
        raise InputError("every push file was skipped as unreadable", source=folder, field="path")
    meshes = []
    for shape in sorted(shapes):
        mesh = folder / "obj" / f"{shape}.obj"
        if not mesh.is_file():
            raise InputError(f"no mesh for shape '{shape}'", source=mesh, field="shape")
        outline = mesh.with_name(f"{shape}_ext.npy")
        meshes += [mesh, outline] if outline.is_file() else [mesh]
    return MitPushFiles(pushes, meshes, skipped)
