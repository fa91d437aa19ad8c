"""The frames and transforms the push predictors condition on (push paper, Sections II–IV).

Frames, all from observed poses and the object model only:
- B: the object frame; A: the finger frame, at the tip centre with x along the push's horizontal
  direction and z up (the sphere tip has no orientation of its own, so the push gives it one,
  which makes every feature independent of the world's yaw, as the body frames of Eq. (3) intend);
- O: the ground. The table is uniform, so instead of one fixed O the relation of B to the ground is
  the gravity direction seen from B and B's height: what T^{B,O} tells that does not depend on
  where on the table the object stands;
- A^l, B^l: local frames at the points of closest proximity of finger and object (Eqs. 8–9), z
  along the contact normal (out of the object), x horizontal where possible;
- B^{S_k}: local shape frames on object parts (polyflap flange edges, box bottom edges, cylinder
  rims), each with its ground patch E^{S_k} directly below it (Eq. 11).

Rotations that condition a density are given as the first two columns of the rotation matrix,
which is continuous (Euler angles wrap); the predicted motions are the paper's 6 numbers.
"""

from __future__ import annotations

import math

import numpy as np

from stages.common import se3
from stages.common.triangles import closest_on_mesh
from stages.push.objects import ObjectModel, Part

GRAVITY = np.array([0.0, 0.0, -1.0])
# Scales of the global features (finger motion m, relative position m, rotation columns, gravity
# direction, height m): how much of each is a meaningful difference; set once for every experiment.
GLOBAL_FEATURE_SCALES = (0.001,) * 3 + (0.01,) * 3 + (0.1,) * 6 + (0.05,) * 3 + (0.004,)


def finger_frames(finger: np.ndarray, push_yaw: float) -> np.ndarray:
    """T^{I,A} for finger tip positions (T, 3): x along the push, z up."""
    v = np.zeros((len(finger), 6))
    v[:, 2], v[:, 3:] = push_yaw, finger
    return se3.from_euler6(v)


def push_yaw(finger: np.ndarray) -> float:
    """The horizontal direction of a finger path, rad (0 when the finger does not move sideways)."""
    delta = finger[-1, :2] - finger[0, :2]
    return float(math.atan2(delta[1], delta[0])) if np.linalg.norm(delta) > 1e-9 else 0.0


def rotation_features(T: np.ndarray) -> np.ndarray:
    """(..., 6): the first two columns of the rotation part, a continuous code for a rotation."""
    return np.concatenate([T[..., :3, 0], T[..., :3, 1]], axis=-1)


def ground_features(T_world_frame: np.ndarray) -> np.ndarray:
    """(..., 4): the gravity direction in the frame and the frame's height above the table (m)."""
    gravity = np.einsum("...ji,j->...i", T_world_frame[..., :3, :3], GRAVITY)
    return np.concatenate([gravity, T_world_frame[..., 2:3, 3]], axis=-1)


def global_features(T_world_object: np.ndarray, finger: np.ndarray, finger_next: np.ndarray,
                    yaw: float) -> np.ndarray:
    """The conditioning of P_global and of the regression (Eqs. 2, 6), (N, 16).

    Columns: finger motion T^{A_t,A_{t+1}} in A_t (3: the tip does not turn), T^{A_t,B_t} (3
    translation + 6 rotation), and B's relation to the ground (4).
    """
    T_A = finger_frames(finger, yaw)
    finger_motion = se3.motion_in_body(T_A, finger_frames(finger_next, yaw))[:, :3, 3]
    T_A_B = se3.relative(T_A, T_world_object)
    return np.concatenate([finger_motion, T_A_B[:, :3, 3], rotation_features(T_A_B),
                           ground_features(T_world_object)], axis=1)


