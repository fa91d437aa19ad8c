"""The stability classifiers' inputs (TRO paper, Section III-A), from the `grasp_sequences` and
`grasps` tables.

An observation x_t is the six image moments of each of the six pads, optionally followed by the
seven joint angles: 36 or 43 numbers. One-shot classifiers see the observation at the static
state (the grasp's last sample); temporal ones see the whole sequence from the first contact.
Normalisation is the classifiers' own business (fitted on the training fold), not done here.
"""

from __future__ import annotations

import zlib

from dataclasses import dataclass

import numpy as np
import pandas as pd

from schemas.errors import InputError
from stages.common import se3
from stages.grasp.hand import JOINTS, PADS
from stages.grasp.moments import MOMENTS, image_moments

MOMENT_COLUMNS = tuple(f"{pad.name}_{moment}" for pad in PADS for moment in MOMENTS)
JOINT_COLUMNS = tuple(f"joint_{joint}" for joint in JOINTS)
FEATURES = {"tactile": MOMENT_COLUMNS, "tactile+joints": MOMENT_COLUMNS + JOINT_COLUMNS}
"""Feature set name → the `grasp_sequences` columns it takes, in order."""


def moments_apart(features: str) -> int:
    """How many leading columns of `features` the HMMs reduce by PCA apart from the joints
    (ICRA IV-C); 0 when the set is all moments, one block."""
    return len(MOMENT_COLUMNS) if features == "tactile+joints" else 0

GRASP_COLUMNS = ("grasp", "object", "strategy", "stable")
POSE_COLUMNS = ("pose_x", "pose_y", "pose_z", "pose_qx", "pose_qy", "pose_qz", "pose_qw")
"""The gripper's pose in the object frame at the static state, in the `grasps` table."""


@dataclass(frozen=True)
class GraspData:
    """Labelled grasps with their sequences, one entry per grasp in the `grasps` table's order."""

    grasps: pd.DataFrame  # the `grasps` table's rows
    sequences: list[np.ndarray]  # per grasp, (T_i, 43): moments then joints, samples in time order

    @property
    def labels(self) -> np.ndarray:
        """(N,) 1 for stable, 0 for unstable."""
        return self.grasps["stable"].to_numpy().astype(int)

    def final(self, features: str = "tactile+joints") -> np.ndarray:
        """(N, d) the observation at each grasp's static state (its last sample)."""
        columns = _columns(features)
        return np.stack([sequence[-1, columns] for sequence in self.sequences])

    def series(self, features: str = "tactile+joints") -> list[np.ndarray]:
        """Per grasp, its (T_i, d) observations from the first contact on."""
        columns = _columns(features)
        return [sequence[:, columns] for sequence in self.sequences]

    def touch_and_pose(self) -> np.ndarray:
        """(N, 45) the IROS paper's percept per grasp, in `klr.KLR_COLUMNS` order: the moments at
        the static state, the gripper pose in the object frame, the approach angle to gravity, and
        which object it is (`object_code`, so that poses are compared within an object only)."""
        missing = [column for column in POSE_COLUMNS + ("approach_angle",) if column not in self.grasps.columns]
        if missing:
            raise InputError(f"the grasps table lacks column '{missing[0]}'", source="tables", field=missing[0])
        pose = self.grasps[list(POSE_COLUMNS) + ["approach_angle"]].to_numpy(dtype=float)
        return np.hstack([self.final("tactile"), pose, object_codes(self.grasps["object"])[:, None]])

    def subset(self, mask: np.ndarray) -> GraspData:
        """The grasps where `mask` is true, in order."""
        mask = np.asarray(mask, dtype=bool)
        return GraspData(self.grasps[mask].reset_index(drop=True),
                         [sequence for sequence, keep in zip(self.sequences, mask) if keep])


def grasp_data(sequences: pd.DataFrame, grasps: pd.DataFrame, source: str = "tables") -> GraspData:
    """Joins the two tables into labelled sequences.

    Raises:
        InputError: naming `source` and the column, if a table lacks a label, a pad's moment or a
            joint; or naming the grasp, if it has no samples.
    """
    for table, frame, needed in (("grasps", grasps, GRASP_COLUMNS),
                                 ("grasp_sequences", sequences, ("grasp", "sample", *FEATURES["tactile+joints"]))):
        missing = [column for column in needed if column not in frame.columns]
        if missing:
            raise InputError(f"the {table} table lacks column '{missing[0]}'", source=source, field=missing[0])
    if grasps["stable"].isna().any():
        raise InputError("a grasp has no label", source=source, field="stable")
    ordered = sequences.sort_values(["grasp", "sample"], kind="stable")
    values = ordered[list(FEATURES["tactile+joints"])].to_numpy(dtype=float)
    groups = ordered.groupby("grasp", sort=False).indices
    series = []
    for grasp in grasps["grasp"]:
        if grasp not in groups:
            raise InputError(f"grasp '{grasp}' has no samples (a sequence of zero length)", source=source,
                             field="grasp_sequences")
        series.append(values[groups[grasp]])
    return GraspData(grasps.reset_index(drop=True), series)


def object_codes(objects) -> np.ndarray:
    """(N,) a number per object name, the same in every run (CRC-32), so that a classifier can tell
    grasps of one object from another's."""
    return np.array([float(zlib.crc32(str(name).encode())) for name in objects])


def held_grasp(samples: list, T_world_object: np.ndarray, approach_angle: float, object: str = "",
               strategy: str = "planner") -> GraspData:
    """A grasp the robot holds now, as the classifiers see it: its sequence of moments and joints
    (as extraction makes them from a recording), and the gripper's pose in the frame of the
    object where the robot believes it to be (`T_world_object`). Unlabelled: `stable` is False.

    Args:
        samples: the closing's `world.Sample`s, first contact on.
    """
    if not samples:
        raise InputError("the grasp has no samples (a sequence of zero length)", source="grasp", field="samples")
    moments = [image_moments(np.stack([s.tactile[pad.name] for s in samples])) for pad in PADS]
    sequence = np.hstack(moments + [np.stack([s.joints for s in samples])])
    position, quat = se3.to_pos_quat(se3.relative(T_world_object, samples[-1].T_world_hand))
    grasps = pd.DataFrame([{"grasp": "held", "object": object, "strategy": strategy, "stable": False,
                            **dict(zip(POSE_COLUMNS, [*position, *quat])), "approach_angle": approach_angle}])
    return GraspData(grasps, [sequence])


def _columns(features: str) -> list[int]:
    if features not in FEATURES:
        raise InputError(f"unknown feature set '{features}' (known: {', '.join(FEATURES)})", source="config",
                         field="features")
    every = FEATURES["tactile+joints"]
    return [every.index(column) for column in FEATURES[features]]
