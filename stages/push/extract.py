"""Stage `extract`: push recordings (MCAP) → `push_steps` and `trials` tables, plus a Rerun view.

Readers stream each channel by topic; trials are cut out of a batch file by the time windows in
the trial metadata records, and steps are keyed by the MCAP message sequence number.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from schemas.channels import PUSH_REQUIRED_TOPICS
from schemas.errors import InputError
from stages.common import se3
from stages.common.mcap_io import RecordingReader
from stages.common.parquet_io import write_table
from stages.common.rerun_log import Recording
from stages.push.object_registry import register_recorded_objects
from stages.push.objects import load_object
from stages.push.simulate import DEFAULT_DATASET
from stages.push.trials import poses_of

POSE_TOPICS = {"finger": "/finger/pose", "object": "/object/pose", "true_object": "/object/pose_true"}
TOPPLE_DEG = 60.0
MOVED_M = 0.005


def extract_push(out_dir: Path, inputs: dict, *, blueprint: dict | None = None, camera_trials: int = 1) -> dict:
    """Read every recording in `inputs["episodes"]` and write the push tables and `rerun/extract.rrd`.

    Args:
        camera_trials: how many trials (the first ones) show their camera frames in Rerun.

    Raises:
        InputError: two recordings hold a trial of the same id (their steps would merge).
    """
    steps, trials, source = [], [], {}
    for path in sorted(inputs["episodes"]):
        batch_steps, batch_trials = read_push_recording(Path(path))
        for trial in batch_trials["trial"]:
            if trial in source:
                raise InputError(f"trial {trial} is also in {source[trial].name}", source=path, field="trial/*")
            source[trial] = Path(path)
        steps.append(batch_steps)
        trials.append(batch_trials)
    steps_table = pd.concat(steps, ignore_index=True).sort_values(["trial", "step"], ignore_index=True)
    trials_table = pd.concat(trials, ignore_index=True).sort_values("trial", ignore_index=True)
    trials_table = trials_table.merge(_motion_summary(steps_table), on="trial")
    write_table(steps_table, out_dir / "tables" / "push_steps.parquet", "push_steps")
    write_table(trials_table, out_dir / "tables" / "trials.parquet", "trials")
    with Recording(out_dir / "rerun" / "extract.rrd", app_id="dexter", recording_id="extract",
                   blueprint=blueprint) as rec:
        _log_trials(rec, steps_table, trials_table)
        _log_camera(rec, sorted(inputs["episodes"]), trials_table["trial"].head(camera_trials).tolist())
    return {"trials": len(trials_table), "steps": len(steps_table),
            "toppled": int(trials_table["toppled"].sum()), "moved": int(trials_table["moved"].sum())}


def read_push_recording(path: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The steps and trial rows of one push recording; registers the objects it carries.

    Raises:
        InputError: the file misses a required channel, has one of the wrong schema, or has no trials.
    """
    reader = RecordingReader(path)
    reader.require(PUSH_REQUIRED_TOPICS)
    register_recorded_objects(reader)  # the shapes of imported data sets, so their trials load
    trial_meta = {name: m for name, m in reader.metadata().items() if name.startswith("trial/")}
    if not trial_meta:
        raise InputError("no trial metadata records", source=path, field="trial/*")
    plans = {msg["trial"]: msg for _, _, msg in reader.messages("/push/plan")}
    contacts = {(msg["trial"], msg["step"]): msg["in_contact"] for _, _, msg in reader.messages("/push/contact")}
    # One pass per channel over the whole file, then trials cut out by their time windows: reading
    # each trial's window separately would decode every chunk once per trial.
    channels = {prefix: reader.poses(topic) for prefix, topic in POSE_TOPICS.items()}
    steps, trials = [], []
    for meta in sorted(trial_meta.values(), key=lambda m: int(m["trial"])):
        trial, start_ns, end_ns = int(meta["trial"]), int(meta["start_ns"]), int(meta["end_ns"])
        columns: dict[str, np.ndarray] = {}
        for prefix, (t_ns, seq, positions, quats) in channels.items():
            window = (t_ns >= start_ns) & (t_ns <= end_ns)
            columns["step"], columns["time"] = seq[window], (t_ns[window] - start_ns) / 1e9
            for axis, values in zip("xyz", positions[window].T):
                columns[f"{prefix}_{axis}"] = values
            for axis, values in zip(("qx", "qy", "qz", "qw"), quats[window].T):
                columns[f"{prefix}_{axis}"] = values
        frame = pd.DataFrame(columns)
        frame.insert(0, "trial", trial)
        frame["contact"] = [bool(contacts.get((trial, int(s)), False)) for s in frame["step"]]
        steps.append(frame)
        if trial not in plans:
            raise InputError(f"no push plan for trial {trial}", source=path, field="/push/plan")
        plan = plans[trial]
        trials.append({"trial": trial, "batch": int(meta["batch"]), "dataset": meta.get("dataset", DEFAULT_DATASET),
                       "object": meta["object"],
                       "family": meta["family"], "seed": int(meta["seed"]),
                       **{f"push_start_{a}": v for a, v in zip("xyz", plan["start"])},
                       **{f"push_end_{a}": v for a, v in zip("xyz", plan["end"])},
                       "n_steps": len(frame)})
    return pd.concat(steps, ignore_index=True), pd.DataFrame(trials)


