"""Impenetrability checks of predicted motion: the finger inside the object, the object in the table.

The paper's Fig. 4 argument for local experts is that a global predictor lets the finger pass
through the object; counting such steps measures it, and summing the depths over the steps
tells a graze from a pass-through. Signed distances are exact for box and cylinder parts and use
the convex hull for mesh parts.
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


def penetration_depths(model: ObjectModel, T_world_object: np.ndarray, finger: np.ndarray,
                       finger_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Per step (T,), how deep (m, 0 when clear) a predicted pose puts the finger tip into the
    object, and the object's lowest point into the table.

    Args:
        model: the object.
        T_world_object: (T, 4, 4) predicted object poses.
        finger: (T, 3) finger tip centres, world frame.
        finger_radius: tip radius, m.
    """
    distance = np.full(len(finger), np.inf)
    for part in model.parts:
        T_part_world = se3.inverse(T_world_object @ part.T_object_part)
        local = np.einsum("tij,tj->ti", T_part_world[:, :3, :3], finger) + T_part_world[:, :3, 3]
        distance = np.minimum(distance, signed_distance(part, local))
    vertices, _ = model.mesh()
    lowest = se3.transform_points(T_world_object, vertices)[..., 2].min(axis=-1)
    return np.maximum(finger_radius - distance, 0.0), np.maximum(-lowest, 0.0)


def violation_kinds(model: ObjectModel, T_world_object: np.ndarray, finger: np.ndarray, finger_radius: float,
                    tolerance: float = TOLERANCE) -> tuple[np.ndarray, np.ndarray]:
    """Per step (T,), whether a predicted pose puts the finger inside the object, and whether it
    puts the object into the table, deeper than `tolerance` (m: what still counts as touching)."""
    finger_depth, ground_depth = penetration_depths(model, T_world_object, finger, finger_radius)
    return finger_depth > tolerance, ground_depth > tolerance


def violation_steps(model: ObjectModel, T_world_object: np.ndarray, finger: np.ndarray, finger_radius: float,
                    tolerance: float = TOLERANCE) -> np.ndarray:
    """Per step (T,), whether a predicted pose breaks impenetrability in either way."""
    finger_inside, below_table = violation_kinds(model, T_world_object, finger, finger_radius, tolerance)
    return finger_inside | below_table


def count_violations(model: ObjectModel, T_world_object: np.ndarray, finger: np.ndarray,
                     finger_radius: float) -> dict[str, float]:
    """Predicted steps after the start that break impenetrability: `violations` in either way,
    `finger_violations` with the finger inside the object, `ground_violations` with the object
    in the table (a step may count in both); and `finger_penetration`, `ground_penetration`, the
    depths summed over those steps after the start (mm·steps, every depth counted, no tolerance)."""
    finger_depth, ground_depth = (depth[1:] for depth in penetration_depths(model, T_world_object, finger,
                                                                           finger_radius))
    finger_inside, below_table = finger_depth > TOLERANCE, ground_depth > TOLERANCE
    return {"violations": int((finger_inside | below_table).sum()), "finger_violations": int(finger_inside.sum()),
            "ground_violations": int(below_table.sum()), "finger_penetration": 1000.0 * float(finger_depth.sum()),
            "ground_penetration": 1000.0 * float(ground_depth.sum())}
