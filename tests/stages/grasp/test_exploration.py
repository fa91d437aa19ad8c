import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.spatial.transform import Rotation

from schemas.errors import InputError
from stages.grasp.episode import resting_pose
from stages.grasp.exploration import EDGE_SEED, POSITION_SD, SEEDS, _turn, explore_plan, seeds_of
from stages.grasp.klr import orientation_concentration
from stages.grasp.objects import grasp_object


def test_turns_follow_the_antipodal_kernel_times_the_haar_measure():
    kappa = orientation_concentration(20.0)
    rng = np.random.default_rng(0)
    angles = np.array([Rotation.from_matrix(_turn(rng, kappa)).magnitude() for _ in range(3000)])

    def weight(t):  # cosh(κ cos(t/2)) sin²(t/2), scaled by e^−κ
        return (math.exp(kappa * (math.cos(t / 2) - 1)) + math.exp(-kappa * (math.cos(t / 2) + 1))) * math.sin(t / 2) ** 2

    norm = quad(weight, 0, math.pi)[0]
    mean = quad(lambda t: t * weight(t), 0, math.pi)[0] / norm
    sd = math.sqrt(quad(lambda t: (t - mean) ** 2 * weight(t), 0, math.pi)[0] / norm)
    assert abs(angles.mean() - mean) < 4 * sd / math.sqrt(len(angles))
    assert 10 < math.degrees(np.median(angles)) < 40  # a few tens of degrees, as "20°" says


def test_explored_grasps_scatter_about_their_seed_by_the_pose_kernel():
    model = grasp_object("detergent")
    seed = SEEDS["detergent"][0]  # the middle, standing, from the side
    T = resting_pose(model, seed.placement)
    rng = np.random.default_rng(1)
    drawn = [explore_plan("explore", seed, T, model.half_extents(), rng) for _ in range(400)]
    centres = np.array([centre for _, centre in drawn])
    assert np.allclose(centres.mean(axis=0), T[:3, 3], atol=0.005)
    assert np.allclose(centres.std(axis=0), POSITION_SD, rtol=0.15)
    tilt = np.degrees([math.acos(np.clip(plan.approach @ seed.approach, -1, 1)) for plan, _ in drawn])
    assert 5 < np.median(tilt) < 35
    thumb = np.array([plan.hand_orientation()[:, 0] for plan, _ in drawn]).mean(axis=0)
    assert abs(thumb[1]) > 0.8  # closing across the bottle's narrow side (y), as the seed says


def test_edge_grasps_come_from_above_anywhere_from_the_middle_to_the_end_of_the_top_face():
    model = grasp_object("box")
    T = resting_pose(model, EDGE_SEED.placement)
    rng = np.random.default_rng(2)
    drawn = [explore_plan("edge", EDGE_SEED, T, model.half_extents(), rng) for _ in range(200)]
    along = np.array([centre[0] for _, centre in drawn])
    assert 0.0 <= along.min() < 0.005 and model.half_extents()[0] - 0.005 < along.max() <= model.half_extents()[0]
    for plan, _ in drawn[:5]:
        assert np.allclose(plan.approach, [0, 0, -1])
        assert np.allclose(np.abs(plan.hand_orientation()[:, 0]), [0, 1, 0], atol=1e-9)  # across the narrow side


def test_exploring_an_object_without_seed_grasps_is_a_one_line_error():
    with pytest.raises(InputError, match="field 'strategies'.*seed grasps for detergent, coffee_pot only"):
        seeds_of("cylinder", "explore")
    assert seeds_of("cylinder", "edge") == (EDGE_SEED,)
