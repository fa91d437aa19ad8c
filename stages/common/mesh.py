"""Edges of triangle meshes: which triangles meet at each edge, and which edges a drawing shows."""

from __future__ import annotations

import numpy as np


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 3) unit normals of the triangles, by the right-hand rule of their vertex order."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    normals = np.cross(b - a, c - a)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def edge_faces(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every edge with the triangles on either side: (E, 2) vertex pairs (sorted), and (E,) the
    first and the second triangle, -1 where an edge borders only one (an open mesh's rim)."""
    pairs = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    owner = np.tile(np.arange(len(faces)), 3)
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    pairs, owner = pairs[order], owner[order]
    first = np.ones(len(pairs), dtype=bool)
    first[1:] = np.any(pairs[1:] != pairs[:-1], axis=1)
    starts = np.flatnonzero(first)
    counts = np.diff(np.append(starts, len(pairs)))
    second = np.where(counts >= 2, owner[np.minimum(starts + 1, len(owner) - 1)], -1)
    return pairs[starts], owner[starts], second


def feature_edges(vertices: np.ndarray, faces: np.ndarray, coplanar_deg: float = 2.5) -> np.ndarray:
    """(E, 2) the edges a wireframe draws: rims, and edges between faces that are not coplanar
    (so a box shows its 12 edges, not its faces' diagonals)."""
    pairs, a, b = edge_faces(faces)
    normals = face_normals(vertices, faces)
    rim = b < 0
    cosine = np.einsum("ei,ei->e", normals[a], normals[np.where(rim, a, b)])
    return pairs[rim | (np.abs(cosine) < np.cos(np.radians(coplanar_deg)))]
