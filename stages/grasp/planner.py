"""A box-based grasp planner (ICRA paper III, after BADGr): grasp hypotheses on the faces of the
boxes that approximate an object, each at three palm offsets Δ along its approach.

An object's mesh is split into minimum-volume boxes (`stages.grasp.boxes`). Each box face the hand
can reach (not from below the table) gives an approach towards the box's centre, along the face's
inward normal, with the hand's closing direction along either of the face's axes, where the box
fits between thumb and fingers. Each is then taken at the offsets Δ: how far the palm stops short
of the first touch, which moves the contacts from the palm towards the fingertips. Any mesh works,
a user's too; the plan is for the object's nominal pose, as the robot believes it to be.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from schemas.errors import InputError
from stages.grasp.boxes import Box, decompose, surface_points
from stages.grasp.hand import FINGER_BASE_RADIUS, PROXIMAL_LENGTH
from stages.grasp.strategies import DISTAL_RANGE, PRESHAPES, PROXIMAL_RANGE, GraspPlan
from stages.push.objects import ObjectModel

OFFSETS = (0.0, 0.015, 0.03)
"""Δ, m: the palm backed off along the approach after the first touch."""

MAX_WIDTH = 2.0 * (FINGER_BASE_RADIUS + PROXIMAL_LENGTH) * 0.8
"""m: the widest a box may be across the closing direction for thumb and fingers to reach round it."""

MAX_APPROACH_UP = 0.2
"""The approach's largest upward component: the palm stays above the table (as the random strategy)."""


@dataclass(frozen=True)
class Hypothesis:
    """A planned grasp on one face of one box, in the world, for the object's nominal pose."""

    box: int  # index into the decomposition
    face: str  # "+x", "-y", …: the box face the palm approaches, in the box's frame
    plan: GraspPlan  # the approach, the hand's roll and the preshape
    centre: np.ndarray  # (3,) world point the approach line aims at: the box's centre
    offset: float  # Δ, m

    @property
    def name(self) -> str:
        return f"b{self.box}{self.face}@{1000 * self.offset:.0f}mm/{math.degrees(self.plan.roll):.0f}"


def object_boxes(model: ObjectModel, max_boxes: int = 4, min_gain: float = 0.15, seed: int = 0) -> list[Box]:
    """The boxes that approximate `model`'s mesh, in its object frame."""
    vertices, faces = model.mesh()
    return decompose(surface_points(vertices, faces, seed=seed), max_boxes=max_boxes, min_gain=min_gain,
                     source=model.name)


def plan_hypotheses(boxes: list[Box], T_world_object: np.ndarray, preshape: str = "parallel",
                    offsets: tuple[float, ...] = OFFSETS) -> list[Hypothesis]:
    """Every reachable face of every box, with each closing direction that fits the hand, at each Δ:
    in the order box, face, closing direction, Δ."""
    if preshape not in PRESHAPES:
        raise InputError(f"unknown preshape '{preshape}' (known: {', '.join(PRESHAPES)})", source="config",
                         field="planner.preshape")
    proximal, distal = float(np.mean(PROXIMAL_RANGE)), float(np.mean(DISTAL_RANGE))
    hypotheses = []
    for index, box in enumerate(boxes):
        T_world_box = np.asarray(T_world_object) @ box.pose()
        axes, centre = T_world_box[:3, :3], T_world_box[:3, 3]
        for axis in range(3):
            for sign in (1.0, -1.0):
                approach = -sign * axes[:, axis]  # into the face whose outward normal is sign × axis
                if approach[2] > MAX_APPROACH_UP:
                    continue
                for across in (a for a in range(3) if a != axis):
                    closing = axes[:, across]
                    if 2.0 * box.half_extents[across] > MAX_WIDTH or (abs(approach[2]) < 0.7 and abs(closing[2]) > 0.9):
                        continue  # too wide, or a side grasp whose lower finger would close under the table
                    roll = _roll_for(approach, closing)
                    plan = GraspPlan("planner", approach, roll, preshape, PRESHAPES[preshape], proximal, distal)
                    face = f"{'+' if sign > 0 else '-'}{'xyz'[axis]}"
                    hypotheses += [Hypothesis(index, face, plan, centre.copy(), float(offset)) for offset in offsets]
    return hypotheses


def _roll_for(approach: np.ndarray, closing: np.ndarray) -> float:
    """The hand's turn about `approach` that lays its closing axis (x) along `closing`."""
    x = GraspPlan("planner", approach, 0.0, "parallel", 0.0, 0.0, 0.0).hand_orientation()[:, 0]
    return math.atan2(float(np.cross(x, closing) @ approach), float(x @ closing))


def hand_frame(hypothesis: Hypothesis, distance: float = 0.12) -> np.ndarray:
    """(4, 4) the hand's pose `distance` before the centre along the approach: for drawing."""
    T = np.eye(4)
    T[:3, :3] = hypothesis.plan.hand_orientation()
    T[:3, 3] = hypothesis.centre - distance * T[:3, 2]
    return T
