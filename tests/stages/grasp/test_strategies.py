import math

import numpy as np
import pytest

from schemas.errors import InputError
from stages.common import se3
from stages.grasp.strategies import PRESHAPES, STRATEGIES, offset_pose, plan_grasp

UPRIGHT = np.eye(4)
BOX = np.array([0.1, 0.03, 0.05])


def plans(strategy, n=200, T=UPRIGHT):
    rng = np.random.default_rng(0)
    return [plan_grasp(strategy, T, BOX, rng) for _ in range(n)]


def test_side_grasps_come_0_to_20_degrees_from_above_the_horizontal_with_the_parallel_preshape():
    elevations = [math.degrees(math.asin(-p.approach[2])) for p in plans("side")]
    assert 0.0 <= min(elevations) and max(elevations) <= 20.0
    assert all(p.rotation == PRESHAPES["parallel"] for p in plans("side", 5))


def test_top_grasps_come_down_with_the_ball_preshape_and_spherical_ones_keep_the_palm_over_the_table():
    assert all(np.allclose(p.approach, [0, 0, -1]) and p.preshape == "ball" for p in plans("top", 5))
    spherical = plans("spherical", 500)
    assert max(p.approach[2] for p in spherical) <= 0.2
    assert {p.preshape for p in spherical} == set(PRESHAPES)
    assert {p.preshape for p in plans("sphere", 100)} == {"ball", "parallel"}  # the sphere's level-3 preshapes
    assert all(-90 <= math.degrees(p.proximal) <= -70 and -10 <= math.degrees(p.distal) <= 10 for p in spherical)


def test_box_grasps_lie_in_the_plane_of_gravity_and_the_long_axis_and_close_across_the_box():
    turned = se3.from_euler6([0, 0, 0.7, 0, 0, 0])
    long_axis, across = turned[:3, 0], turned[:3, 1]
    for plan in plans("box", 50, turned):
        assert abs(plan.approach @ across) < 1e-9  # in the plane of z and the long axis ...
        assert np.hypot(plan.approach @ long_axis, plan.approach[2]) == pytest.approx(1.0)
        assert plan.approach[2] <= 0.0  # ... from above
        closing = plan.hand_orientation()[:, 0]
        assert abs(abs(closing @ across) - 1.0) < 1e-9


def test_the_hand_frame_is_a_rotation_with_z_along_the_approach():
    for plan in plans("spherical", 20):
        R = plan.hand_orientation()
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(R[:, 2], plan.approach)
        assert np.linalg.det(R) == pytest.approx(1.0)


def test_pose_noise_moves_the_object_on_the_table_only():
    T = se3.from_euler6([0, 0, 0.2, 0.1, 0.2, 0.05])
    moved = offset_pose(T, np.random.default_rng(1))
    assert moved[2, 3] == T[2, 3] and np.allclose(moved[:3, 2], T[:3, 2])
    assert 0 < np.linalg.norm(moved[:2, 3] - T[:2, 3]) < 0.05


def test_an_unknown_strategy_names_the_key():
    with pytest.raises(InputError, match="strategies"):
        plan_grasp("pinch", UPRIGHT, BOX, np.random.default_rng(0))
    assert set(STRATEGIES) == {"spherical", "sphere", "side", "top", "box", "explore", "edge"}
