"""Object models of the push world, built from parameters as unions of primitive parts.

Primitive collision shapes (boxes, cylinders) keep pybullet's contacts stable for tipping and
toppling; the same parts give a triangle mesh for Rerun and the tracker, and volume samples for the
error metrics. Frames: the object frame B sits at the centre of the model's bounding box with z up
in its canonical resting pose; all sizes are metres, masses kilograms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, Delaunay

from schemas.errors import InputError
from stages.common import se3
from stages.push.object_files import DEFAULT_MASS, read_obj, read_urdf
from stages.push.object_registry import registered


@dataclass(frozen=True)
class Part:
    """One piece of an object: a box (`size` = half extents), a z-axis cylinder (radius, half
    height) or a mesh (`vertices`, `faces` in the part frame; it collides as its convex hull)."""

    shape: str
    size: tuple[float, ...]
    T_object_part: np.ndarray  # 4x4 pose of the part in the object frame
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None

    def mesh(self, segments: int = 24) -> tuple[np.ndarray, np.ndarray]:
        """Triangle mesh in the part frame: vertices (V, 3), faces (F, 3)."""
        if self.shape == "mesh":
            return self.vertices, self.faces
        if self.shape == "box":
            return _box_mesh(self.size)
        return _cylinder_mesh(*self.size, segments)

    def centroid(self) -> np.ndarray:
        """(3,) centre of the solid in the part frame, m (of the convex hull for a mesh)."""
        if self.shape != "mesh":
            return np.zeros(3)
        hull = ConvexHull(self.vertices)
        apex = self.vertices[hull.vertices].mean(axis=0)  # inside the hull: its facets' cones tile it
        corners = self.vertices[hull.simplices]  # (F, 3, 3)
        volumes = np.abs(np.linalg.det(corners - apex[None, None, :])) / 6.0
        return (volumes[:, None] * (corners.sum(axis=1) + apex) / 4.0).sum(axis=0) / volumes.sum()

    def volume(self) -> float:
        """Volume in m³ (of the convex hull for a mesh)."""
        if self.shape == "box":
            return 8.0 * float(np.prod(self.size))
        if self.shape == "mesh":
            return float(ConvexHull(self.vertices).volume)
        radius, half_height = self.size
        return math.pi * radius**2 * 2.0 * half_height


@dataclass(frozen=True)
class ObjectModel:
    """A rigid object: its parts, mass and colour; everything a robot may know of its geometry."""

    name: str
    parts: tuple[Part, ...]
    mass: float
    color: tuple[float, float, float] = (0.8, 0.3, 0.2)
    urdf: str | None = None  # a user URDF that pybullet loads as written
    upright: bool = True  # starts in its canonical pose; False: in any of its resting poses

    def rest_height(self) -> float:
        """Height of the object frame above the table in the canonical resting pose, m."""
        vertices, _ = self.mesh()
        return float(-vertices[:, 2].min())

    def half_extents(self) -> np.ndarray:
        """Half extents of the axis-aligned bounding box in the object frame, metres."""
        vertices, _ = self.mesh()
        return np.abs(vertices).max(axis=0)

    def mesh(self, segments: int = 24) -> tuple[np.ndarray, np.ndarray]:
        """Triangle mesh of the union of parts: vertices (V, 3) in the object frame, faces (F, 3)."""
        vertices, faces = [], []
        for part in self.parts:
            v, f = part.mesh(segments)
            faces.append(f + sum(len(x) for x in vertices))
            vertices.append(se3.transform_points(part.T_object_part, v))
        return np.concatenate(vertices), np.concatenate(faces)

    def centre_of_mass(self) -> np.ndarray:
        """(3,) centre of mass of the object as a uniform solid, object frame, m.

        A mesh's frame is wherever its file put it (a wedge's bounding-box centre lies on its
        slanted face), so its mass sits at its hull's centroid. The built-in shapes' frames are at
        the centre of their bounding box, which is the centroid of the box and the cylinders; the
        polyflap's mass stays there too, as its experiments were measured (a uniform L's centroid
        is 2.4 cm lower and nearer its raised flange).
        """
        if any(part.shape != "mesh" for part in self.parts):
            return np.zeros(3)
        volumes = np.array([part.volume() for part in self.parts])
        centres = np.stack([se3.transform_points(part.T_object_part, part.centroid()[None])[0] for part in self.parts])
        return volumes @ centres / volumes.sum()

    def sample_points(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """`n` points uniformly inside the object's volume (object frame), for the error metrics."""
        volumes = np.array([part.volume() for part in self.parts])
        counts = rng.multinomial(n, volumes / volumes.sum())
        points = [se3.transform_points(part.T_object_part, _sample_part(part, count, rng))
                  for part, count in zip(self.parts, counts) if count]
        return np.concatenate(points)


