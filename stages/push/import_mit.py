"""Stage `import-mit-push`: the pushes of the MIT pushing data set as Dexter push recordings.

Each data set folder (`train/`, `test_butter/`, …) becomes `episodes/mit-push-FOLDER.mcap`, every
push a trial on the channels the simulator records, so extraction, the forward models and the
Rerun views read it unchanged:
- `/object/pose` and `/object/pose_true`: the motion capture, which is both what the robot saw and
  the best truth there is;
- `/finger/pose`: the tip, interpolated to the object's time stamps, which every sample keeps;
- `/push/contact`: the tip within `CONTACT_TOLERANCE` of the shape's outline;
- `/push/plan`: the straight push from the tip's first to its last position.
Planar poses become SE(3) poses: z puts the shape's bottom on the surface, roll and pitch are zero.
The shapes' meshes, turned into the motion capture's object frame where the data set's mesh has
other axes (`outline_turn`), travel in the recording as attachments `objects/mit_SHAPE.obj`; the trials
name them `mit_SHAPE`; extraction registers them (`stages.push.object_registry`). The files give
no mass, so the shapes get the default one. The tip's force/torque is not imported: no stage uses
it yet.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

from schemas.errors import InputError
from stages.common.mcap_io import RecordingWriter
from stages.push.mit_push import (TIP_RADIUS, MitPush, outline_distance, outline_turn, read_mit_push, tip_at,
                                   tip_in_object)
from stages.push.object_files import DEFAULT_MASS, read_obj
from stages.push.simulate import TRIAL_WINDOW_NS

FAMILY = "mit-push"
CONTACT_TOLERANCE = 0.002
"""m beyond the tip's radius still counted as touching: the motion capture's noise and the
meshes' own error (pushes that move the object keep a gap of up to about 1.5 mm)."""


def object_name(shape: str) -> str:
    """The registered name of a data set shape."""
    return f"mit_{shape}"


def import_mit_push(out_dir: Path, inputs: dict, *, datasets: list[str], skipped: list[str],
                    tip_radius: float = TIP_RADIUS) -> dict:
    """`episodes/mit-push-DATASET.mcap` per data set of the pushes; trials numbered by data set,
    then file name.

    Args:
        inputs: `pushes` (the `.h5` files) and `meshes` (each shape's `SHAPE.obj`, and its outline
            `SHAPE_ext.npy` where the data set has one).
        datasets: the data set of each push file, in order (its folder's name: `train`, …).
        skipped: files the flow left out as unreadable (`skip_bad`), kept in the recordings' metadata.
        tip_radius: m.
    """
    if len(datasets) != len(inputs["pushes"]):
        raise ValueError(f"{len(datasets)} data set names for {len(inputs['pushes'])} push files")
    dataset_of = {Path(path): dataset for path, dataset in zip(inputs["pushes"], datasets)}
    pushes = [read_mit_push(path) for path in sorted(dataset_of, key=lambda p: (dataset_of[p], p.name))]
    meshes = {Path(p).stem: Path(p) for p in inputs["meshes"] if Path(p).suffix == ".obj"}
    outlines = {Path(p).stem.removesuffix("_ext"): Path(p) for p in inputs["meshes"] if Path(p).name.endswith("_ext.npy")}
    shapes = {}
    for shape in sorted({push.shape for push in pushes}):
        if shape not in meshes:
            raise InputError(f"no mesh {shape}.obj for shape '{shape}'", source=pushes[0].path.parent, field="shape")
        shapes[shape] = _Shape(meshes[shape], outlines.get(shape), [p for p in pushes if p.shape == shape], tip_radius)
    trial, counts = 0, {}
    for batch, dataset in enumerate(sorted(set(datasets))):
        mine = [push for push in pushes if dataset_of[push.path] == dataset]
        with RecordingWriter(out_dir / "episodes" / f"mit-push-{dataset}.mcap") as rec:
            rec.metadata("batch", {"batch": str(batch), "dataset": dataset, "family": FAMILY, "seed": "0",
                                   "source": "MIT pushing data set (Yu, Bauza, Fazeli, Rodriguez, IROS 2016)",
                                   "tip_radius": repr(tip_radius), "skipped": json.dumps(sorted(skipped))})
            for shape in sorted({push.shape for push in mine}):
                name = object_name(shape)
                rec.attachment(f"objects/{name}.obj", "model/obj", shapes[shape].obj)
                rec.metadata(f"object/{name}", {"attachment": f"objects/{name}.obj", "mass": repr(DEFAULT_MASS),
                                                "turned_deg": str(90 * shapes[shape].turn),
                                                "source": f"MIT pushing data set, shape {shape} (no mass given)"})
            for push in mine:
                _record_push(rec, push, trial, batch, dataset, shapes[push.shape], tip_radius)
                trial += 1
        counts[dataset] = len(mine)
    return {**{f"{dataset} pushes": count for dataset, count in counts.items()}, "skipped": len(skipped),
            "reordered samples": sum(push.reordered for push in pushes)}


