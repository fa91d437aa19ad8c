"""Impenetrability checks of predicted motion: the finger inside the object, the object in the table.

The paper's Fig. 4 argument for local experts is that a global predictor lets the finger pass
through the object; counting such steps measures it. Signed distances are exact for box and
cylinder parts and use the convex hull for mesh parts.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from stages.common import se3
from stages.push.objects import ObjectModel, Part

TOLERANCE = 0.005  # m: deeper than tracker noise and finger lag, so only real penetration counts


def signed_distance(part: Part, points: np.ndarray) -> np.ndarray:
    """Signed distance (m, negative inside) of points given in the part's frame to the part's surface."""
    if part.shape == "mesh":
        hull = ConvexHull(part.vertices)
        return (points @ hull.equations[:, :3].T + hull.equations[:, 3]).max(axis=-1)
    if part.shape == "box":
        excess = np.abs(points) - np.asarray(part.size)
    else:
        radius, half_height = part.size
        excess = np.stack([np.linalg.norm(points[..., :2], axis=-1) - radius, np.abs(points[..., 2]) - half_height], -1)
    outside = np.linalg.norm(np.maximum(excess, 0.0), axis=-1)
    return outside + np.minimum(excess.max(axis=-1), 0.0)


def violation_kinds(model: ObjectModel, T_world_object: np.ndarray, finger: np.ndarray, finger_radius: float,
                    tolerance: float = TOLERANCE) -> tuple[np.ndarray, np.ndarray]:
    """Per step (T,), whether a predicted pose puts the finger inside the object, and whether it
    puts the object into the table.

    Args:
        model: the object.
        T_world_object: (T, 4, 4) predicted object poses.
        finger: (T, 3) finger tip centres, world frame.
        finger_radius: tip radius, m.
        tolerance: penetration depth that still counts as touching, m.
    """
    distance = np.full(len(finger), np.inf)
    for part in model.parts:
        T_part_world = se3.inverse(T_world_object @ part.T_object_part)
        local = np.einsum("tij,tj->ti", T_part_world[:, :3, :3], finger) + T_part_world[:, :3, 3]
        distance = np.minimum(distance, signed_distance(part, local))
    vertices, _ = model.mesh()
    lowest = se3.transform_points(T_world_object, vertices)[..., 2].min(axis=-1)
    return distance < finger_radius - tolerance, lowest < -tolerance


def violation_steps(model: ObjectModel, T_world_object: np.ndarray, finger: np.ndarray, finger_radius: float,
                    tolerance: float = TOLERANCE) -> np.ndarray:
    """Per step (T,), whether a predicted pose breaks impenetrability in either way."""
    finger_inside, below_table = violation_kinds(model, T_world_object, finger, finger_radius, tolerance)
    return finger_inside | below_table


def count_violations(model: ObjectModel, T_world_object: np.ndarray, finger: np.ndarray,
                     finger_radius: float) -> dict[str, int]:
    """Predicted steps after the start that break impenetrability: `violations` in either way,
    `finger_violations` with the finger inside the object, `ground_violations` with the object
    in the table (a step may count in both)."""
    finger_inside, below_table = (kind[1:] for kind in violation_kinds(model, T_world_object, finger, finger_radius))
    return {"violations": int((finger_inside | below_table).sum()), "finger_violations": int(finger_inside.sum()),
            "ground_violations": int(below_table.sum())}
