"""One simulated grasp as the papers' data were made: plan, approach, close, test.

The plan is made for the object's nominal pose, but the object stands offset from it, as a
robot's pose estimate is off. The preshaped hand moves along the planned approach line towards
the object's nominal centre (its frame's origin) until it first touches something (a guarded
move), returns to the last free position plus a random standoff, and the fingers close; what the pads and joints read from the first contact to
the static state is the grasp's sequence. The physical test then gives its level, and the
contacts at the static state its analytic qualities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from schemas.ranges import NonNegative

from schemas.errors import InputError
from stages.common import se3
from stages.grasp.exploration import EXPLORATIONS, Seed, explore_plan
from stages.grasp.physical_test import GraspOutcome, ShakeParams, physical_test
from stages.grasp.quality import grasp_qualities
from stages.grasp.strategies import GraspPlan, offset_pose, plan_grasp
from stages.grasp.world import GraspWorld, Sample
from stages.push.objects import ObjectModel

PLACEMENTS = ("standing", "lying")
APPROACH_STEP = 0.004  # m per step of the guarded move
APPROACH_CLEARANCE = 0.2  # m: the guarded move starts this far beyond the object's bounding sphere


@dataclass(frozen=True)
class GraspSetup:
    """How the hand is placed and how far the object stands from its nominal pose."""

    placements: tuple[str, ...] = ("standing",)  # how the object rests: standing, lying; drawn per grasp
    standoff: tuple[float, float] = (0.0, 0.03)  # m backed off after the first touch, drawn uniformly
    position_sd: NonNegative = 0.02  # m: the object's offset from its nominal pose on the table
    yaw_sd_deg: NonNegative = 5.0
    settle_seconds: NonNegative = 0.3


@dataclass(frozen=True)
class GraspEpisode:
    """A grasp that touched the object: its plan, the sequence, the poses at the static state and
    its labels."""

    plan: GraspPlan
    placement: str  # standing or lying
    standoff: float  # m
    T_world_object: np.ndarray  # at the static state
    T_world_hand: np.ndarray  # at the static state
    samples: list[Sample]
    outcome: GraspOutcome
    qualities: dict[str, float]
    T_world_perceived: np.ndarray  # the object's pose as the robot perceived it, the plan's

    @property
    def T_object_hand(self) -> np.ndarray:
        """The gripper's pose at the static state in the frame of the object where the robot
        perceives it: the pose percept the stability classifiers learn from and are asked about,
        the same in simulation, calibration and operation (the robot never sees the true pose)."""
        return se3.relative(self.T_world_perceived, self.T_world_hand)


def run_grasp(world: GraspWorld, strategy: str, rng: np.random.Generator, setup: GraspSetup = GraspSetup(),
              shake: ShakeParams = ShakeParams(), seeds: tuple[Seed, ...] = ()) -> GraspEpisode | None:
    """One grasp of the world's object by `strategy`, with a fresh draw of plan, standoff and
    object offset. The exploring strategies draw one of `seeds` (its placement, then a grasp about it).

    Returns None when the plan cannot be carried out (the hand would start inside the table) or
    the closing fingers never touch the object: the papers record neither.
    """
    world.reset()
    model = world.model
    if strategy in EXPLORATIONS:  # about a seed, relative to the object's pose as the robot estimates it
        seed = seeds[rng.integers(len(seeds))]
        placement = seed.placement
        T_object = offset_pose(resting_pose(model, placement), rng, setup.position_sd, setup.yaw_sd_deg)
        plan, centre = explore_plan(strategy, seed, T_object, model.half_extents(), rng)
        standoff = float(rng.uniform(*setup.standoff))
        T_perceived = T_object
    else:  # for the nominal pose, while the object stands off it
        placement = setup.placements[0] if len(setup.placements) == 1 else str(rng.choice(setup.placements))
        T_perceived = resting_pose(model, placement)
        plan, centre = plan_grasp(strategy, T_perceived, model.half_extents(), rng), T_perceived[:3, 3]
        standoff = float(rng.uniform(*setup.standoff))
        T_object = offset_pose(T_perceived, rng, setup.position_sd, setup.yaw_sd_deg)
    return execute_plan(world, plan, centre, standoff, T_object, placement, rng, setup, shake, T_perceived)


def execute_plan(world: GraspWorld, plan: GraspPlan, centre: np.ndarray, standoff: float,
                 T_world_object: np.ndarray | None,
                 placement: str, rng: np.random.Generator | None, setup: GraspSetup = GraspSetup(),
                 shake: ShakeParams = ShakeParams(), T_world_perceived: np.ndarray | None = None) -> GraspEpisode | None:
    """Carry out `plan` on the object placed at `T_world_object`: preshape, guarded approach towards
    `centre` backed off by `standoff`, close, test. None as for `run_grasp`; `rng` draws the pads'
    noise (None: noiseless). `T_world_object` None: the object stays where it is (a re-grasp);
    `T_world_perceived`: where the robot perceived the object when it planned (None: exactly where
    it is)."""
    if T_world_perceived is None:
        T_world_perceived = world.object_pose() if T_world_object is None else T_world_object
    if T_world_object is not None:
        world.place_object(T_world_object)
        world.step(setup.settle_seconds)
    world.preshape(plan.rotation, plan.proximal, plan.distal)
    T_world_hand = guarded_approach(world, plan, centre, standoff)
    if T_world_hand is None:
        return None
    world.place_hand(T_world_hand)
    world.step(0.1)
    samples = world.close_fingers(rng)
    if not samples:
        return None
    points, normals, _ = world.contacts()
    qualities = grasp_qualities(points, normals, world.centre_of_mass(), world.params.finger_friction)
    T_object, T_hand = world.object_pose(), world.hand_pose()
    world.remember_static()  # where a rejected grasp leaves the object
    outcome = physical_test(world, shake)
    return GraspEpisode(plan, placement, standoff, T_object, T_hand, samples, outcome, qualities, T_world_perceived)


def resting_pose(model: ObjectModel, placement: str) -> np.ndarray:
    """The object's pose at the table's centre: `standing` in its canonical pose, or `lying` on its
    side (turned by 90° about its x axis), its lowest point on the table."""
    if placement not in PLACEMENTS:
        raise InputError(f"unknown placement '{placement}' (known: {', '.join(PLACEMENTS)})", source="config",
                         field="setup.placements")
    T = se3.from_euler6([math.pi / 2 if placement == "lying" else 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    vertices, _ = model.mesh()
    T[2, 3] = -se3.transform_points(T, vertices)[:, 2].min()
    return T


def guarded_approach(world: GraspWorld, plan: GraspPlan, centre: np.ndarray, standoff: float) -> np.ndarray | None:
    """The palm's pose after moving along the approach line towards `centre` in steps until the
    hand first touches the object or the table: the last free position, backed off by `standoff`;
    None if the hand touches something where the move starts."""
    T = np.eye(4)
    T[:3, :3] = plan.hand_orientation()
    approach = T[:3, 2]

    def at(distance: float) -> np.ndarray:
        pose = T.copy()
        pose[:3, 3] = centre - distance * approach
        return pose

    distance = float(np.linalg.norm(world.model.half_extents())) + APPROACH_CLEARANCE
    world.place_hand(at(distance))
    if world.hand_touches("object") or world.hand_touches("table"):
        return None
    while distance > 0.0:
        world.place_hand(at(distance - APPROACH_STEP))
        if world.hand_touches("object") or world.hand_touches("table"):
            break
        distance -= APPROACH_STEP
    return at(distance + standoff)
