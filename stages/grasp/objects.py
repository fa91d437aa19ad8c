"""The objects of the grasp papers, built from parameters: primitives and household shapes.

Primitives: `box`, `cylinder`, `sphere`. Natural shapes (TRO paper Fig. 4, ICRA paper): `bottle`,
`hamburger_sauce`, `cone`, `shampoo`, `pitcher`, `detergent`, `coffee_pot`. Each is a union of
boxes and z-axis cylinders, or one convex mesh (the sphere, the cone), standing on the table in its
canonical pose, and comes at any scale (the papers: 0.75, 1.0, 1.25). Dimensions are those of ordinary household objects; the object frame
sits at the centre of the bounding box.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

from schemas.errors import InputError
from stages.common import se3
from stages.push.objects import ObjectModel, Part, _centred, load_object

SCALES = (0.75, 1.0, 1.25)


def _at(x: float = 0.0, y: float = 0.0, z: float = 0.0, roll: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    return se3.from_euler6(np.array([roll, pitch, 0.0, x, y, z]))


def _mesh(points: np.ndarray, T: np.ndarray) -> Part:
    """A convex mesh part: the hull of `points` (its own frame), placed at T."""
    points = np.asarray(points, dtype=float)
    return Part("mesh", (), T, points, ConvexHull(points).simplices)


def _frustum(bottom_radius: float, top_radius: float, height: float, segments: int = 24) -> np.ndarray:
    """Points of a truncated cone along z from 0 to `height` (a cone when `top_radius` is 0)."""
    angle = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    ring = np.column_stack([np.cos(angle), np.sin(angle)])
    bottom = np.column_stack([bottom_radius * ring, np.zeros(segments)])
    top = np.array([[0.0, 0.0, height]]) if top_radius == 0 else np.column_stack(
        [top_radius * ring, np.full(segments, height)])
    return np.concatenate([bottom, top])


def _sphere_points(radius: float, rings: int = 8, segments: int = 16) -> np.ndarray:
    polar = np.linspace(0.0, math.pi, rings + 1)[1:-1]
    azimuth = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    p, a = np.meshgrid(polar, azimuth, indexing="ij")
    points = np.column_stack([np.sin(p).ravel() * np.cos(a).ravel(), np.sin(p).ravel() * np.sin(a).ravel(),
                              np.cos(p).ravel()])
    return radius * np.concatenate([points, [[0, 0, 1], [0, 0, -1]]])


def _cylinder(radius: float, height: float, z0: float, x: float = 0.0) -> Part:
    return Part("cylinder", (radius, height / 2.0), _at(x=x, z=z0 + height / 2.0))


def _box(hx: float, hy: float, hz: float, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Part:
    return Part("box", (hx, hy, hz), _at(x=x, y=y, z=z))


def _parts(name: str) -> tuple[list[Part], float, tuple[float, float, float]]:
    """Parts (scale 1, standing on z = 0), mass (kg) and colour of each object, or of a user's mesh."""
    if name == "box":
        return [_box(0.04, 0.03, 0.06, z=0.06)], 0.25, (0.2, 0.4, 0.8)
    if name == "cylinder":
        return [_cylinder(0.035, 0.12, 0.0)], 0.25, (0.2, 0.7, 0.3)
    if name == "sphere":
        return [_mesh(_sphere_points(0.04), _at(z=0.04))], 0.2, (0.8, 0.2, 0.2)
    if name == "cone":  # truncated: a pointed cone squeezed from the side slips up out of any grip
        return [_mesh(_frustum(0.045, 0.02, 0.12), _at())], 0.15, (0.9, 0.6, 0.1)
    if name == "bottle":  # body, shoulder, neck
        return [_cylinder(0.035, 0.16, 0.0), _cylinder(0.024, 0.03, 0.16), _cylinder(0.013, 0.05, 0.19)], \
            0.35, (0.3, 0.6, 0.3)
    if name == "hamburger_sauce":  # squeeze bottle: body, cap, nozzle
        return [_cylinder(0.03, 0.14, 0.0), _cylinder(0.02, 0.025, 0.14), _cylinder(0.007, 0.025, 0.165)], \
            0.3, (0.85, 0.15, 0.1)
    if name == "shampoo":  # flat body, cap
        return [_box(0.035, 0.018, 0.08, z=0.08), _cylinder(0.012, 0.03, 0.16)], 0.3, (0.3, 0.5, 0.9)
    if name == "pitcher":  # body, handle
        return [_cylinder(0.045, 0.16, 0.0), _box(0.006, 0.012, 0.05, x=-0.06, z=0.09),
                _box(0.01, 0.012, 0.006, x=-0.05, z=0.138), _box(0.01, 0.012, 0.006, x=-0.05, z=0.042)], \
            0.45, (0.9, 0.9, 0.7)
    if name == "detergent":  # box body, handle on top, cap
        return [_box(0.05, 0.03, 0.09, z=0.09), _box(0.025, 0.008, 0.006, x=-0.015, z=0.214),
                _box(0.006, 0.008, 0.018, x=-0.034, z=0.195), _box(0.006, 0.008, 0.018, x=0.004, z=0.195),
                _cylinder(0.014, 0.02, 0.18, x=0.03)], 0.6, (0.95, 0.5, 0.1)
    if name == "coffee_pot":  # body, lid knob, spout, handle
        return [_cylinder(0.05, 0.14, 0.0), _cylinder(0.01, 0.015, 0.14),
                Part("box", (0.008, 0.008, 0.03), _at(x=0.06, z=0.1, pitch=math.radians(40))),
                _box(0.006, 0.012, 0.045, x=-0.068, z=0.075)], 0.5, (0.3, 0.3, 0.3)
    try:  # a user's mesh: an .obj or .urdf file
        user = load_object(name)
    except InputError as error:
        raise InputError(f"cannot load it as a grasp object (built-in: {', '.join(GRASP_OBJECTS)}): {error}",
                         source="config", field="objects") from None
    return list(user.parts), user.mass, user.color


GRASP_OBJECTS = ("box", "cylinder", "sphere", "bottle", "hamburger_sauce", "cone", "shampoo", "pitcher",
                 "detergent", "coffee_pot")


def object_label(name: str) -> str:
    """A name fit for files, stages and grasp ids: a built-in object's name, or a mesh file's stem."""
    return name if name in GRASP_OBJECTS else Path(name).stem


def grasp_object(name: str, scale: float = 1.0, mass: float | None = None) -> ObjectModel:
    """Object `name` scaled by `scale` (mass by its cube unless given), centred on its bounding box."""
    if scale <= 0:
        raise InputError("must be positive", source="config", field="scales")
    parts, nominal_mass, color = _parts(name)
    scaled = [_scaled(part, scale) for part in parts]
    label = name if scale == 1.0 else f"{name}@{scale:g}"
    return _centred(ObjectModel(label, tuple(scaled), nominal_mass * scale**3 if mass is None else mass, color))


def _scaled(part: Part, scale: float) -> Part:
    T = part.T_object_part.copy()
    T[:3, 3] *= scale
    if part.shape == "mesh":
        return Part("mesh", (), T, part.vertices * scale, part.faces)
    return Part(part.shape, tuple(scale * s for s in part.size), T)
