"""What the tracker knows of an object's look: samples along its model's edges and on its faces.

The tracker paper (Section V-B) projects the textured model into the image for every pose
hypothesis. Rendering each of a hundred particles would cost a frame each, so the model is
reduced once to points instead: samples along its straight edges, each knowing its edge and the
two faces it joins, and samples on its faces knowing their face and, once seen, their hue.
Projecting these for all particles at once is a few array products, and which of them a particle
shows is decided per face, from the side of its plane the camera is on: an edge between two faces is drawn when one of them faces
the camera (a crease) or when exactly one does (a silhouette, which is how a cylinder's outline
appears). Every part is convex (a box, a cylinder, the convex hull of a mesh), so outward normals
follow from the part; one part hiding another is not modelled.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import ConvexHull

from stages.common import se3
from stages.common.mesh import edge_faces, face_normals
from stages.push.objects import ObjectModel, Part

CREASE_DEG = 20.0  # faces meeting at a sharper angle than this make a visible edge
COPLANAR_DEG = 1.0  # the diagonals of a flat face are no edge at all


@dataclass(frozen=True)
class Appearance:
    """Edge and surface samples of an object model, in its object frame.

    Attributes:
        edge_points: (E, 3) points along the edges, m.
        edge_segment: (E,) the straight edge each point lies on, an index into `segment_*`;
            ascending, so that a value per edge spreads to its points by `np.repeat`.
        segment_points: (G, 3) the midpoint of every straight edge, m.
        segment_directions: (G, 3) their unit directions.
        segment_planes: (G, 2) the two faces each edge joins, indices into `planes`.
        segment_crease: (G,) True for edges between faces at an angle above CREASE_DEG; the
            others show only as silhouettes.
        planes: (F, 4) every face's outward unit normal and offset n · p: which side of it a
            camera is on decides, for all samples on that face at once, whether they face it.
        surface_points: (S, 3) points on the faces, uniform by area, m.
        surface_planes: (S,) the face each lies on, an index into `planes`.
        surface_hue: (S,) hue of each point in degrees [0, 360), NaN until it has been seen
            (`with_hue`).
    """

    edge_points: np.ndarray
    edge_segment: np.ndarray
    segment_points: np.ndarray
    segment_directions: np.ndarray
    segment_planes: np.ndarray
    segment_crease: np.ndarray
    planes: np.ndarray
    surface_points: np.ndarray
    surface_planes: np.ndarray
    surface_hue: np.ndarray

    @property
    def segment_counts(self) -> np.ndarray:
        """(G,) how many edge points each straight edge has."""
        return np.bincount(self.edge_segment, minlength=len(self.segment_points))

    @property
    def edge_crease(self) -> np.ndarray:
        """(E,) whether each edge sample lies on a crease."""
        return self.segment_crease[self.edge_segment]

    @property
    def surface_normals(self) -> np.ndarray:
        """(S, 3) the outward unit normal at each surface sample."""
        return self.planes[self.surface_planes, :3]

    def with_hue(self, hue: np.ndarray) -> "Appearance":
        """The same samples with hues learned (NaN where still unseen)."""
        if hue.shape != self.surface_hue.shape:
            raise ValueError(f"hue must have shape {self.surface_hue.shape}, got {hue.shape}")
        return replace(self, surface_hue=hue)


def appearance_of(model: ObjectModel, edge_spacing: float = 0.004, surface_samples: int = 300,
                  segments: int = 24, seed: int = 0) -> Appearance:
    """Edge samples every `edge_spacing` metres and `surface_samples` face samples of `model`.

    Args:
        segments: facets of a cylinder's side; more gives smoother silhouettes.
        seed: the face samples' random stream (the same seed, the same samples).
    """
    edges, planes, faces = [], [], []
    segment_count = plane_count = 0  # of the parts before: indices run on across parts
    for part in model.parts:
        vertices, triangles, normals = _outward_mesh(part, segments)
        segment, points, middles, directions, faces_of, crease = _edge_samples(vertices, triangles, normals,
                                                                               edge_spacing)
        edges.append((points, segment + segment_count, middles, directions, faces_of + plane_count, crease))
        planes.append(np.column_stack([normals, np.einsum("fi,fi->f", normals, vertices[triangles[:, 0]])]))
        faces.append((vertices, triangles))
        segment_count, plane_count = segment_count + len(middles), plane_count + len(triangles)
    surface_points, surface_planes = _surface_samples(faces, surface_samples, np.random.default_rng(seed))
    return Appearance(*(np.concatenate(x) for x in zip(*edges)), np.concatenate(planes), surface_points,
                      surface_planes, np.full(len(surface_points), np.nan))


def _outward_mesh(part: Part, segments: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (object frame), triangles and outward unit triangle normals of one convex part."""
    if part.shape == "mesh":  # collides, and is drawn here, as its convex hull
        vertices, triangles = part.vertices, ConvexHull(part.vertices).simplices
    else:
        vertices, triangles = part.mesh(segments)
    vertices = se3.transform_points(part.T_object_part, np.asarray(vertices, dtype=float))
    corners = vertices[triangles]
    normals = face_normals(vertices, triangles)
    outward = np.einsum("fi,fi->f", normals, corners.mean(axis=1) - vertices.mean(axis=0)) >= 0
    return vertices, triangles, np.where(outward[:, None], normals, -normals)


def _edge_samples(vertices: np.ndarray, triangles: np.ndarray, normals: np.ndarray, spacing: float):
    """Samples along the mesh's edges, skipping the coplanar diagonals of flat faces: per sample
    its edge and point; per edge its midpoint, direction, the two faces it joins and whether it
    is a crease."""
    ends, face_a, face_b = edge_faces(triangles)  # convex parts are closed: two faces per edge
    angle = np.degrees(np.arccos(np.clip(np.einsum("ei,ei->e", normals[face_a], normals[face_b]), -1.0, 1.0)))
    keep = angle > COPLANAR_DEG
    ends, face_a, face_b, angle = ends[keep], face_a[keep], face_b[keep], angle[keep]
    start, stop = vertices[ends[:, 0]], vertices[ends[:, 1]]
    length = np.linalg.norm(stop - start, axis=1)
    counts = np.maximum(1, np.round(length / spacing).astype(int))
    edge = np.repeat(np.arange(len(ends)), counts)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    fraction = (offsets + 0.5) / counts[edge]
    points = start[edge] + fraction[:, None] * (stop - start)[edge]
    return (edge, points, (start + stop) / 2.0, (stop - start) / length[:, None], np.column_stack([face_a, face_b]),
            angle > CREASE_DEG)


def _surface_samples(meshes: list, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """`n` points uniform by area over the faces of all parts, with the face each lies on."""
    corners = np.concatenate([v[t] for v, t in meshes])
    areas = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    chosen = rng.choice(len(corners), size=n, p=areas / areas.sum())
    u, v = rng.uniform(size=(2, n))
    flip = u + v > 1.0
    u, v = np.where(flip, 1.0 - u, u), np.where(flip, 1.0 - v, v)
    c = corners[chosen]
    return c[:, 0] + u[:, None] * (c[:, 1] - c[:, 0]) + v[:, None] * (c[:, 2] - c[:, 0]), chosen
