"""Rigid-body transforms (SE(3)) as homogeneous 4x4 matrices.

Conventions:
    * A transform is a float64 array of shape ``(..., 4, 4)``; leading axes
      are batch axes and broadcast like ``numpy.matmul``. Every function is
      vectorised over them.
    * ``T_I_A`` (the paper's T^{I,A}) is the pose of frame A in frame I: it
      maps A coordinates to I coordinates, ``p_I = T_I_A @ p_A``.
    * Translations are in metres, angles in radians.
    * Quaternions are scalar-last ``(x, y, z, w)``, as in
      ``scipy.spatial.transform.Rotation``.
    * ``euler6`` is the push paper's "Euler angles and a displacement":
      ``(roll, pitch, yaw, x, y, z)`` with extrinsic ``"xyz"`` angles, i.e.
      ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (roll about the fixed x axis
      first, then pitch about fixed y, then yaw about fixed z).
    * Motion between time steps (Kopicki et al., push paper) comes in two
      flavours: the inertial-frame motion left-multiplies,
      ``T_I_At1 = T_in @ T_I_At``, and the body-frame motion right-multiplies,
      ``T_I_At1 = T_I_At @ T_body``. Eqs. (3)/(4) convert between them.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

_EULER_SEQ = "xyz"  # lower case: extrinsic (fixed-axis) rotations in scipy


def _as_array(x: ArrayLike, tail: tuple[int, ...], name: str) -> np.ndarray:
    """Converts to float64 and checks the trailing (non-batch) shape."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim < len(tail) or arr.shape[-len(tail) :] != tail:
        expected = ", ".join(map(str, tail))
        raise ValueError(f"{name} must have shape (..., {expected}), got {arr.shape}")
    return arr


def _as_transform(T: ArrayLike) -> np.ndarray:
    return _as_array(T, (4, 4), "T")


def _assemble(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    """Builds ``(..., 4, 4)`` transforms from rotations and translations."""
    batch = np.broadcast_shapes(rotation.shape[:-2], position.shape[:-1])
    T = identity(batch)
    T[..., :3, :3] = rotation
    T[..., :3, 3] = position
    return T


def _rotation_of(matrices: np.ndarray, assume_valid: bool = False) -> Rotation:
    """Wraps a ``(..., 3, 3)`` stack; flattened because older scipy is 1-D only."""
    return Rotation.from_matrix(matrices.reshape(-1, 3, 3), assume_valid=assume_valid)


def identity(batch_shape: int | tuple[int, ...] = ()) -> np.ndarray:
    """Returns identity transforms of shape ``(*batch_shape, 4, 4)``."""
    shape = (batch_shape,) if isinstance(batch_shape, int) else tuple(batch_shape)
    if not shape:
        return np.eye(4)
    return np.broadcast_to(np.eye(4), (*shape, 4, 4)).copy()


def from_pos_quat(position: ArrayLike, quat_xyzw: ArrayLike) -> np.ndarray:
    """Builds transforms from positions ``(..., 3)`` [m] and quaternions ``(..., 4)``.

    Quaternions are ``(x, y, z, w)`` and need not be unit length (they are
    normalised); ``q`` and ``-q`` give the same transform. Batch axes of the two
    inputs broadcast against each other. Written out in closed form: simulation
    loops convert a pose per body per physics step, where `Rotation`'s per-call
    cost dominates.
    """
    position = _as_array(position, (3,), "position")
    quat = _as_array(quat_xyzw, (4,), "quat_xyzw")
    if quat.ndim == 1 and position.ndim == 1:  # one pose: plain floats are several times faster
        x, y, z, w = quat.tolist()
        norm = x * x + y * y + z * z + w * w
        if norm == 0.0:
            raise ValueError("Found zero norm quaternions in `quat`.")
        s = 2.0 / norm
        px, py, pz = position.tolist()
        return np.array([[1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w), px],
                         [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w), py],
                         [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y), pz],
                         [0.0, 0.0, 0.0, 1.0]])
    norm = np.einsum("...i,...i->...", quat, quat)
    if np.any(norm == 0.0):
        raise ValueError("Found zero norm quaternions in `quat`.")
    x, y, z, w = np.moveaxis(quat, -1, 0)
    s = 2.0 / norm
    rotation = np.stack([1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w),
                         s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w),
                         s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)], axis=-1)
    return _assemble(rotation.reshape(*quat.shape[:-1], 3, 3), position)