def _motion_summary(steps: pd.DataFrame) -> pd.DataFrame:
    """Per trial: how far the object travelled, turned and tilted (ground truth, for reports)."""
    rows = []
    for trial, frame in steps.groupby("trial", sort=True):
        T = poses_of(frame, "true_object")
        relative = se3.compose(se3.inverse(T[0])[None], T)
        up_now = T[:, :3, 2]
        tilt = np.degrees(np.arccos(np.clip(up_now @ T[0, :3, 2], -1.0, 1.0)))
        travel = float(np.linalg.norm(T[-1, :3, 3] - T[0, :3, 3]))
        rows.append({"trial": trial, "travel": travel,
                     "max_rotation": float(np.degrees(se3.rotation_angle(relative)).max()),
                     "max_tilt": float(tilt.max()), "toppled": bool(tilt.max() > TOPPLE_DEG),
                     "moved": travel > MOVED_M})
    return pd.DataFrame(rows)


def _log_trials(rec: Recording, steps: pd.DataFrame, trials: pd.DataFrame) -> None:
    """One entity subtree per trial: object mesh moving, finger path, observed pose."""
    for _, info in trials.iterrows():
        trial = int(info["trial"])
        model = load_object(info["object"])
        vertices, faces = model.mesh()
        root = f"world/trial_{trial:04d}"
        rec.mesh(f"{root}/object/mesh", vertices, faces, color=model.color)
        frame = steps[steps["trial"] == trial]
        finger = frame[["finger_x", "finger_y", "finger_z"]].to_numpy()
        rec.line_strip(f"{root}/finger_path", finger, color=(0.9, 0.9, 0.9), static=True)
        steps_, times = frame["step"].to_numpy(), frame["time"].to_numpy()
        rec.pose_series(f"{root}/object", steps_, times, frame[["true_object_x", "true_object_y", "true_object_z"]],
                        frame[["true_object_qx", "true_object_qy", "true_object_qz", "true_object_qw"]])
        rec.point_series(f"{root}/finger", steps_, times, finger, color=(0.95, 0.95, 0.95), radius=0.01)
        rec.point_series(f"{root}/observed", steps_, times, frame[["object_x", "object_y", "object_z"]],
                         color=(1.0, 0.2, 0.2), radius=0.004)


def _log_camera(rec: Recording, episodes: list[Path], trials: list[int]) -> None:
    """Camera pose, intrinsics and frames of the chosen trials, passed through still encoded."""
    for path in episodes:
        reader = RecordingReader(path)
        if "/camera/image" not in reader.channels():
            continue
        windows = {int(m["trial"]): (int(m["start_ns"]), int(m["end_ns"]))
                   for name, m in reader.metadata().items() if name.startswith("trial/")}
        for trial in sorted(set(trials) & set(windows)):
            start_ns, end_ns = windows[trial]
            entity = f"camera/trial_{trial:04d}"
            _, _, calibration = next(reader.messages("/camera/calibration", start_ns, end_ns + 1))
            _, _, transform = next(reader.messages("/tf", start_ns, end_ns + 1))
            rec.pinhole(entity, np.reshape(calibration.K, (3, 3)), calibration.width, calibration.height)
            t, r = transform.translation, transform.rotation
            rec.set_time(0, 0.0)
            rec.pose(entity, np.array([t.x, t.y, t.z]), np.array([r.x, r.y, r.z, r.w]))
            for t_ns, _, image in reader.messages("/camera/image", start_ns, end_ns + 1):
                seconds = (t_ns - start_ns) / 1e9
                rec.set_time(int(round(seconds * 15)), seconds)
                rec.encoded_image(f"{entity}/image", image.data, f"image/{image.format}")
