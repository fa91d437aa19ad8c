"""Closest points on triangle meshes, vectorised over points and triangles (Ericson, Real-Time
Collision Detection, 5.1.5). Written by hand: none of the project's libraries has it, and a mesh's
nearest vertex is a poor stand-in for its surface when the vertices lie only on its rims.
"""

from __future__ import annotations

import numpy as np

CHUNK = 256  # points per pass: bounds the (points × triangles) working arrays


def closest_on_mesh(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(N, 3) the point of the triangle mesh (`vertices` (V, 3), `faces` (F, 3)) nearest each of `points` (N, 3)."""
    points = np.asarray(points, dtype=float)
    a, b, c = (np.asarray(vertices, dtype=float)[np.asarray(faces)[:, k]] for k in range(3))
    nearest = np.empty_like(points)
    for start in range(0, len(points), CHUNK):
        chunk = points[start:start + CHUNK]
        candidates = closest_on_triangles(chunk[:, None, :], a[None], b[None], c[None])  # (n, F, 3)
        best = np.argmin(((candidates - chunk[:, None, :]) ** 2).sum(axis=2), axis=1)
        nearest[start:start + CHUNK] = candidates[np.arange(len(chunk)), best]
    return nearest


def closest_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The point of each triangle (a, b, c) nearest p; all (..., 3), broadcast together."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    bp = p - b
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    cp = p - c
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    # Inside the face: barycentric coordinates from the three areas.
    total = np.where(np.abs(va + vb + vc) > 1e-30, va + vb + vc, 1e-30)
    result = a + ab * (vb / total)[..., None] + ac * (vc / total)[..., None]
    # Then the edge and vertex regions, in the reverse of Ericson's order of tests, so that where
    # rounding lets two hold, the one his test meets first wins.
    regions = [
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), lambda: b + (c - b) * _ratio(d4 - d3, (d4 - d3) + (d5 - d6))),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), lambda: a + ac * _ratio(d2, d2 - d6)),
        ((d6 >= 0) & (d5 <= d6), lambda: np.broadcast_to(c, result.shape)),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), lambda: a + ab * _ratio(d1, d1 - d3)),
        ((d3 >= 0) & (d4 <= d3), lambda: np.broadcast_to(b, result.shape)),
        ((d1 <= 0) & (d2 <= 0), lambda: np.broadcast_to(a, result.shape)),
    ]
    for mask, point in regions:
        if mask.any():
            result = np.where(mask[..., None], point(), result)
    return result


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", u, v)


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    return (num / np.where(np.abs(den) > 1e-30, den, 1e-30))[..., None]
