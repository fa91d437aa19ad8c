import numpy as np
import pytest

from schemas.errors import InputError
from stages.common import se3
from stages.grasp.boxes import bounding_box, decompose, surface_points
from stages.grasp.episode import resting_pose
from stages.grasp.objects import grasp_object
from stages.grasp.planner import OFFSETS, MAX_APPROACH_UP, object_boxes, plan_hypotheses
from stages.push.objects import _box_mesh


def test_the_bounding_box_of_a_turned_box_mesh_is_that_box():
    vertices, _ = _box_mesh((0.1, 0.05, 0.02))
    T = se3.from_euler6([0.3, -0.7, 1.1, 0.5, -0.2, 0.1])
    box = bounding_box(se3.transform_points(T, vertices))
    assert np.allclose(np.sort(box.half_extents), [0.02, 0.05, 0.1], atol=1e-9)
    assert np.allclose(box.centre, T[:3, 3], atol=1e-9)
    longest = box.axes[:, int(np.argmax(box.half_extents))]
    assert abs(abs(longest @ T[:3, 0]) - 1.0) < 1e-9  # along the box's own long axis
    assert np.allclose(box.axes.T @ box.axes, np.eye(3), atol=1e-9) and np.linalg.det(box.axes) > 0


def test_an_l_shape_splits_into_its_two_boxes():
    lower, lower_faces = _box_mesh((0.10, 0.03, 0.02))
    upright, upright_faces = _box_mesh((0.02, 0.03, 0.08))
    vertices = np.vstack([lower, upright + [0.08, 0.0, 0.10]])
    faces = np.vstack([lower_faces, upright_faces + len(lower)])
    boxes = decompose(surface_points(vertices, faces, n=3000), max_boxes=4)
    union = 8 * (0.10 * 0.03 * 0.02 + 0.02 * 0.03 * 0.08)
    assert len(boxes) == 2
    assert sum(b.volume for b in boxes) == pytest.approx(union, rel=0.1)
    assert sum(b.volume for b in boxes) < 0.5 * bounding_box(vertices).volume


def test_points_that_span_no_volume_are_a_one_line_error():
    flat = np.random.default_rng(0).uniform(size=(20, 3)) * [1.0, 1.0, 0.0]
    with pytest.raises(InputError, match="field 'vertices'.*span no volume"):
        bounding_box(flat, source="flat.obj")
    with pytest.raises(InputError, match="needs at least 4 points"):
        bounding_box(np.zeros((3, 3)))


def test_hypotheses_on_a_cylinder_point_at_its_axis_from_above_or_the_side():
    cylinder = grasp_object("cylinder")
    T = resting_pose(cylinder, "standing")
    hypotheses = plan_hypotheses(object_boxes(cylinder), T)
    assert hypotheses and len(hypotheses) % len(OFFSETS) == 0
    assert {h.offset for h in hypotheses} == set(OFFSETS)
    axis_point, axis = T[:3, 3], T[:3, 2]
    for h in hypotheses:
        a = h.plan.approach
        assert a[2] <= MAX_APPROACH_UP  # never from below the table
        # the approach line through h.centre meets the cylinder's axis
        normal = np.cross(a, axis)
        gap = 0.0 if np.linalg.norm(normal) < 1e-9 else abs((h.centre - axis_point) @ normal) / np.linalg.norm(normal)
        assert gap < 1e-3
        closing = h.plan.hand_orientation()[:, 0]
        assert abs(closing @ a) < 1e-9
    sides = [h for h in hypotheses if abs(h.plan.approach[2]) < 0.1]
    assert len(sides) == 4 * len(OFFSETS)  # four side faces, each closing round the cylinder horizontally
    assert all(abs(h.plan.hand_orientation()[2, 0]) < 1e-6 for h in sides)


def test_an_object_too_wide_for_the_hand_has_no_hypothesis():
    from stages.push.objects import ObjectModel, Part

    slab = ObjectModel("slab", (Part("box", (0.3, 0.3, 0.3), np.eye(4)),), mass=1.0)
    assert plan_hypotheses(object_boxes(slab), np.eye(4)) == []
    with pytest.raises(InputError, match="planner.preshape"):
        plan_hypotheses(object_boxes(slab), np.eye(4), preshape="claw")


def test_a_bottle_splits_into_body_and_neck_and_plans_the_same_for_the_same_seed():
    bottle = grasp_object("bottle")
    boxes = object_boxes(bottle, seed=3)
    vertices, _ = bottle.mesh()
    assert len(boxes) == 2 and sum(b.volume for b in boxes) < 0.9 * bounding_box(vertices).volume
    first = [h.name for h in plan_hypotheses(boxes, np.eye(4))]
    assert first == [h.name for h in plan_hypotheses(object_boxes(bottle, seed=3), np.eye(4))]


def test_a_users_mesh_file_is_planned_like_a_built_in_object(tmp_path):
    vertices, faces = _box_mesh((0.025, 0.02, 0.05))  # half sizes: a 5 × 4 × 10 cm carton
    tilted = se3.transform_points(se3.from_euler6([0.0, 0.0, 0.0, 0.0, 0.0, 0.4]), vertices)
    path = tmp_path / "carton.obj"
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in tilted)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces))
    carton = grasp_object(str(path))
    [box] = object_boxes(carton)
    assert np.allclose(np.sort(box.half_extents), [0.02, 0.025, 0.05], atol=1e-6)
    hypotheses = plan_hypotheses([box], resting_pose(carton, "standing"))
    assert hypotheses and all(np.linalg.norm(h.plan.approach) == pytest.approx(1.0) for h in hypotheses)
