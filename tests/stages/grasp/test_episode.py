import math

import numpy as np

from stages.common import se3
from stages.grasp.episode import APPROACH_STEP, guarded_approach, run_grasp
from stages.grasp.objects import grasp_object
from stages.grasp.strategies import GraspPlan
from stages.grasp.world import GraspWorld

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
    np.testing.assert_allclose(episode.T_object_hand, se3.relative(episode.T_world_object, episode.T_world_hand))
