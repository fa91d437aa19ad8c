"""Minimum-volume bounding boxes, and an object split into a few of them: the shape a box-based
grasp planner reasons about (BADGr, after Huebner et al.'s box decomposition; ICRA paper III).

No library of ours fits oriented minimum-volume boxes, so they are written here. A box is sought
among the orientations that lay one of its faces on a face of the point set's convex hull, the
other two axes by rotating calipers on the hull's projection into that face: exact for boxes and
prisms, and the common approximation of O'Rourke's exact algorithm otherwise. The split is greedy:
the box whose best cut (a plane across one of its axes) shrinks the total volume most is split,
while the cut saves at least `min_gain` of that box's volume. Hull faces whose normals agree to
about a degree count as one orientation, which keeps curved objects fast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from schemas.errors import InputError


@dataclass(frozen=True)
class Box:
    """An oriented box: its centre, its axes (columns, right-handed) and half extents along them,
    all in the frame of the points it bounds."""

    centre: np.ndarray  # (3,)
    axes: np.ndarray  # (3, 3), column i is axis i
    half_extents: np.ndarray  # (3,)

    @property
    def volume(self) -> float:
        return 8.0 * float(np.prod(self.half_extents))

    def pose(self) -> np.ndarray:
        """(4, 4) the box frame in the points' frame."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.axes, self.centre
        return T

    def local(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) `points` in the box frame."""
        return (np.asarray(points, dtype=float) - self.centre) @ self.axes


def bounding_box(points: np.ndarray, source: str = "mesh") -> Box:
    """The (approximately) minimum-volume box around `points` (N, 3).

    Raises:
        InputError: fewer than four points, or points that span no volume (all on a plane).
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4:
        raise InputError(f"needs at least 4 points in 3-D to bound, got shape {points.shape}", source=source,
                         field="vertices")
    try:
        hull = ConvexHull(points)
    except QhullError:
        raise InputError("the points span no volume (they lie on a plane or a line)", source=source,
                         field="vertices") from None
    corners = points[hull.vertices]
    best = None
    normals = hull.equations[:, :3]
    _, distinct = np.unique(np.round(normals, 2), axis=0, return_index=True)  # faces alike to a degree: once
    for normal in normals[np.sort(distinct)]:
        u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(normal, u)
        in_plane, area = _min_area_rectangle(corners @ np.column_stack([u, v]))
        axes = np.column_stack([u, v]) @ in_plane
        frame = np.column_stack([axes, np.cross(axes[:, 0], axes[:, 1])])
        local = corners @ frame
        low, high = local.min(axis=0), local.max(axis=0)
        volume = float(np.prod(high - low))
        if best is None or volume < best[0] - 1e-15:
            best = (volume, frame, low, high)
    _, frame, low, high = best
    return Box(frame @ ((low + high) / 2), frame, (high - low) / 2)


def _min_area_rectangle(points: np.ndarray) -> tuple[np.ndarray, float]:
    """The rotation (2, 2; columns the rectangle's axes) of the least-area rectangle around 2-D
    `points`, and its area: one of its sides lies along an edge of their hull."""
    try:
        ring = points[ConvexHull(points).vertices]
    except QhullError:  # collinear in this projection: any rectangle along the line is flat
        ring = points
    edges = np.roll(ring, -1, axis=0) - ring
    angles = np.unique(np.round(np.arctan2(edges[:, 1], edges[:, 0]) % (np.pi / 2), 12))
    c, s = np.cos(angles), np.sin(angles)
    x = ring[None, :, 0] * c[:, None] + ring[None, :, 1] * s[:, None]
    y = -ring[None, :, 0] * s[:, None] + ring[None, :, 1] * c[:, None]
    areas = (x.max(axis=1) - x.min(axis=1)) * (y.max(axis=1) - y.min(axis=1))
    k = int(np.argmin(areas))
    return np.array([[c[k], -s[k]], [s[k], c[k]]]), float(areas[k])


def decompose(points: np.ndarray, max_boxes: int = 4, min_gain: float = 0.15, cuts: int = 9,
              source: str = "mesh") -> list[Box]:
    """Boxes that together bound `points` (N, 3) tighter than one: at most `max_boxes`, each cut
    saving at least `min_gain` of the volume of the box it splits. `cuts` positions are tried
    across each axis of a box; each side must keep at least 4 points that span a volume."""
    if max_boxes < 1:
        raise InputError("must be at least 1", source="config", field="planner.max_boxes")
    pieces = [(bounding_box(points, source), np.asarray(points, dtype=float))]
    while len(pieces) < max_boxes:
        best = None
        for index, (box, inside) in enumerate(pieces):
            split = _best_cut(box, inside, cuts)
            if split is not None and split[0] >= min_gain * box.volume and (best is None or split[0] > best[1][0]):
                best = (index, split)
        if best is None:
            break
        index, (_, halves) = best
        pieces[index:index + 1] = halves
    return [box for box, _ in pieces]


def _best_cut(box: Box, points: np.ndarray, cuts: int):
    """(volume saved, [(box, points)] × 2) of the best plane cut across one of `box`'s axes, or None.
    Cuts are ranked by the halves' boxes along `box`'s own axes (cheap), and the best one's halves
    then get their own minimum-volume boxes."""
    local = box.local(points)
    ranked = []
    for axis in range(3):
        for t in np.linspace(-box.half_extents[axis], box.half_extents[axis], cuts + 2)[1:-1]:
            below = local[:, axis] <= t
            if below.sum() < 4 or (~below).sum() < 4:
                continue
            volume = sum(float(np.prod(side.max(axis=0) - side.min(axis=0))) for side in (local[below], local[~below]))
            ranked.append((volume, axis, t))
    for _, axis, t in sorted(ranked)[:3]:  # the best few, in case a half spans no volume
        below = local[:, axis] <= t
        try:
            halves = [(bounding_box(side), side) for side in (points[below], points[~below])]
        except InputError:
            continue
        return box.volume - halves[0][0].volume - halves[1][0].volume, halves
    return None


def surface_points(vertices: np.ndarray, faces: np.ndarray, n: int = 1500, seed: int = 0) -> np.ndarray:
    """(V + n, 3) a mesh's vertices and `n` points drawn uniformly over its surface: what the
    decomposition splits (vertices alone leave a cut box's halves flat)."""
    vertices, faces = np.asarray(vertices, dtype=float), np.asarray(faces, dtype=int)
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    areas = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    if not np.isfinite(areas).all() or areas.sum() <= 0.0:
        raise InputError("the mesh has no surface (all faces degenerate)", source="mesh", field="faces")
    rng = np.random.default_rng(seed)
    chosen = rng.choice(len(faces), size=n, p=areas / areas.sum())
    r1, r2 = np.sqrt(rng.uniform(size=n)), rng.uniform(size=n)
    drawn = (1 - r1)[:, None] * a[chosen] + (r1 * (1 - r2))[:, None] * b[chosen] + (r1 * r2)[:, None] * c[chosen]
    return np.vstack([vertices, drawn])