def closest_surface_points(model: ObjectModel, points_in_object: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                                          np.ndarray]:
    """For points (N, 3) in the object frame: closest surface point, outward normal, signed distance."""
    best = None
    for part in model.parts:
        T_part_object = se3.inverse(part.T_object_part)
        local = se3.transform_points(T_part_object, points_in_object)
        surface, normal, distance = _closest_on_part(part, local)
        surface = se3.transform_points(part.T_object_part, surface)
        normal = normal @ part.T_object_part[:3, :3].T
        if best is None:
            best = [surface, normal, distance]
            continue
        closer = distance < best[2]
        best[0][closer], best[1][closer], best[2][closer] = surface[closer], normal[closer], distance[closer]
    return best[0], best[1], best[2]


def _closest_on_part(part: Part, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if part.shape == "box":
        half = np.asarray(part.size)
        clamped = np.clip(p, -half, half)
        inside = np.all(np.abs(p) <= half, axis=1)
        # Inside a box the nearest face decides; outside, the clamped point does.
        face = np.argmin(half - np.abs(p), axis=1)
        pushed = clamped.copy()
        pushed[np.arange(len(p)), face] = np.sign(p[np.arange(len(p)), face]) * half[face]
        surface = np.where(inside[:, None], pushed, clamped)
    elif part.shape == "cylinder":
        radius, half_height = part.size
        rho = np.linalg.norm(p[:, :2], axis=1, keepdims=True)
        direction = np.where(rho > 1e-12, p[:, :2] / np.maximum(rho, 1e-12), [[1.0, 0.0]])
        radial = np.minimum(rho, radius)
        surface = np.column_stack([direction * radial, np.clip(p[:, 2], -half_height, half_height)])
        inside = (rho[:, 0] <= radius) & (np.abs(p[:, 2]) <= half_height)
        to_side, to_cap = radius - rho[:, 0], half_height - np.abs(p[:, 2])
        side = inside & (to_side < to_cap)
        cap = inside & ~side
        surface[side, :2] = direction[side] * radius
        surface[cap, 2] = np.sign(p[cap, 2]) * half_height
    else:  # a mesh: the nearest point of its triangles (unsigned: the inside of a mesh is not told)
        surface = closest_on_mesh(p, part.vertices, part.faces)
        inside = np.zeros(len(p), dtype=bool)
    offset = p - surface
    distance = np.linalg.norm(offset, axis=1)
    normal = offset / np.maximum(distance, 1e-12)[:, None]
    if np.any(inside):  # inside, the normal points out through the nearest face
        normal[inside] = -normal[inside]
        distance[inside] = -distance[inside]
    degenerate = np.abs(distance) < 1e-9
    normal[degenerate] = [0.0, 0.0, 1.0]
    return surface, normal, distance


def contact_frames(model: ObjectModel, T_world_object: np.ndarray, finger: np.ndarray,
                   finger_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Local frames at the points of closest proximity (Fig. 3).

    Returns:
        T^{B,B^l} (N, 4, 4): B^l in the object frame, z along the outward normal towards the finger;
        gap (N,): finger surface to object surface along that normal, m (negative when penetrating).
    """
    finger_in_object = np.einsum("nji,nj->ni", T_world_object[:, :3, :3], finger - T_world_object[:, :3, 3])
    surface, normal, distance = closest_surface_points(model, finger_in_object)
    up_in_object = T_world_object[:, 2, :3]  # world z seen from the object
    x = np.cross(up_in_object, normal)
    weak = np.linalg.norm(x, axis=1) < 1e-6  # normal vertical: any horizontal x will do
    x[weak] = np.cross(np.array([0.0, 1.0, 0.0]), normal[weak])
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(normal, x)
    T = np.zeros((len(finger), 4, 4))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3], T[:, 3, 3] = x, y, normal, surface, 1.0
    return T, distance - finger_radius


def local_features(T_B_Bl: np.ndarray, gap: np.ndarray, T_world_object: np.ndarray, finger: np.ndarray,
                   finger_next: np.ndarray) -> np.ndarray:
    """Conditioning of P_local (Eq. 7), (N, 4): T^{A^l,B^l} as the gap along the normal, and the
    finger motion T^{A^l_t,A^l_{t+1}} in the local axes (A^l shares B^l's axes at the finger surface)."""
    R_world_local = np.einsum("nij,njk->nik", T_world_object[:, :3, :3], T_B_Bl[:, :3, :3])
    motion = np.einsum("nji,nj->ni", R_world_local, finger_next - finger)
    return np.column_stack([gap, motion])


def shape_frames(model: ObjectModel) -> np.ndarray:
    """T^{B,S_k} (K, 4, 4): where the local shape experts sit on this object.

    Polyflaps: the free edge of each flange and the hinge. Boxes and meshes: the midpoints of the
    four bottom edges of the bounding box (the paper's 4 box edges). Cylinders: four points around
    each bottom rim. Frames keep the object's axes.
    """
    cylinders = [part for part in model.parts if part.shape == "cylinder"]
    if model.name.startswith("polyflap"):
        # Flange part frames run from the hinge (local x = -half) to the free edge (x = +half).
        base, raised = model.parts
        local = [(base, base.size[0]), (raised, raised.size[0]), (base, -base.size[0])]
        positions = [se3.transform_points(part.T_object_part, np.array([[x, 0.0, 0.0]]))[0] for part, x in local]
    elif cylinders:
        angles = np.arange(4) * math.pi / 2.0
        positions = [se3.transform_points(part.T_object_part,
                                          np.array([[part.size[0] * math.cos(a), part.size[0] * math.sin(a),
                                                     -part.size[1]]]))[0]
                     for part in cylinders for a in angles]
    else:
        half = model.half_extents()
        positions = [[half[0], 0.0, -half[2]], [-half[0], 0.0, -half[2]], [0.0, half[1], -half[2]],
                     [0.0, -half[1], -half[2]]]
    T = np.repeat(np.eye(4)[None], len(positions), axis=0)
    T[:, :3, 3] = np.asarray(positions)
    return T


def levelled_frames(T_world_object: np.ndarray, T_B_S: np.ndarray) -> np.ndarray:
    """(N, K, 4, 4) frames in B at the shape frames' origins, levelled: z along the world's up.

    The shape experts judge a part's motion against the table in these: lifting, sinking and
    tilting, which the table constrains, are their z and roll and pitch whatever way the object
    lies; sliding across the table and turning about the up axis are their x, y and yaw. The
    x axis is the object's x made horizontal (its y where the object's x points up).
    """
    up = T_world_object[:, 2, :3]  # world z seen from the object, (N, 3)
    axis = np.broadcast_to(np.array([1.0, 0.0, 0.0]), up.shape).copy()
    axis[np.abs(up[:, 0]) > 0.9] = (0.0, 1.0, 0.0)
    x = axis - np.sum(axis * up, axis=1, keepdims=True) * up
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    T = np.zeros((len(up), len(T_B_S), 4, 4))
    T[..., :3, 0], T[..., :3, 1], T[..., :3, 2] = x[:, None], np.cross(up, x)[:, None], up[:, None]
    T[..., :3, 3], T[..., 3, 3] = T_B_S[None, :, :3, 3], 1.0
    return T


def shape_features(T_world_object: np.ndarray, T_B_S: np.ndarray) -> np.ndarray:
    """Conditioning of P_shape,k (Eq. 11): each frame's relation to its ground patch, (N, K, 4)."""
    T_world_S = np.einsum("nij,kjl->nkil", T_world_object, T_B_S)
    return ground_features(T_world_S)


def motion_in_frames(T_body: np.ndarray, T_B_X: np.ndarray, T_X_B: np.ndarray | None = None) -> np.ndarray:
    """An object motion in B's body frame seen in frames X rigidly attached to B (Eqs. 8b, 12).

    Args:
        T_body: (..., 4, 4) body-frame motions T^{B_t,B_{t+1}}.
        T_B_X: (..., 4, 4) the frames' poses in B (broadcast against T_body).
        T_X_B: their inverses, if already known (the optimiser maps many candidates per step).

    Returns:
        (..., 4, 4) the motions T^{X_t,X_{t+1}} = (T^{B,X})^{-1} T^{B_t,B_{t+1}} T^{B,X}.
    """
    return (se3.inverse(T_B_X) if T_X_B is None else T_X_B) @ T_body @ T_B_X