def to_pos_quat(T: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Splits transforms into positions ``(..., 3)`` [m] and unit quaternions ``(..., 4)``.

    The quaternion is canonical (``w >= 0``) so that equal rotations give
    equal quaternions despite the ``q`` / ``-q`` ambiguity.
    """
    T = _as_transform(T)
    if T.ndim == 2:  # one pose: Shepperd's method in plain floats, several times faster than `Rotation`
        return T[:3, 3].copy(), _matrix_quat(T[:3, :3].tolist())
    quat = _rotation_of(T[..., :3, :3]).as_quat(canonical=True)
    return T[..., :3, 3].copy(), quat.reshape(*T.shape[:-2], 4)


def _matrix_quat(R: list[list[float]]) -> np.ndarray:
    """The canonical unit quaternion (x, y, z, w) of a rotation matrix, from its largest diagonal
    combination (numerically safe for every rotation)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = R
    trace = m00 + m11 + m22
    if trace >= max(m00, m11, m22):
        q = [m21 - m12, m02 - m20, m10 - m01, 1.0 + trace]
    elif m00 >= m11 and m00 >= m22:
        q = [1.0 + m00 - m11 - m22, m01 + m10, m02 + m20, m21 - m12]
    elif m11 >= m22:
        q = [m01 + m10, 1.0 + m11 - m00 - m22, m12 + m21, m02 - m20]
    else:
        q = [m02 + m20, m12 + m21, 1.0 + m22 - m00 - m11, m10 - m01]
    quat = np.array(q) / math.sqrt(sum(v * v for v in q))
    if quat[3] < 0.0 or (quat[3] == 0.0 and quat[np.flatnonzero(quat)[0]] < 0.0):
        quat = -quat
    return quat


def from_euler6(v: ArrayLike) -> np.ndarray:
    """Builds transforms from ``(..., 6)`` vectors ``(roll, pitch, yaw, x, y, z)``.

    Angles [rad] are extrinsic ``"xyz"``: ``R = Rz(yaw) Ry(pitch) Rx(roll)``;
    ``(x, y, z)`` [m] is the translation. Written out in closed form rather than through
    `Rotation.from_euler`, whose per-call cost is several times that of the arithmetic on the
    small batches the product of experts converts at every optimiser generation.
    """
    v = _as_array(v, (6,), "v")
    cos, sin = np.cos(v[..., :3]), np.sin(v[..., :3])
    cx, cy, cz, sx, sy, sz = cos[..., 0], cos[..., 1], cos[..., 2], sin[..., 0], sin[..., 1], sin[..., 2]
    T = np.zeros((*v.shape[:-1], 4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 2] = cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2] = sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx
    T[..., 2, 0], T[..., 2, 1], T[..., 2, 2] = -sy, cy * sx, cy * cx
    T[..., :3, 3], T[..., 3, 3] = v[..., 3:], 1.0
    return T


def to_euler6(T: ArrayLike, assume_valid: bool = False) -> np.ndarray:
    """Returns ``(..., 6)`` vectors ``(roll, pitch, yaw, x, y, z)``, inverse of `from_euler6`.

    Roll and yaw lie in ``[-pi, pi]``, pitch in ``[-pi/2, pi/2]``. At
    pitch = +-pi/2 (gimbal lock) roll and yaw are not unique; scipy picks one
    solution and warns.

    Args:
        assume_valid: the rotation parts are known to be orthonormal (e.g. products of
            rotations): the angles are then read off the matrix in closed form, several
            times faster than through scipy, which first re-orthonormalises. Away from
            gimbal lock both agree to rounding.
    """
    T = _as_transform(T)
    if not assume_valid:
        angles = _rotation_of(T[..., :3, :3]).as_euler(_EULER_SEQ).reshape(*T.shape[:-2], 3)
        return np.concatenate([angles, T[..., :3, 3]], axis=-1)
    v = np.empty((*T.shape[:-2], 6))
    v[..., 0] = np.arctan2(T[..., 2, 1], T[..., 2, 2])
    v[..., 1] = np.arctan2(-T[..., 2, 0], np.hypot(T[..., 0, 0], T[..., 1, 0]))
    v[..., 2] = np.arctan2(T[..., 1, 0], T[..., 0, 0])
    v[..., 3:] = T[..., :3, 3]
    return v


def mean(T: ArrayLike, weights: ArrayLike) -> np.ndarray:
    """Weighted mean of ``(N, 4, 4)`` poses: the mean position, and scipy's rotation mean (the
    chordal L2 mean). The rotations are taken as valid (products of rotations), which skips
    scipy's orthonormalisation: the mean of a particle cloud is computed every frame."""
    T = _as_transform(T)
    weights = np.asarray(weights, dtype=float)
    weights = weights / weights.sum()
    return _assemble(_rotation_of(T[:, :3, :3], assume_valid=True).mean(weights=weights).as_matrix(),
                     weights @ T[:, :3, 3])


def compose(*transforms: ArrayLike) -> np.ndarray:
    """Matrix product of the transforms, left to right; identity if none are given.

    ``compose(T_I_A, T_A_B)`` is ``T_I_B``: chain poses by matching inner frames.
    """
    return functools.reduce(np.matmul, map(_as_transform, transforms), identity())


def inverse(T: ArrayLike) -> np.ndarray:
    """Inverts rigid transforms in closed form: ``(R, p) -> (R^T, -R^T p)``.

    Exact and cheaper than a general matrix inverse; turns ``T_I_A`` into ``T_A_I``.
    """
    T = _as_transform(T)
    if T.ndim == 2:
        inverted = np.eye(4)
        inverted[:3, :3] = T[:3, :3].T
        inverted[:3, 3] = -(T[:3, :3].T @ T[:3, 3])
        return inverted
    rotation_t = np.swapaxes(T[..., :3, :3], -1, -2)
    position = -np.einsum("...ij,...j->...i", rotation_t, T[..., :3, 3])
    return _assemble(rotation_t, position)


def transform_points(T: ArrayLike, points: ArrayLike) -> np.ndarray:
    """Maps points ``(..., N, 3)`` through transforms ``(..., 4, 4)``.

    With ``T = T_I_A`` and points in A coordinates, returns I coordinates.
    Batch axes broadcast, e.g. ``T`` of shape ``(K, 4, 4)`` with points
    ``(N, 3)`` gives ``(K, N, 3)``.
    """
    T = _as_transform(T)
    points = _as_array(points, (3,), "points")
    if points.ndim < 2:
        raise ValueError(f"points must have shape (..., N, 3), got {points.shape}")
    return points @ np.swapaxes(T[..., :3, :3], -1, -2) + T[..., None, :3, 3]


def rotation_angle(T: ArrayLike) -> np.ndarray:
    """Angle [rad, in ``[0, pi]``] of the rotation part of each transform.

    Uses ``atan2(sin, cos)`` from the skew and trace parts of R, which stays
    accurate near 0 and pi where ``arccos`` of the trace alone does not.
    """
    R = _as_transform(T)[..., :3, :3]
    skew = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    sin = 0.5 * np.linalg.norm(skew, axis=-1)
    cos = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(sin, cos)


def body_from_inertial(T_I_A: ArrayLike, T_in: ArrayLike) -> np.ndarray:
    """Eq. (3): re-expresses an inertial-frame motion in the body frame A_t.

    ``T_body = inv(T_I_A) @ T_in @ T_I_A``, so that ``T_in @ T_I_A == T_I_A @ T_body``.
    Body-frame motions do not depend on where the object is, which is why the
    push models predict them.
    """
    return compose(inverse(T_I_A), T_in, T_I_A)


def inertial_from_body(T_I_A: ArrayLike, T_body: ArrayLike) -> np.ndarray:
    """Eq. (4): re-expresses a body-frame motion of A_t in the inertial frame.

    ``T_in = T_I_A @ T_body @ inv(T_I_A)``; the inverse of `body_from_inertial`.
    """
    return compose(T_I_A, T_body, inverse(T_I_A))


def motion_in_inertial(T_I_At: ArrayLike, T_I_At1: ArrayLike) -> np.ndarray:
    """Inertial-frame motion ``T_in`` with ``T_I_At1 = T_in @ T_I_At``."""
    return compose(T_I_At1, inverse(T_I_At))


def motion_in_body(T_I_At: ArrayLike, T_I_At1: ArrayLike) -> np.ndarray:
    """Body-frame motion ``T_body`` with ``T_I_At1 = T_I_At @ T_body`` (pose of A_{t+1} in A_t)."""
    return relative(T_I_At, T_I_At1)


def relative(T_I_X: ArrayLike, T_I_Y: ArrayLike) -> np.ndarray:
    """Pose of frame Y in frame X, ``T_X_Y = inv(T_I_X) @ T_I_Y``, from their poses in I."""
    return compose(inverse(T_I_X), T_I_Y)


def power(T: ArrayLike, s: float) -> np.ndarray:
    """``T**s``: the share `s` of a rigid motion along its screw, ``exp(s · log T)``.

    ``power(T, 0.5)`` applied twice is ``T``; the tracker uses it to spread a motion predicted over
    one predictor step across the camera frames within it.
    """
    T = _as_transform(T)
    rotvec = _rotation_of(T[..., :3, :3]).as_rotvec().reshape(*T.shape[:-2], 3)
    log_translation = np.einsum("...ij,...j->...i", np.linalg.inv(_left_jacobian(rotvec)), T[..., :3, 3])
    scaled = s * rotvec
    rotation = Rotation.from_rotvec(scaled.reshape(-1, 3)).as_matrix().reshape(*T.shape[:-2], 3, 3)
    return _assemble(rotation, np.einsum("...ij,...j->...i", _left_jacobian(scaled), s * log_translation))


def _left_jacobian(rotvec: np.ndarray) -> np.ndarray:
    """SO(3)'s left Jacobian V(ω) = I + (1 − cos θ)/θ² [ω]× + (θ − sin θ)/θ³ [ω]×², which maps a
    twist's translation to the motion's; series near θ = 0."""
    theta = np.linalg.norm(rotvec, axis=-1)[..., None, None]
    x, y, z = rotvec[..., 0], rotvec[..., 1], rotvec[..., 2]
    zero = np.zeros_like(x)
    skew = np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2)
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    b = np.where(small, 1.0 / 6.0 - theta**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    return np.eye(3) + a * skew + b * skew @ skew
