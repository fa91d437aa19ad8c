"""Closest points on triangles and meshes, against brute force over the surface."""

import numpy as np

from stages.common.triangles import closest_on_mesh, closest_on_triangles
from stages.push.objects import _box_mesh


def test_each_region_of_a_triangle_gives_its_closest_point():
    a, b, c = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    cases = {(0.2, 0.2, 0.5): (0.2, 0.2, 0.0),  # above the face
             (-1.0, -1.0, 0.0): (0.0, 0.0, 0.0),  # beyond vertex a
             (2.0, -0.5, 0.0): (1.0, 0.0, 0.0),  # beyond vertex b
             (0.5, -1.0, 0.3): (0.5, 0.0, 0.0),  # beyond edge ab
             (1.0, 1.0, 0.0): (0.5, 0.5, 0.0),  # beyond edge bc
             (-0.5, 0.5, 0.0): (0.0, 0.5, 0.0)}  # beyond edge ac
    for p, expected in cases.items():
        assert np.allclose(closest_on_triangles(np.array(p), a, b, c), expected), p


def test_the_closest_point_of_a_box_mesh_is_on_its_side_not_at_a_corner():
    vertices, faces = _box_mesh((0.05, 0.05, 0.00635))  # a flat 10 cm square: vertices only at the rims
    half = np.array([0.05, 0.05, 0.00635])
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.1, 0.1, size=(300, 3)) * [1, 1, 0.1]
    nearest = closest_on_mesh(points, vertices, faces)
    # The exact answer for a box: clamp into it (for points outside it).
    outside = np.any(np.abs(points) > half, axis=1)
    assert outside.sum() > 200 and np.allclose(nearest[outside], np.clip(points[outside], -half, half))
    tip = np.array([[0.055, 0.0, 0.0]])  # 5 mm from the side, at mid-height: no vertex within 5 cm
    assert abs(np.linalg.norm(closest_on_mesh(tip, vertices, faces) - tip) - 0.005) < 1e-12
