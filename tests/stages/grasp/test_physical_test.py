import math

import numpy as np

from stages.common import se3
from stages.grasp.episode import guarded_approach
from stages.grasp.objects import _box
from stages.grasp.physical_test import LEVELS, ShakeParams, physical_test
from stages.grasp.strategies import PRESHAPES, GraspPlan
from stages.grasp.world import GraspWorld
from stages.push.objects import ObjectModel, _centred, load_object

# A long box standing on end: 4 × 4 × 30 cm, 0.4 kg.
BAR = _centred(ObjectModel("bar", (_box(0.02, 0.02, 0.15, z=0.15),), 0.4, (0.5, 0.5, 0.5)))


def pinch(height, shake=ShakeParams()):
    """A side pinch of the bar, the parallel preshape closing across it, `height` m above its middle."""
    with GraspWorld(BAR) as world:
        T = se3.from_euler6([0, 0, 0, 0, 0, BAR.rest_height()])
        world.place_object(T)
        world.step(0.3)
        plan = GraspPlan("side", np.array([1.0, 0.0, 0.0]), 0.0, "parallel", PRESHAPES["parallel"],
                         math.radians(-40), 0.0)
        world.preshape(plan.rotation, plan.proximal, plan.distal)
        world.place_hand(guarded_approach(world, plan, T[:3, 3] + [0, 0, height], standoff=0.0))
        world.step(0.1)
        world.close_fingers(np.random.default_rng(0))
        return physical_test(world, shake)


def test_a_box_pinched_at_its_middle_is_stable():
    result = pinch(0.0)
    assert result.stable and result.level == "pushed"


def test_a_box_pinched_at_its_far_end_is_lifted_but_turns_in_the_hand():
    result = pinch(0.13)  # 2 cm below its top: turning it by 120° twists it out of the grip
    assert LEVELS.index(result.level) >= LEVELS.index("lifted") and not result.stable
    assert result.slip_translation > 0.01 or result.slip_rotation_deg > 10.0
    lifted_is_enough = pinch(0.13, ShakeParams(stable_level="lifted"))  # the IROS paper's robot only lifted
    assert lifted_is_enough.level == result.level and lifted_is_enough.stable


def test_a_hand_that_touches_nothing_reaches_no_level():
    model = load_object("cylinder")
    with GraspWorld(model) as world:
        world.place_object(se3.from_euler6([0, 0, 0, 0, 0, model.rest_height()]))
        world.place_hand(se3.from_euler6([0, np.pi / 2, 0, -0.4, 0, 0.1]))
        world.preshape(0.0, 0.0, 0.0)
        result = physical_test(world)
    assert result.level == "none" and not result.stable