def _sample_part(part: Part, n: int, rng: np.random.Generator) -> np.ndarray:
    if part.shape == "mesh":  # rejection sampling inside the convex hull
        hull = Delaunay(part.vertices[ConvexHull(part.vertices).vertices])
        low, high = part.vertices.min(axis=0), part.vertices.max(axis=0)
        found = np.empty((0, 3))
        while len(found) < n:
            candidates = rng.uniform(low, high, size=(4 * n, 3))
            found = np.concatenate([found, candidates[hull.find_simplex(candidates) >= 0]])
        return found[:n]
    if part.shape == "box":
        return rng.uniform(-1.0, 1.0, size=(n, 3)) * np.asarray(part.size)
    radius, half_height = part.size
    r = radius * np.sqrt(rng.uniform(size=n))
    angle = rng.uniform(0.0, 2.0 * math.pi, size=n)
    return np.column_stack([r * np.cos(angle), r * np.sin(angle), rng.uniform(-half_height, half_height, n)])


def _box_mesh(half: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return signs * np.asarray(half), faces


def _cylinder_mesh(radius: float, half_height: float, segments: int) -> tuple[np.ndarray, np.ndarray]:
    angle = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    ring = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    bottom = np.column_stack([ring, np.full(segments, -half_height)])
    top = np.column_stack([ring, np.full(segments, half_height)])
    centres = np.array([[0.0, 0.0, -half_height], [0.0, 0.0, half_height]])
    vertices = np.concatenate([bottom, top, centres])
    i = np.arange(segments)
    j = (i + 1) % segments
    sides = np.concatenate([np.column_stack([i, j, segments + j]), np.column_stack([i, segments + j, segments + i])])
    caps = np.concatenate([np.column_stack([np.full(segments, 2 * segments), j, i]),
                           np.column_stack([np.full(segments, 2 * segments + 1), segments + i, segments + j])])
    return vertices, np.concatenate([sides, caps])


def _at(x: float = 0.0, y: float = 0.0, z: float = 0.0, roll: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    return se3.from_euler6(np.array([roll, pitch, 0.0, x, y, z]))


def box(name: str = "box", half_extents: tuple[float, float, float] = (0.1, 0.06, 0.05),
        mass: float = 0.3) -> ObjectModel:
    """A solid box (the paper's 'box'; `small_box` is a smaller one)."""
    return ObjectModel(name, (Part("box", tuple(half_extents), _at()),), mass, color=(0.2, 0.4, 0.8))


# Flange angles a polyflap may open by: beyond them the flanges fold onto each other or lie flat.
MIN_FLANGE_ANGLE, MAX_FLANGE_ANGLE = 10.0, 170.0


def polyflap(flange: float = 0.1, thickness: float = 0.004, angle_deg: float = 90.0,
             mass: float = 0.1) -> ObjectModel:
    """The L-shaped polyflap: two square flanges joined along an edge at `angle_deg`.

    The base flange lies on the ground along +x from the hinge line (the object's y axis); the other
    flange rises from the hinge, opening by `angle_deg` from the base.
    """
    angle = math.radians(angle_deg)
    half = flange / 2.0
    base = _at(x=half, z=thickness / 2.0)
    raised = _at(x=half * math.cos(angle), z=thickness / 2.0 + half * math.sin(angle), pitch=-angle)
    parts = [Part("box", (half, half, thickness / 2.0), base), Part("box", (half, half, thickness / 2.0), raised)]
    return _centred(ObjectModel(f"polyflap:{angle_deg:g}" if angle_deg != 90 else "polyflap",
                                tuple(parts), mass, color=(0.9, 0.7, 0.1), upright=False))


def cylinder(radius: float = 0.04, height: float = 0.12, mass: float = 0.25) -> ObjectModel:
    """An upright solid cylinder."""
    return ObjectModel("cylinder", (Part("cylinder", (radius, height / 2.0), _at()),), mass, color=(0.2, 0.7, 0.3))


def linked_cylinders(radius: float = 0.03, height: float = 0.1, gap: float = 0.08, mass: float = 0.3) -> ObjectModel:
    """Two upright cylinders joined by a bar: the seed annex's 'linked cylinders'."""
    parts = (
        Part("cylinder", (radius, height / 2.0), _at(x=-gap / 2.0)),
        Part("cylinder", (radius, height / 2.0), _at(x=gap / 2.0)),
        Part("box", (gap / 2.0, radius / 2.0, radius / 2.0), _at(z=height / 4.0)),
    )
    return ObjectModel("linked_cylinders", parts, mass, color=(0.6, 0.2, 0.7))


def _centred(model: ObjectModel) -> ObjectModel:
    """Shift the parts so the object frame sits at the centre of the bounding box."""
    vertices, _ = model.mesh()
    centre = (vertices.max(axis=0) + vertices.min(axis=0)) / 2.0
    shift = _at(*(-centre))
    parts = tuple(Part(p.shape, p.size, shift @ p.T_object_part, p.vertices, p.faces) for p in model.parts)
    return ObjectModel(model.name, parts, model.mass, model.color, model.urdf, model.upright)


BUILTIN = {
    "box": lambda: box(),
    "small_box": lambda: box("small_box", (0.05, 0.035, 0.03), 0.12),
    "tall_box": lambda: box("tall_box", (0.035, 0.03, 0.08), 0.2),  # topples when pushed high
    "polyflap": lambda: polyflap(),
    "cylinder": lambda: cylinder(),
    "linked_cylinders": lambda: linked_cylinders(),
}


def load_object(name: str) -> ObjectModel:
    """A built-in object by name, an imported data set's registered shape (`stages.push.object_registry`),
    or a user object from an `.obj` or `.urdf` file path.

    Raises:
        InputError: an unknown name, or a file that is missing or cannot be read.
    """
    if name in BUILTIN:
        return BUILTIN[name]()
    if name.startswith("polyflap:"):  # a polyflap with another flange angle, e.g. "polyflap:75"
        try:
            angle = float(name.partition(":")[2])
        except ValueError:
            angle = math.nan
        if not MIN_FLANGE_ANGLE <= angle <= MAX_FLANGE_ANGLE:
            raise InputError(f"expected polyflap:ANGLE, an angle between {MIN_FLANGE_ANGLE:g} and "
                             f"{MAX_FLANGE_ANGLE:g} degrees", source="config", field="object")
        return polyflap(angle_deg=angle)
    found = registered(name)
    if found is not None:  # the shape of an imported data set
        mesh, mass = found
        vertices, faces = read_obj(mesh)
        return ObjectModel(name, (Part("mesh", (), np.eye(4), vertices, faces),), mass, color=(0.6, 0.6, 0.65))
    path = Path(name)
    if path.suffix.lower() == ".obj":
        vertices, faces = read_obj(path)
        return _centred(ObjectModel(str(path), (Part("mesh", (), np.eye(4), vertices, faces),), DEFAULT_MASS,
                                    color=(0.3, 0.6, 0.9)))
    if path.suffix.lower() == ".urdf":
        found = read_urdf(path)
        part = Part("mesh", (), np.eye(4), found["vertices"], found["faces"])
        return ObjectModel(str(path.resolve()), (part,), found["mass"], found["color"], urdf=str(path.resolve()))
    raise InputError(f"unknown object (built-in: {', '.join(sorted(BUILTIN))}; a registered shape of an imported "
                     "data set; or a path to an .obj or .urdf file)",
                     source="config", field="object")
