"""A planned grasp carried out twice over: analytically, on the nominal geometry the planner
believes in, and as executed, under what a real robot does not know (ICRA paper III-C).

The analytic grasp closes the hand on the object exactly at its nominal pose with its nominal
friction and mass and noiseless pads, and judges the contacts by their ε qualities against
thresholds (GraspIt's way). The executed grasp meets three of the paper's five causes of
mismatch: the object's pose is off (perception), the palm lands off its plan (actuator control),
and the object's friction and mass differ from the model's (object properties); its label is the
physical test's. The other two, contact and physics models, are the simulator's own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from stages.grasp.episode import GraspEpisode, GraspSetup, execute_plan
from stages.grasp.physical_test import ShakeParams
from stages.grasp.planner import Hypothesis
from stages.grasp.strategies import offset_pose
from stages.grasp.world import GraspWorld, GraspWorldParams


@dataclass(frozen=True)
class AnalyticThresholds:
    """An analytic grasp is stable when both ε exceed their minima and its contacts' centroid lies
    within `epsilon_cmc` of the centre of mass. The defaults are set beforehand, not fitted: force
    closure with a margin of a tenth of a contact's unit force, closure in torque, and the
    centroid within about a finger's width (3 cm) of the centre of mass, since grasps on a part
    far from it are the planner's weak ones (ICRA III)."""

    epsilon_force: float = 0.1
    epsilon_torque: float = 0.0
    epsilon_cmc: float = 0.03  # m


@dataclass(frozen=True)
class Uncertainty:
    """How far an execution strays from the plan: standard deviations, drawn afresh per execution."""

    position_sd: float = 0.01  # m: the object's offset on the table from its nominal pose
    yaw_sd_deg: float = 5.0
    hand_position_sd: float = 0.003  # m: where the arm puts the palm's approach line
    hand_angle_sd_deg: float = 2.0  # the approach direction's error
    friction_sd: float = 0.15  # relative, the object's friction
    mass_sd: float = 0.15  # relative, the object's mass


def analytic_stable(qualities: dict[str, float], thresholds: AnalyticThresholds = AnalyticThresholds()) -> bool:
    """The planner's verdict on a grasp's contacts."""
    cmc = qualities["epsilon_cmc"]
    return bool(qualities["epsilon_force"] > thresholds.epsilon_force
                and qualities["epsilon_torque"] > thresholds.epsilon_torque
                and math.isfinite(cmc) and cmc <= thresholds.epsilon_cmc)


def analytic_grasp(world: GraspWorld, hypothesis: Hypothesis, T_world_object: np.ndarray,
                   setup: GraspSetup = GraspSetup(), shake: ShakeParams = ShakeParams()) -> GraspEpisode | None:
    """The hypothesis in `world` (the nominal object), at the nominal pose, noiseless (None: no contact)."""
    world.reset()
    return execute_plan(world, hypothesis.plan, hypothesis.centre, hypothesis.offset, T_world_object, "standing",
                        None, setup, shake)


def draw_truth(T_world_object: np.ndarray, params: GraspWorldParams, rng: np.random.Generator,
               uncertainty: Uncertainty = Uncertainty()) -> tuple[np.ndarray, GraspWorldParams]:
    """What the world is really like for one trial: the object's true pose, friction and mass."""
    true_params = replace(params, object_friction=params.object_friction * _factor(rng, uncertainty.friction_sd),
                          object_mass_scale=params.object_mass_scale * _factor(rng, uncertainty.mass_sd))
    return offset_pose(T_world_object, rng, uncertainty.position_sd, uncertainty.yaw_sd_deg), true_params


def executed_grasp(world: GraspWorld, hypothesis: Hypothesis, T_true: np.ndarray | None, rng: np.random.Generator,
                   uncertainty: Uncertainty = Uncertainty(), setup: GraspSetup = GraspSetup(),
                   shake: ShakeParams = ShakeParams(), T_perceived: np.ndarray | None = None) -> GraspEpisode | None:
    """The hypothesis carried out in `world` (built with the true parameters, `draw_truth`) on the
    object at its true pose, the palm off its plan by one draw of the actuator error (None: the hand
    never touched the object, or would have started inside something). `T_true` None: a re-grasp,
    the object where the attempts before left it. `T_perceived`: the pose the hypothesis was
    planned for, where the robot believes the object is (None: the true one)."""
    turn = Rotation.from_rotvec(_perpendicular(hypothesis.plan.approach, rng)
                                * math.radians(rng.normal(0.0, uncertainty.hand_angle_sd_deg)))
    plan = replace(hypothesis.plan, approach=turn.apply(hypothesis.plan.approach))
    centre = hypothesis.centre + rng.normal(0.0, uncertainty.hand_position_sd, size=3)
    if T_true is not None:
        world.reset()
    return execute_plan(world, plan, centre, hypothesis.offset, T_true, "standing", rng, setup, shake, T_perceived)


def _factor(rng: np.random.Generator, sd: float) -> float:
    """A positive multiplier about 1 (log-normal, so it never flips sign)."""
    return float(math.exp(rng.normal(0.0, sd)))


def _perpendicular(direction: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random unit vector perpendicular to `direction`."""
    axis = np.cross(direction, rng.normal(size=3))
    return axis / np.linalg.norm(axis)
