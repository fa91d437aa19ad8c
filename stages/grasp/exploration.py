"""Grasps explored around demonstrated ones (IROS paper, Section IV): the `explore` and `edge` strategies.

`explore`: each attempt picks one of the object's seed grasps g_s and draws g_r from
P(g_r) ∝ K_g(g_s, g_r) (Eq. 8): the position from an isotropic Gaussian of 20 mm about the seed's,
the orientation from the antipodal von Mises–Fisher kernel about the seed's (κ from a 20° turn),
which is sampled exactly by drawing the turn's angle from the kernel times the Haar measure and its
axis uniformly. The seeds are the paper's: the detergent bottle at half height and at its bottom
end, standing and lying; the coffee pot at three heights standing and in the middle lying
(standing objects are grasped from the side, lying ones from above).

`edge`: the box standing, grasped from above across its top face's narrow side, at a point drawn
uniformly along the face's long side from the middle to the end, the wrist as demonstrated (no
turn): the paper's 50 grasps along the top edge of a box.

Both plan on the object's pose as the robot estimates it (the true pose: the papers' robot
tracked the object), so the grasps tried are those drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from schemas.errors import InputError
from stages.grasp.klr import orientation_concentration
from stages.grasp.strategies import DISTAL_RANGE, PRESHAPES, PROXIMAL_RANGE, GraspPlan

EXPLORATIONS = ("explore", "edge")
POSITION_SD = 0.02  # m: the pose kernel's position bandwidth
ORIENTATION_DEG = 20.0  # the pose kernel's orientation bandwidth


@dataclass(frozen=True)
class Seed:
    """A demonstrated grasp: where the approach line passes through the object (in fractions of
    its half extents, object frame), how the object rests, and the direction the hand moves in
    (world frame)."""

    name: str
    placement: str  # standing or lying
    point: tuple[float, float, float]
    approach: tuple[float, float, float]


_ALONG_X, _ALONG_Y, _DOWN = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0)
SEEDS = {  # the detergent is closed on across its narrow side; the coffee pot between spout and handle
    "detergent": (Seed("middle", "standing", (0, 0, 0), _ALONG_X), Seed("bottom", "standing", (0, 0, -0.75), _ALONG_X),
                  Seed("middle", "lying", (0, 0, 0), _DOWN), Seed("bottom", "lying", (0, 0, -0.75), _DOWN)),
    "coffee_pot": (Seed("middle", "standing", (0, 0, 0), _ALONG_Y), Seed("upper", "standing", (0, 0, 0.5), _ALONG_Y),
                   Seed("lower", "standing", (0, 0, -0.5), _ALONG_Y), Seed("middle", "lying", (0, 0, 0), _DOWN)),
}
EDGE_SEED = Seed("edge", "standing", (1, 0, 0), _DOWN)  # along the top face's long side (x), middle to the end


def seeds_of(object: str, strategy: str) -> tuple[Seed, ...]:
    """The seed grasps `strategy` explores on `object`, with a one-line error if it has none."""
    if strategy == "edge":
        return (EDGE_SEED,)
    if object not in SEEDS:
        raise InputError(f"the explore strategy has seed grasps for {', '.join(SEEDS)} only, not '{object}'",
                         source="config", field="strategies")
    return SEEDS[object]


def explore_plan(strategy: str, seed: Seed, T_world_object: np.ndarray, half_extents: np.ndarray,
                 rng: np.random.Generator) -> tuple[GraspPlan, np.ndarray]:
    """A grasp drawn about `seed` for the object at its nominal pose: the plan and the point its
    approach line passes through (world frame)."""
    T = np.asarray(T_world_object, dtype=float)
    point = np.asarray(seed.point, dtype=float) * half_extents
    if strategy == "edge":
        point = point * rng.uniform(0.0, 1.0)
    centre = T[:3, :3] @ point + T[:3, 3]
    R = _seed_orientation(seed, T, half_extents)
    if strategy == "explore":
        centre = centre + rng.normal(0.0, POSITION_SD, size=3)
        R = _turn(rng, orientation_concentration(ORIENTATION_DEG)) @ R
    proximal, distal = rng.uniform(*PROXIMAL_RANGE), rng.uniform(*DISTAL_RANGE)
    return _plan(strategy, R, proximal, distal), centre


def _seed_orientation(seed: Seed, T_world_object: np.ndarray, half_extents: np.ndarray) -> np.ndarray:
    """(3, 3) the hand's axes: z along the approach, x (the thumb's closing direction) across the
    object's long axis (its z), or, approaching along it, along the object's narrowest side."""
    approach = np.asarray(seed.approach, dtype=float)
    across = np.cross(T_world_object[:3, 2], approach)
    if np.linalg.norm(across) < 1e-6:
        across = T_world_object[:3, int(np.argmin(half_extents[:2]))]
    x = across / np.linalg.norm(across)
    return np.column_stack([x, np.cross(approach, x), approach])


def _turn(rng: np.random.Generator, kappa: float, grid: int = 2048) -> np.ndarray:
    """A rotation drawn from the antipodal kernel cosh(κ q·q₀) about the identity: the angle θ by
    inverse CDF of cosh(κ cos(θ/2)) sin²(θ/2) on [0, π], the axis uniform."""
    theta = np.linspace(0.0, math.pi, grid)
    c = np.cos(theta / 2.0)
    density = (np.exp(kappa * (c - 1.0)) + np.exp(-kappa * (c + 1.0))) * np.sin(theta / 2.0) ** 2  # ∝ cosh(κc), no overflow
    cdf = np.cumsum(density)
    angle = float(np.interp(rng.uniform(0.0, cdf[-1]), cdf, theta))
    axis = rng.normal(size=3)
    return Rotation.from_rotvec(angle * axis / np.linalg.norm(axis)).as_matrix()


def _plan(strategy: str, R: np.ndarray, proximal: float, distal: float) -> GraspPlan:
    """The plan whose hand orientation is R: the approach and the roll that turns the default
    thumb direction onto R's x."""
    approach = R[:, 2]
    plan = GraspPlan(strategy, approach, 0.0, "parallel", PRESHAPES["parallel"], proximal, distal)
    x = plan.hand_orientation()[:, 0]
    roll = math.atan2(float(np.cross(x, R[:, 0]) @ approach), float(x @ R[:, 0]))
    return GraspPlan(strategy, approach, roll, "parallel", PRESHAPES["parallel"], proximal, distal)
