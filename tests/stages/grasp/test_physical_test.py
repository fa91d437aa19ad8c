import numpy as np

from stages.common import se3
from stages.grasp.physical_test import LEVELS, physical_test
from stages.grasp.world import GraspWorld
from stages.push.objects import load_object


def test_a_hand_that_touches_nothing_reaches_no_level():
    model = load_object("cylinder")
    with GraspWorld(model) as world:
        world.place_object(se3.from_euler6([0, 0, 0, 0, 0, model.rest_height()]))
        world.place_hand(se3.from_euler6([0, np.pi / 2, 0, -0.4, 0, 0.1]))
        world.preshape(0.0, 0.0, 0.0)
        result = physical_test(world)
    assert result.level == "none" and not result.stable


def test_a_side_grasp_of_a_cylinder_lifts_it():
    model = load_object("cylinder")
    with GraspWorld(model) as world:
        world.place_object(se3.from_euler6([0, 0, 0, 0, 0, model.rest_height()]))
        world.step(0.3)
        world.place_hand(se3.from_euler6([0, np.pi / 2, 0, -0.12, 0, model.rest_height()]))
        world.preshape(0.0, np.radians(-30), 0.0)
        world.step(0.1)
        world.close_fingers(np.random.default_rng(0))
        result = physical_test(world)
    assert LEVELS.index(result.level) >= LEVELS.index("lifted")
