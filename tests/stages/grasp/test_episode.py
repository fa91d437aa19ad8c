import math

import numpy as np
import pytest

from schemas.errors import InputError
from stages.common import se3
from stages.common.bullet import pybullet
from stages.grasp.episode import APPROACH_STEP, guarded_approach, resting_pose, run_grasp
from stages.grasp.objects import grasp_object
from stages.grasp.strategies import GraspPlan
from stages.grasp.world import GraspWorld, GraspWorldParams

CYLINDER = grasp_object("cylinder")


def test_the_guarded_move_stops_one_step_before_the_first_touch():
    with GraspWorld(CYLINDER) as world:
        T = se3.from_euler6([0, 0, 0, 0, 0, CYLINDER.rest_height()])
        world.place_object(T)
        plan = GraspPlan("side", np.array([1.0, 0.0, 0.0]), 0.0, "parallel", 0.0, math.radians(-80), 0.0)
        world.preshape(plan.rotation, plan.proximal, plan.distal)
        pose = guarded_approach(world, plan, T[:3, 3], standoff=0.0)
        world.place_hand(pose)
        assert not world.hand_touches("object")
        closer = pose.copy()
        closer[:3, 3] += APPROACH_STEP * plan.approach
        world.place_hand(closer)
        assert world.hand_touches("object")
        backed = guarded_approach(world, plan, T[:3, 3], standoff=0.02)
        np.testing.assert_allclose(pose[:3, 3] - backed[:3, 3], 0.02 * plan.approach, atol=1e-12)


def test_a_grasp_records_its_sequence_from_the_first_contact_and_its_labels():
    with GraspWorld(CYLINDER) as world:
        episode = run_grasp(world, "side", np.random.default_rng(1))
    assert episode is not None and len(episode.samples) >= 2
    first = episode.samples[0]
    assert any(image.max() > 0 for image in first.tactile.values())
    assert episode.outcome.level in ("none", "reached", "lifted", "transported", "rotated", "pushed")
    assert episode.qualities["epsilon_force"] >= 0.0
    assert abs(episode.plan.angle_to_gravity() - math.pi / 2) <= math.radians(20) + 1e-9
    # the pose percept is relative to where the robot perceived the object (the plan's nominal pose),
    # not to where it really stands
    np.testing.assert_allclose(episode.T_world_perceived, resting_pose(CYLINDER, "standing"))
    assert np.linalg.norm(episode.T_world_perceived[:3, 3] - episode.T_world_object[:3, 3]) > 1e-4
    np.testing.assert_allclose(episode.T_object_hand, se3.relative(episode.T_world_perceived, episode.T_world_hand))


def test_an_object_lies_on_its_side_with_its_lowest_point_on_the_table():
    bottle = grasp_object("bottle")
    standing, lying = resting_pose(bottle, "standing"), resting_pose(bottle, "lying")
    vertices, _ = bottle.mesh()
    for T in (standing, lying):
        assert se3.transform_points(T, vertices)[:, 2].min() == pytest.approx(0.0, abs=1e-12)
    assert abs(lying[:3, 2] @ [0, 0, 1]) < 1e-12  # the bottle's axis lies flat
    assert lying[2, 3] < standing[2, 3]
    with pytest.raises(InputError, match="setup.placements"):
        resting_pose(bottle, "hanging")


def test_the_worlds_object_has_the_configured_mass_and_friction():
    params = GraspWorldParams(object_friction=0.3, object_mass_scale=2.0)
    with GraspWorld(CYLINDER, params) as world:
        info = pybullet.getDynamicsInfo(world.object, -1, physicsClientId=world.client)
    assert info[0] == pytest.approx(2.0 * CYLINDER.mass) and info[1] == pytest.approx(0.3)