class _Shape:
    """A shape in the motion capture's object frame: its mesh (as OBJ text) and outline, turned by
    `outline_turn` where the data set's mesh has other axes, and the height that puts it on the surface."""

    def __init__(self, mesh: Path, outline: Path | None, pushes: list[MitPush], tip_radius: float):
        vertices, faces = read_obj(mesh)
        flat = np.load(outline)[:, :2] if outline is not None else vertices[ConvexHull(vertices[:, :2]).vertices, :2]
        self.turn = outline_turn(pushes, flat, tip_radius)
        angle = self.turn * np.pi / 2
        rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        self.outline = flat @ rotation.T
        vertices = np.column_stack([vertices[:, :2] @ rotation.T, vertices[:, 2]])
        self.obj = _obj_text(vertices, faces, f"{mesh.name}, turned {90 * self.turn} deg about z")
        self.height = float(-vertices[:, 2].min())  # the object frame above the surface


def _obj_text(vertices: np.ndarray, faces: np.ndarray, comment: str) -> bytes:
    lines = [f"# {comment}", *(f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices),
             *(f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces)]
    return ("\n".join(lines) + "\n").encode()


def _record_push(rec: RecordingWriter, push: MitPush, trial: int, batch: int, dataset: str, shape: _Shape,
                 tip_radius: float) -> None:
    times = push.object_pose[:, 0]
    elapsed = times - times[0]
    if elapsed[-1] * 1e9 >= TRIAL_WINDOW_NS:
        raise InputError(f"lasts {elapsed[-1]:.1f} s, longer than a trial's window ({TRIAL_WINDOW_NS / 1e9:.0f} s)",
                         source=push.path, field="object_pose")
    t0 = trial * TRIAL_WINDOW_NS
    stamps = t0 + np.round(elapsed * 1e9).astype(np.int64)
    xy, yaw = push.object_pose[:, 1:3], push.object_pose[:, 3]
    tip = tip_at(push, times)
    gap = outline_distance(tip_in_object(push), shape.outline) - tip_radius
    z = shape.height
    rec.json("/push/plan", t0, 0, {"trial": trial, "family": FAMILY, "start": [*tip[0], z], "end": [*tip[-1], z],
                                   "speed": _speed(push, tip, elapsed), "duration": float(elapsed[-1])})
    for step, t_ns in enumerate(stamps):
        quat = (0.0, 0.0, float(np.sin(yaw[step] / 2)), float(np.cos(yaw[step] / 2)))
        position = (float(xy[step, 0]), float(xy[step, 1]), z)
        rec.pose("/finger/pose", int(t_ns), step, (float(tip[step, 0]), float(tip[step, 1]), z), (0.0, 0.0, 0.0, 1.0))
        rec.pose("/object/pose", int(t_ns), step, position, quat)
        rec.pose("/object/pose_true", int(t_ns), step, position, quat)
        rec.json("/push/contact", int(t_ns), step, {"trial": trial, "step": step,
                                                    "in_contact": bool(gap[step] <= CONTACT_TOLERANCE),
                                                    "finger_object_distance": float(max(gap[step], 0.0))})
    rec.metadata(f"trial/{trial:06d}", {
        "trial": str(trial), "batch": str(batch), "dataset": dataset, "object": object_name(push.shape),
        "family": FAMILY, "seed": "0", "start_ns": str(t0), "end_ns": str(int(stamps[-1])), "steps": str(len(stamps)),
        "file": push.path.name, "surface": push.surface, "unix_start": repr(float(times[0])),
        "reordered": str(push.reordered), **{key: repr(value) for key, value in push.params.items()}})


def _speed(push: MitPush, tip: np.ndarray, elapsed: np.ndarray) -> float:
    """m/s: the file name's velocity, or (when it says 0) the tip's mean speed."""
    if push.params["v"] > 0:
        return push.params["v"] / 1000.0
    travelled = float(np.linalg.norm(np.diff(tip, axis=0), axis=1).sum())
    return max(travelled / max(float(elapsed[-1]), 1e-9), 1e-6)

