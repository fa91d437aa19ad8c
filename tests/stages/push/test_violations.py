import numpy as np
import pytest

from stages.common import se3
from stages.push.objects import Part, load_object
from stages.push.violations import count_violations, signed_distance, violation_steps


def test_box_signed_distance_by_hand():
    part = Part("box", (0.1, 0.05, 0.02), np.eye(4))
    points = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.13, 0.09, 0.0], [0.09, 0.0, 0.0]])
    assert np.allclose(signed_distance(part, points), [-0.02, 0.1, 0.05, -0.01])


def test_cylinder_signed_distance_by_hand():
    part = Part("cylinder", (0.04, 0.06), np.eye(4))
    points = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.1], [0.07, 0.0, 0.1]])
    assert np.allclose(signed_distance(part, points), [-0.04, 0.06, 0.04, 0.05])


def test_mesh_signed_distance_inside_is_negative():
    vertices = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    part = Part("mesh", (), np.eye(4), vertices, np.zeros((1, 3), dtype=int))
    assert signed_distance(part, np.array([[0.0, 0.0, 0.5]]))[0] == pytest.approx(-0.5)


def test_finger_through_the_box_and_box_in_the_table_are_violations():
    model = load_object("box")  # half extents 0.1 x 0.06 x 0.05
    resting = se3.from_euler6(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.05]))
    sunk = se3.from_euler6(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.03]))
    poses = np.stack([resting, resting, resting, sunk])
    finger = np.array([[-0.2, 0.0, 0.05], [-0.11, 0.0, 0.05], [-0.05, 0.0, 0.05], [-0.3, 0.0, 0.05]])
    assert violation_steps(model, poses, finger, finger_radius=0.01).tolist() == [False, False, True, True]
    counts = count_violations(model, poses, finger, 0.01)
    assert {k: counts[k] for k in ("violations", "finger_violations", "ground_violations")} == {
        "violations": 2, "finger_violations": 1, "ground_violations": 1}


def test_penetration_depth_is_the_depth_summed_over_the_steps_after_the_start():
    model = load_object("box")  # half extents 0.1 x 0.06 x 0.05
    resting = se3.from_euler6(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.05]))
    sunk = se3.from_euler6(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.048]))  # 2 mm into the table
    poses = np.stack([sunk, resting, resting, sunk, sunk])
    # The tip (radius 10 mm) 3 mm, then 30 mm into the box's -x face; the start step is not scored.
    finger = np.array([[-0.09, 0.0, 0.05], [-0.107, 0.0, 0.05], [-0.08, 0.0, 0.05], [-0.3, 0.0, 0.05],
                       [-0.3, 0.0, 0.05]])
    counts = count_violations(model, poses, finger, 0.01)
    assert counts["finger_penetration"] == pytest.approx(3.0 + 30.0)
    assert counts["ground_penetration"] == pytest.approx(2.0 + 2.0)
    assert counts["finger_violations"] == 1 and counts["ground_violations"] == 0  # within the 5 mm tolerance
