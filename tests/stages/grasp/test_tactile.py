import numpy as np
import pytest

from stages.grasp.moments import image_moments
from stages.grasp.tactile import (DISTAL, PROXIMAL, TactileParams, deformation, ideal_image, reading, texel_centres,
                                  texel_response)

PARAMS = TactileParams()


def fine_integral(shape, point, force, params, per_texel=60):
    """Eq. (11) by brute force: a fine grid of h samples summed per texel."""
    offsets = (np.arange(per_texel) + 0.5) / per_texel
    rows = ((np.arange(shape.rows)[:, None] + offsets).reshape(-1) * shape.pitch - point[0]) * 1000
    cols = ((np.arange(shape.cols)[:, None] + offsets).reshape(-1) * shape.pitch - point[1]) * 1000
    h = deformation(rows[:, None], cols[None, :], force, params)
    cell = (shape.pitch * 1000 / per_texel) ** 2
    return h.reshape(shape.rows, per_texel, shape.cols, per_texel).sum(axis=(1, 3)) * cell


def test_a_point_force_gives_eq_12s_footprint():
    point = np.array([5.3 * PROXIMAL.pitch, 2.6 * PROXIMAL.pitch])
    image = ideal_image(PROXIMAL, point[None], [1.5], PARAMS)
    exact = fine_integral(PROXIMAL, point, 1.5, PARAMS)
    np.testing.assert_allclose(image, exact, atol=0.01 * exact.max())  # the rectangle rule, 6 x 6 per texel
    assert np.unravel_index(np.argmax(image), image.shape) == (5, 2)  # the texel under the contact
    radius_mm = np.sqrt(PARAMS.alpha / PARAMS.beta - 1.0)
    far = np.hypot((np.arange(14)[:, None] + 0.5) * 3.4 - point[0] * 1000,
                   (np.arange(6)[None, :] + 0.5) * 3.4 - point[1] * 1000) > radius_mm + 3.4
    assert np.all(image[far] == 0.0)  # nothing beyond the footprint


def test_two_forces_sum_linearly_and_only_the_normal_component_counts():
    a, b = np.array([[0.010, 0.008]]), np.array([[0.030, 0.012]])
    both = ideal_image(DISTAL, np.concatenate([a, b]), [1.0, 2.0], PARAMS)
    np.testing.assert_allclose(both, ideal_image(DISTAL, a, [1.0], PARAMS) + ideal_image(DISTAL, b, [2.0], PARAMS))
    np.testing.assert_allclose(ideal_image(DISTAL, a, [3.0], PARAMS), 3 * ideal_image(DISTAL, a, [1.0], PARAMS))
    assert not ideal_image(DISTAL, a, [-1.0], PARAMS).any()  # pulling reads nothing


def read_points(shape, points, forces, params, rng=None):
    return reading(ideal_image(shape, points, forces, params), params, rng)


def test_readings_are_noisy_saturated_whole_numbers_of_the_stated_shape():
    rng = np.random.default_rng(0)
    image = read_points(PROXIMAL, [[0.02, 0.01]], [100.0], PARAMS, rng)
    assert image.shape == (14, 6) and image.dtype == np.uint16
    assert image.max() == PARAMS.saturation
    quiet = read_points(DISTAL, np.zeros((0, 2)), np.zeros(0), PARAMS, rng)
    assert quiet.shape == (13, 6) and 0 < quiet.max() < 6 * PARAMS.noise
    assert read_points(DISTAL, [[0.02, 0.01]], [1.0], PARAMS, np.random.default_rng(1)).tolist() == \
        read_points(DISTAL, [[0.02, 0.01]], [1.0], PARAMS, np.random.default_rng(1)).tolist()


def test_moments_match_opencv_and_locate_the_press():
    cv2 = pytest.importorskip("cv2")
    image = ideal_image(PROXIMAL, [[0.024, 0.007]], [2.0], PARAMS)
    ours = image_moments(image)
    theirs = cv2.moments(image.astype(np.float64))
    np.testing.assert_allclose(ours, [theirs[k] for k in ("m00", "m10", "m01", "m20", "m11", "m02")], rtol=1e-9)
    centre_col, centre_row = ours[1] / ours[0], ours[2] / ours[0]
    assert centre_row == pytest.approx(0.024 / 0.0034 - 0.5, abs=0.1)
    assert centre_col == pytest.approx(0.007 / 0.0034 - 0.5, abs=0.1)
    assert image_moments(np.stack([image, 2 * image])).shape == (2, 6)


def test_the_texel_response_is_eq_11_of_a_force_at_each_texel_centre():
    forces = np.random.default_rng(2).uniform(0.0, 2.0, size=PROXIMAL.rows * PROXIMAL.cols)
    mapped = (texel_response(PROXIMAL, PARAMS) @ forces).reshape(PROXIMAL.rows, PROXIMAL.cols)
    np.testing.assert_allclose(mapped, ideal_image(PROXIMAL, texel_centres(PROXIMAL), forces, PARAMS), rtol=1e-12)
