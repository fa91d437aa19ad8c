import numpy as np

from stages.common import se3
from stages.grasp.hand import PADS
from stages.grasp.world import GraspWorld
from stages.push.objects import load_object


def side_grasp(world, model):
    """The hand beside the object, its palm facing it, fingers opened; then closing."""
    world.place_object(se3.from_euler6([0, 0, 0, 0, 0, model.rest_height()]))
    world.step(0.3)
    T_world_hand = se3.from_euler6([0, np.pi / 2, 0, -0.16, 0, model.rest_height()])
    world.place_hand(T_world_hand)
    world.preshape(0.0, np.radians(-30), 0.0)
    world.step(0.2)
    return T_world_hand, world.close_fingers(np.random.default_rng(0))


def test_closing_on_a_cylinder_presses_the_pads_and_lifting_takes_it_along():
    model = load_object("cylinder")
    with GraspWorld(model) as world:
        T_world_hand, samples = side_grasp(world, model)
        assert len(samples) > 3 and samples[-1].joints.shape == (7,)
        last = samples[-1].tactile
        assert set(last) == {pad.name for pad in PADS}
        assert all(last[pad.name].shape == (pad.shape.rows, pad.shape.cols) for pad in PADS)
        assert sum(image.max() > 100 for image in last.values()) >= 2  # pressed on both sides
        points, normals, forces = world.contacts()
        assert len(points) >= 2 and forces.sum() > 1.0
        for k in range(25):
            world.hold_hand(se3.from_euler6([0, 0, 0, 0, 0, 0.004 * (k + 1)]) @ T_world_hand)
            world.step(0.02)
        assert world.object_pose()[2, 3] > model.rest_height() + 0.07  # lifted with the hand


def test_the_same_grasp_reads_the_same():
    model = load_object("box")
    with GraspWorld(model) as first, GraspWorld(model) as second:
        a, b = side_grasp(first, model)[1], side_grasp(second, model)[1]
    assert len(a) == len(b)
    assert all(np.array_equal(x.tactile[p], y.tactile[p]) for x, y in zip(a, b) for p in x.tactile)
