"""Where the hand goes and how it is shaped: the grasp strategies of the TRO paper (lines 862–896).

* `spherical`: the approach direction drawn uniformly on the sphere around the centre of mass
  (directions that would put the palm under the table are drawn again), random preshape;
* `sphere`: the sphere's level-3 strategy, approached as `spherical` with the ball or the
  parallel preshape;
* `side`: from the side, 0–20° below the horizontal, towards the centre of mass, the parallel
  preshape (7th joint 0°);
* `top`: straight down onto the centre of mass, the ball preshape (60°);
* `box`: in the plane of the world z axis and the box's longest axis, towards the centre of mass,
  the parallel preshape, the fingers closing across the box.

Level-3 preshapes have the proximal joints in [−90°, −70°] and the distal ones in [−10°, 10°];
the random preshape of the spherical strategy also draws the 7th joint from {0°, 60°, 90°}. The
plan is made for the object's nominal pose; the world then offsets the object from it
(`pose_noise`) as a robot's pose estimate is off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from schemas.errors import InputError
from stages.common import se3

STRATEGIES = ("spherical", "sphere", "side", "top", "box", "explore", "edge")  # the last two: `stages.grasp.exploration`
# The paper's strategies per object (lines 886–898): the bottles as the cylinder, the rest spherical.
PAPER_STRATEGIES = {"sphere": ("sphere",), "cylinder": ("top", "side"), "box": ("box",),
                    "bottle": ("top", "side"), "hamburger_sauce": ("top", "side")}


def paper_strategies(object: str) -> tuple[str, ...]:
    """The strategies the papers used for `object` (spherical for objects they did not name)."""
    return PAPER_STRATEGIES.get(object, ("spherical",))
PRESHAPES = {"parallel": 0.0, "ball": math.radians(60.0), "opposed": math.radians(90.0)}
PROXIMAL_RANGE = (math.radians(-90.0), math.radians(-70.0))
DISTAL_RANGE = (math.radians(-10.0), math.radians(10.0))
SIDE_ELEVATION = (0.0, math.radians(20.0))


@dataclass(frozen=True)
class GraspPlan:
    """A planned grasp: the approach, the hand's turn about it, and the preshape."""

    strategy: str
    approach: np.ndarray  # (3,) unit direction the hand moves along, world frame
    roll: float  # rad: the hand's turn about the approach direction
    preshape: str
    rotation: float  # the 7th joint, rad
    proximal: float  # rad
    distal: float  # rad

    def hand_orientation(self) -> np.ndarray:
        """(3, 3) the hand frame's axes in the world: z along the approach; x, the thumb's closing
        direction, turned by `roll` from the horizontal (or from world x for vertical approaches)."""
        z = self.approach / np.linalg.norm(self.approach)
        reference = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.95 else np.array([1.0, 0.0, 0.0])
        x = np.cross(reference, z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        c, s = math.cos(self.roll), math.sin(self.roll)
        return np.column_stack([c * x + s * y, -s * x + c * y, z])

    def angle_to_gravity(self) -> float:
        """Angle between the approach direction and gravity, rad (0: from straight above)."""
        return float(math.acos(np.clip(-self.approach[2] / np.linalg.norm(self.approach), -1.0, 1.0)))


def plan_grasp(strategy: str, T_world_object: np.ndarray, half_extents: np.ndarray,
               rng: np.random.Generator) -> GraspPlan:
    """Draw a grasp of `strategy` for an object at its nominal pose.

    Args:
        half_extents: the object's bounding box in its frame (the box strategy's longest axis).
    """
    if strategy not in STRATEGIES[:5]:
        raise InputError(f"unknown grasp strategy '{strategy}' (known: {', '.join(STRATEGIES)})",
                         source="config", field="strategies")
    proximal, distal = rng.uniform(*PROXIMAL_RANGE), rng.uniform(*DISTAL_RANGE)
    if strategy in ("spherical", "sphere"):
        while True:
            approach = rng.normal(size=3)
            approach /= np.linalg.norm(approach)
            if approach[2] <= 0.2:  # from above or the side: the palm stays over the table
                break
        preshape = str(rng.choice(list(PRESHAPES) if strategy == "spherical" else ["ball", "parallel"]))
        return GraspPlan(strategy, approach, rng.uniform(-math.pi, math.pi), preshape, PRESHAPES[preshape],
                         proximal, distal)
    if strategy == "side":
        azimuth, elevation = rng.uniform(-math.pi, math.pi), rng.uniform(*SIDE_ELEVATION)
        approach = np.array([math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth),
                             -math.sin(elevation)])
        # Thumb and fingers close horizontally, around an upright object.
        return GraspPlan(strategy, approach, 0.0, "parallel", PRESHAPES["parallel"], proximal, distal)
    if strategy == "top":
        return GraspPlan(strategy, np.array([0.0, 0.0, -1.0]), rng.uniform(-math.pi, math.pi), "ball",
                         PRESHAPES["ball"], proximal, distal)
    axes = np.asarray(T_world_object)[:3, :3]
    order = np.argsort(half_extents)[::-1]
    longest = axes[:, order[0]].copy()
    longest[2] = 0.0
    if np.linalg.norm(longest) < 1e-6:  # the long axis stands upright: use the next one
        longest = axes[:, order[1]].copy()
        longest[2] = 0.0
    longest /= np.linalg.norm(longest)
    if rng.uniform() < 0.5:
        longest = -longest
    tilt = rng.uniform(0.0, math.pi / 2)  # from along the long axis to straight down, in the plane
    approach = -(math.cos(tilt) * longest + math.sin(tilt) * np.array([0.0, 0.0, 1.0]))
    across = np.cross(np.array([0.0, 0.0, 1.0]), longest)  # the fingers close across the box
    plan = GraspPlan(strategy, approach, 0.0, "parallel", PRESHAPES["parallel"], proximal, distal)
    x = plan.hand_orientation()[:, 0]
    roll = math.atan2(float(np.cross(x, across) @ approach), float(x @ across))
    return GraspPlan(strategy, approach, roll, "parallel", PRESHAPES["parallel"], proximal, distal)


def offset_pose(T_world_object: np.ndarray, rng: np.random.Generator, position_sd: float = 0.01,
                yaw_sd_deg: float = 5.0) -> np.ndarray:
    """The object's true pose: its nominal one shifted on the table and turned about the vertical
    through it, by a pose estimate's error."""
    T = np.array(T_world_object, dtype=float)
    dx, dy = rng.normal(0.0, position_sd, size=2)
    turn = se3.from_euler6([0.0, 0.0, math.radians(rng.normal(0.0, yaw_sd_deg)), 0.0, 0.0, 0.0])
    moved = T.copy()
    moved[:3, :3] = turn[:3, :3] @ T[:3, :3]
    moved[:3, 3] += (dx, dy, 0.0)
    return moved
