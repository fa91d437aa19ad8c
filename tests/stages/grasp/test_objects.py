import numpy as np
import pytest

from schemas.errors import InputError
from stages.common import se3
from stages.grasp.objects import GRASP_OBJECTS, grasp_object
from stages.grasp.world import GraspWorld


@pytest.mark.parametrize("name", GRASP_OBJECTS)
def test_every_object_stands_still_on_the_table_where_its_model_says(name):
    model = grasp_object(name)
    with GraspWorld(model) as world:
        start = se3.from_euler6([0, 0, 0.3, 0.0, 0.0, model.rest_height()])
        world.place_object(start)
        world.step(1.0)
        moved = se3.relative(start, world.object_pose())
    assert np.linalg.norm(moved[:3, 3]) < 0.005 and np.degrees(se3.rotation_angle(moved)) < 3.0


def test_scale_grows_the_size_and_the_mass_by_its_cube():
    small, large = grasp_object("bottle", 0.75), grasp_object("bottle", 1.25)
    assert large.half_extents()[2] / small.half_extents()[2] == pytest.approx(1.25 / 0.75)
    assert large.mass / small.mass == pytest.approx((1.25 / 0.75) ** 3)
    assert large.name == "bottle@1.25"


def test_an_unknown_object_names_the_key():
    with pytest.raises(InputError, match="objects"):
        grasp_object("teapot")
