"""Analytic grasp qualities on the contacts (TRO paper, Section IV-A): ε_f, ε_τ and ε_cmc.

The grasp wrench space is built as Ferrari and Canny propose: every contact's friction cone is
represented by `cone_edges` unit forces on its rim, and the convex hull of all contacts' forces
(force space) and of their torques d × f about the centre of mass (torque space) is taken. The
paper keeps the two spaces apart rather than weighing torque against force; ε is the radius of the
largest ball about the origin inside each hull, zero when the origin is outside or the hull is
flat (the grasp cannot resist some direction at all). ε_cmc is the distance from the contacts'
centroid to the centre of mass. The hulls are scipy's (Qhull).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError


def cone_forces(normals: np.ndarray, friction: float, cone_edges: int = 8) -> np.ndarray:
    """(K, cone_edges, 3) unit forces on the rim of each contact's friction cone.

    Args:
        normals: (K, 3) unit contact normals pointing into the object (the way the finger pushes).
        friction: Coulomb coefficient μ; 0 leaves only the normal force (every edge equal).
    """
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    helper = np.where(np.abs(normals[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    first = np.cross(normals, helper)
    first /= np.linalg.norm(first, axis=1, keepdims=True)
    second = np.cross(normals, first)
    angles = 2.0 * np.pi * np.arange(cone_edges) / cone_edges
    rim = np.cos(angles)[None, :, None] * first[:, None] + np.sin(angles)[None, :, None] * second[:, None]
    forces = normals[:, None] + friction * rim
    return forces / np.linalg.norm(forces, axis=2, keepdims=True)


def ball_radius(points: np.ndarray) -> float:
    """Radius of the largest origin-centred ball inside the convex hull of `points` (N, 3);
    0 when the origin is not strictly inside or the points span less than 3 dimensions."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(points) < 4 or np.linalg.matrix_rank(points - points.mean(axis=0), tol=1e-9) < 3:
        return 0.0
    try:
        hull = ConvexHull(points)
    except QhullError:
        return 0.0
    # Facets are n·x + d ≤ 0 inside, with unit n: the origin's distance to each is −d.
    return float(max(0.0, np.min(-hull.equations[:, 3])))


def grasp_qualities(points: np.ndarray, normals: np.ndarray, centre_of_mass: np.ndarray, friction: float,
                    cone_edges: int = 8) -> dict[str, float]:
    """ε_f, ε_τ (torques in N·m per N of contact force) and ε_cmc (m) of point contacts.

    Args:
        points: (K, 3) contact points, m.
        normals: (K, 3) unit normals into the object.
        centre_of_mass: (3,) the torque origin.
        friction: Coulomb coefficient μ.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(points) == 0:
        return {"epsilon_force": 0.0, "epsilon_torque": 0.0, "epsilon_cmc": float("nan")}
    forces = cone_forces(normals, friction, cone_edges)
    arms = points - np.asarray(centre_of_mass, dtype=float)
    torques = np.cross(arms[:, None], forces)
    return {"epsilon_force": ball_radius(forces.reshape(-1, 3)),
            "epsilon_torque": ball_radius(torques.reshape(-1, 3)),
            "epsilon_cmc": float(np.linalg.norm(points.mean(axis=0) - centre_of_mass))}
