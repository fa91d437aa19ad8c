import numpy as np
import pytest

from stages.grasp.quality import ball_radius, cone_forces, grasp_qualities

PINCH_POINTS = np.array([[-0.03, 0.0, 0.0], [0.03, 0.0, 0.0]])
PINCH_NORMALS = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])  # each finger pushes inwards


def test_a_symmetric_pinch_resists_forces_only_with_friction():
    with_friction = grasp_qualities(PINCH_POINTS, PINCH_NORMALS, np.zeros(3), friction=0.5)
    without = grasp_qualities(PINCH_POINTS, PINCH_NORMALS, np.zeros(3), friction=0.0)
    assert with_friction["epsilon_force"] > 0.1
    assert without["epsilon_force"] == 0.0
    assert with_friction["epsilon_cmc"] == pytest.approx(0.0)
    # two point contacts on one line cannot resist a torque about that line
    assert with_friction["epsilon_torque"] == 0.0


def test_three_fingers_around_a_cylinder_resist_torques_too_and_an_offset_grasp_shows_in_cmc():
    angles = np.radians([90.0, 210.0, 330.0])
    points = np.column_stack([0.04 * np.cos(angles), 0.04 * np.sin(angles), [0.01, -0.01, 0.0]])
    normals = -points / np.linalg.norm(points, axis=1, keepdims=True)
    centred = grasp_qualities(points, normals, np.zeros(3), friction=0.6)
    assert centred["epsilon_force"] > 0 and centred["epsilon_torque"] > 0
    shifted = grasp_qualities(points, normals, np.array([0.0, 0.0, 0.08]), friction=0.6)
    assert shifted["epsilon_cmc"] == pytest.approx(0.08, abs=1e-9)


def test_cone_edges_lie_at_the_friction_angle():
    forces = cone_forces(np.array([[0.0, 0.0, 1.0]]), friction=0.5, cone_edges=6)
    assert forces.shape == (1, 6, 3)
    np.testing.assert_allclose(np.degrees(np.arccos(forces[0, :, 2])), np.degrees(np.arctan(0.5)))


def test_the_ball_is_zero_when_the_origin_is_outside():
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    assert ball_radius(cube - 0.5) == pytest.approx(0.5)
    assert ball_radius(cube + 0.1) == 0.0
