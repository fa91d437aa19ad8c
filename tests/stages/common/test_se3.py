"""Tests for stages.common.se3: parametrisations, group laws and the push paper's frame algebra."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from stages.common import se3

ATOL = 1e-9
fast = settings(max_examples=50, deadline=None)

translations = hnp.arrays(np.float64, 3, elements=st.floats(-10.0, 10.0))
# Normalising points of the unit 4-ball gives uniformly distributed rotations.
quaternions = hnp.arrays(np.float64, 4, elements=st.floats(-1.0, 1.0)).filter(
    lambda q: 0.1 < np.linalg.norm(q) <= 1.0
)
unit_quaternions = quaternions.map(lambda q: q / np.linalg.norm(q))


@st.composite
def transforms(draw):
    return se3.from_pos_quat(draw(translations), draw(quaternions))


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def homogeneous(R, p):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def random_batch(shape, seed=0):
    rng = np.random.default_rng(seed)
    quats = rng.normal(size=(*shape, 4))
    return se3.from_pos_quat(rng.uniform(-10, 10, size=(*shape, 3)), quats)


def wrap(angle):
    return np.angle(np.exp(1j * angle))


# --- parametrisations -------------------------------------------------------


def test_identity_shapes():
    np.testing.assert_array_equal(se3.identity(), np.eye(4))
    assert se3.identity(5).shape == (5, 4, 4)
    batch = se3.identity((2, 3))
    assert batch.shape == (2, 3, 4, 4)
    np.testing.assert_array_equal(batch[1, 2], np.eye(4))
    batch[0, 0, 0, 0] = 7.0  # must be writable and not alias other entries
    assert batch[0, 1, 0, 0] == 1.0


def test_from_pos_quat_known_case():
    half = np.sqrt(0.5)  # 90 degrees about z
    T = se3.from_pos_quat([1.0, 2.0, 3.0], [0.0, 0.0, half, half])
    np.testing.assert_allclose(T, homogeneous(rot_z(np.pi / 2), [1, 2, 3]), atol=ATOL)
    assert T.dtype == np.float64


def test_from_euler6_is_extrinsic_xyz():
    roll, pitch, yaw = 0.3, -0.7, 1.9
    T = se3.from_euler6([roll, pitch, yaw, 0.1, -0.2, 0.3])
    expected = homogeneous(rot_z(yaw) @ rot_y(pitch) @ rot_x(roll), [0.1, -0.2, 0.3])
    np.testing.assert_allclose(T, expected, atol=ATOL)


@fast
@given(transforms())
def test_pos_quat_round_trip_from_matrix(T):
    position, quat = se3.to_pos_quat(T)
    assert quat[3] >= 0.0
    assert np.linalg.norm(quat) == pytest.approx(1.0, abs=ATOL)
    np.testing.assert_allclose(se3.from_pos_quat(position, quat), T, atol=ATOL)


@fast
@given(translations, unit_quaternions)
def test_pos_quat_round_trip_from_quat_up_to_sign(position, quat):
    T = se3.from_pos_quat(position, quat)
    np.testing.assert_allclose(se3.from_pos_quat(position, -quat), T, atol=ATOL)
    position_back, quat_back = se3.to_pos_quat(T)
    np.testing.assert_allclose(position_back, position, atol=ATOL)
    sign = 1.0 if quat[3] >= 0 else -1.0
    if abs(quat[3]) > 1e-6:  # at w = 0 both signs are canonical
        np.testing.assert_allclose(quat_back, sign * quat, atol=ATOL)
    assert min(np.abs(quat_back - quat).max(), np.abs(quat_back + quat).max()) < ATOL


@fast
@given(
    st.floats(-np.pi, np.pi),
    st.floats(-1.5, 1.5),  # stay away from the pitch = +-pi/2 gimbal lock
    st.floats(-np.pi, np.pi),
    translations,
)
def test_euler6_round_trip(roll, pitch, yaw, position):
    v = np.array([roll, pitch, yaw, *position])
    T = se3.from_euler6(v)
    back = se3.to_euler6(T)
    np.testing.assert_allclose(wrap(back[:3] - v[:3]), 0.0, atol=ATOL)
    np.testing.assert_allclose(back[3:], position, atol=ATOL)
    np.testing.assert_allclose(se3.from_euler6(back), T, atol=ATOL)


def test_euler6_of_valid_rotations_in_closed_form_matches_scipy():
    rng = np.random.default_rng(3)
    v = np.column_stack([rng.uniform(-np.pi, np.pi, 200), rng.uniform(-1.5, 1.5, 200),
                         rng.uniform(-np.pi, np.pi, 200), rng.normal(size=(200, 3))])
    T = se3.from_euler6(v).reshape(10, 20, 4, 4)
    np.testing.assert_allclose(se3.to_euler6(T, assume_valid=True), se3.to_euler6(T), atol=1e-9)
    np.testing.assert_allclose(se3.to_euler6(T, assume_valid=True).reshape(200, 6)[:, 1], v[:, 1], atol=1e-9)


def test_euler6_at_gimbal_lock_still_reproduces_the_transform():
    T = se3.from_euler6([0.3, np.pi / 2, 0.5, 1.0, 2.0, 3.0])
    with pytest.warns(UserWarning, match="Gimbal lock"):
        v = se3.to_euler6(T)
    np.testing.assert_allclose(se3.from_euler6(v), T, atol=ATOL)


@pytest.mark.filterwarnings("ignore:Gimbal lock")  # random rotations may land on pitch = +-pi/2
@fast
@given(transforms())
def test_euler6_and_quat_describe_the_same_transform(T):
    _, quat = se3.to_pos_quat(T)
    v = se3.to_euler6(T)
    np.testing.assert_allclose(se3.from_euler6(v), T, atol=ATOL)
    quat_via_euler = se3.to_pos_quat(se3.from_euler6(v))[1]
    assert abs(quat_via_euler @ quat) == pytest.approx(1.0, abs=ATOL)  # same rotation, up to sign


def test_bad_shapes_are_rejected():
    with pytest.raises(ValueError):
        se3.inverse(np.eye(3))
    with pytest.raises(ValueError):
        se3.from_pos_quat([0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    with pytest.raises(ValueError):
        se3.transform_points(np.eye(4), [1.0, 2.0, 3.0])


# --- group laws --------------------------------------------------------------


@fast
@given(transforms())
def test_inverse_both_orders(T):
    np.testing.assert_allclose(T @ se3.inverse(T), np.eye(4), atol=ATOL)
    np.testing.assert_allclose(se3.inverse(T) @ T, np.eye(4), atol=ATOL)
    np.testing.assert_allclose(se3.inverse(T), np.linalg.inv(T), atol=ATOL)


@fast
@given(transforms(), transforms(), transforms())
def test_compose_is_associative_left_to_right(A, B, C):
    np.testing.assert_allclose(se3.compose(A, B, C), A @ B @ C, atol=ATOL)
    np.testing.assert_allclose(
        se3.compose(se3.compose(A, B), C), se3.compose(A, se3.compose(B, C)), atol=ATOL
    )
    np.testing.assert_allclose(se3.inverse(A @ B), se3.inverse(B) @ se3.inverse(A), atol=ATOL)


def test_compose_of_nothing_is_identity():
    np.testing.assert_array_equal(se3.compose(), np.eye(4))


@fast
@given(transforms(), hnp.arrays(np.float64, (5, 3), elements=st.floats(-1.0, 1.0)))
def test_transform_points_matches_homogeneous_product(T, points):
    homog = np.concatenate([points, np.ones((5, 1))], axis=1)
    np.testing.assert_allclose(se3.transform_points(T, points), (homog @ T.T)[:, :3], atol=ATOL)


@fast
@given(unit_quaternions)
def test_rotation_angle_matches_quaternion(quat):
    expected = 2.0 * np.arctan2(np.linalg.norm(quat[:3]), abs(quat[3]))
    angle = se3.rotation_angle(se3.from_pos_quat(np.zeros(3), quat))
    assert angle == pytest.approx(expected, abs=ATOL)


def test_rotation_angle_known_cases():
    assert se3.rotation_angle(np.eye(4)) == 0.0
    assert se3.rotation_angle(homogeneous(rot_x(1e-7), [5, 0, 0])) == pytest.approx(1e-7, rel=1e-6)
    half_turn = homogeneous(rot_y(np.pi), [0, 0, 0])
    assert se3.rotation_angle(half_turn) == pytest.approx(np.pi, abs=ATOL)


# --- batching ------------------------------------------------------------------


def test_functions_are_vectorised_over_batch_axes():
    A, B = random_batch((2, 3), seed=1), random_batch((2, 3), seed=2)
    points = np.random.default_rng(3).uniform(-1, 1, size=(4, 3))
    position, quat = se3.to_pos_quat(A)
    euler6 = se3.to_euler6(A)
    assert position.shape == (2, 3, 3) and quat.shape == (2, 3, 4) and euler6.shape == (2, 3, 6)
    assert se3.transform_points(A, points).shape == (2, 3, 4, 3)
    for i in range(2):
        for j in range(3):
            a, b = A[i, j], B[i, j]
            np.testing.assert_allclose(se3.from_pos_quat(position[i, j], quat[i, j]), a, atol=ATOL)
            np.testing.assert_allclose(se3.from_euler6(euler6[i, j]), a, atol=ATOL)
            np.testing.assert_allclose(se3.inverse(A)[i, j], se3.inverse(a), atol=ATOL)
            np.testing.assert_allclose(se3.relative(A, B)[i, j], se3.relative(a, b), atol=ATOL)
            np.testing.assert_allclose(
                se3.body_from_inertial(A, B)[i, j], se3.body_from_inertial(a, b), atol=ATOL
            )
            np.testing.assert_allclose(
                se3.transform_points(A, points)[i, j], se3.transform_points(a, points), atol=ATOL
            )
            assert se3.rotation_angle(A)[i, j] == pytest.approx(se3.rotation_angle(a), abs=ATOL)


def test_batch_broadcasts_against_single_transform():
    A = random_batch((4,))
    single = A[0]
    np.testing.assert_allclose(se3.compose(single, A), single @ A, atol=ATOL)
    np.testing.assert_allclose(se3.from_pos_quat(np.zeros((4, 3)), [0, 0, 0, 1]), se3.identity(4))


# --- frame algebra (push paper, Eqs. 3 and 4) ----------------------------------


@fast
@given(transforms(), transforms())
def test_body_and_inertial_motion_reproduce_next_pose(T_I_At, T_I_At1):
    T_in = se3.motion_in_inertial(T_I_At, T_I_At1)
    T_body = se3.motion_in_body(T_I_At, T_I_At1)
    np.testing.assert_allclose(T_in @ T_I_At, T_I_At1, atol=ATOL)
    np.testing.assert_allclose(T_I_At @ T_body, T_I_At1, atol=ATOL)
    np.testing.assert_allclose(se3.body_from_inertial(T_I_At, T_in), T_body, atol=ATOL)
    np.testing.assert_allclose(se3.inertial_from_body(T_I_At, T_body), T_in, atol=ATOL)


@fast
@given(transforms(), transforms())
def test_eq3_and_eq4_are_inverse_similarity_transforms(T_I_A, motion):
    np.testing.assert_allclose(
        se3.inertial_from_body(T_I_A, se3.body_from_inertial(T_I_A, motion)), motion, atol=ATOL
    )
    np.testing.assert_allclose(
        se3.body_from_inertial(T_I_A, se3.inertial_from_body(T_I_A, motion)), motion, atol=ATOL
    )
    # A similarity transform preserves the rotation angle of the motion.
    assert se3.rotation_angle(se3.body_from_inertial(T_I_A, motion)) == pytest.approx(
        se3.rotation_angle(motion), abs=ATOL
    )


def test_body_motion_known_case():
    # Object at x = 1 facing +y (yaw 90 deg) moves 1 m along inertial +y: forward in its body frame.
    T_I_A = homogeneous(rot_z(np.pi / 2), [1, 0, 0])
    T_in = homogeneous(np.eye(3), [0, 1, 0])
    np.testing.assert_allclose(
        se3.body_from_inertial(T_I_A, T_in), homogeneous(np.eye(3), [1, 0, 0]), atol=ATOL
    )


@fast
@given(transforms(), transforms())
def test_relative_pose(T_I_X, T_I_Y):
    T_X_Y = se3.relative(T_I_X, T_I_Y)
    np.testing.assert_allclose(T_I_X @ T_X_Y, T_I_Y, atol=ATOL)
    np.testing.assert_allclose(se3.relative(T_I_Y, T_I_X), se3.inverse(T_X_Y), atol=ATOL)


def test_power_splits_a_motion_along_its_screw():
    T = se3.from_euler6([0.3, -0.2, 0.9, 0.05, -0.02, 0.01])
    half = se3.power(T, 0.5)
    np.testing.assert_allclose(half @ half, T, atol=1e-12)
    thirds = se3.power(np.stack([T, se3.identity()]), 1.0 / 3.0)
    np.testing.assert_allclose(thirds[0] @ thirds[0] @ thirds[0], T, atol=1e-12)
    np.testing.assert_allclose(thirds[1], np.eye(4), atol=1e-15)
    np.testing.assert_allclose(se3.rotation_angle(half), 0.5 * se3.rotation_angle(T), atol=1e-12)
