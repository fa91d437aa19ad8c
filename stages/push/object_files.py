"""User objects from files: Wavefront OBJ meshes and single-link URDF files.

These are the 'previously unseen' objects. An OBJ becomes one mesh part (pybullet collides with
its convex hull, as it does for any dynamic mesh); a URDF is loaded by pybullet as written, and its
visual (or collision) mesh gives the geometry Dexter shows and measures. A file that is missing or
cannot be read, or describes no solid a table could hold — coordinates that are not finite 3-D
points, a flat mesh, one larger than `MAX_EXTENT` (a mesh in millimetres, say), a mass that is
not a positive number, a centre of mass outside the mesh's bounds — is an `InputError` naming the
file and the field. A URDF's link needs a whole inertial, mass and inertia: pybullet refuses an
inertial without an inertia, and gives a link without an inertial 1 kg. Of the inertial, pybullet
takes the mass and the centre of mass (the inertial origin); the inertia tensor it computes from the
collision shape (`loadURDF` without `URDF_USE_INERTIA_FROM_FILE`), so the tensor's values are only
checked to be finite numbers.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from schemas.errors import InputError
from stages.common import se3

DEFAULT_MASS = 0.2  # kg, for meshes that do not say
MAX_EXTENT = 10.0  # m: larger is no tabletop object (a mesh in millimetres, say)
MIN_VOLUME = 1e-9  # m³ of its convex hull (a cubic millimetre): less is a flat or degenerate mesh


def read_obj(path: Path, scale=(1.0, 1.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangles (F, 3) of an OBJ file; polygons are fanned into triangles."""
    path = Path(path)
    if not path.is_file():
        raise InputError("mesh file not found", source=path, field="object")
    vertices, faces = [], []
    try:
        for line in path.read_text(errors="replace").splitlines():
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                if len(parts) < 4:
                    raise InputError(f"vertex {len(vertices) + 1} has {len(parts) - 1} coordinates, not 3",
                                     source=path, field="object")
                vertices.append([float(v) for v in parts[1:4]])
            elif parts[0] == "f":
                # "f 1/2/3 4/5/6 ...": the vertex index comes first; negative indices count back.
                index = [int(p.split("/")[0]) for p in parts[1:]]
                index = [i - 1 if i > 0 else len(vertices) + i for i in index]
                faces += [[index[0], index[k], index[k + 1]] for k in range(1, len(index) - 1)]
    except InputError:
        raise
    except (ValueError, IndexError) as error:
        raise InputError(f"not a readable OBJ mesh ({error})", source=path, field="object") from None
    if len(vertices) < 4 or not faces:
        raise InputError("OBJ mesh has no faces", source=path, field="object")
    vertices, faces = np.asarray(vertices) * np.asarray(scale, dtype=float), np.asarray(faces)
    if faces.max() >= len(vertices) or faces.min() < 0:
        raise InputError("OBJ face refers to a missing vertex", source=path, field="object")
    check_solid(vertices, path)
    return vertices, faces


def check_solid(vertices: np.ndarray, path: Path) -> None:
    """Refuse vertices that no pushed or grasped solid could have, naming the file."""
    if not np.isfinite(vertices).all():
        raise InputError("a vertex coordinate is not a finite number", source=path, field="object")
    extent = float(np.ptp(vertices, axis=0).max())
    if extent > MAX_EXTENT:
        raise InputError(f"the mesh is {extent:.3g} m across, more than {MAX_EXTENT} m (in millimetres? scale it)",
                         source=path, field="object")
    try:
        volume = ConvexHull(vertices).volume
    except QhullError:
        volume = 0.0
    if volume < MIN_VOLUME:
        raise InputError("the mesh is flat: its vertices enclose no volume", source=path, field="object")


def read_urdf(path: Path) -> dict:
    """The geometry and mass of a single-link URDF: mesh in the link frame, mass, colour.

    Returns:
        `{"vertices", "faces", "mass", "color"}`.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("URDF file not found", source=path, field="object")
    try:
        robot = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as error:
        raise InputError(f"not valid URDF XML ({error})", source=path, field="object") from None
    links = robot.findall("link")
    if len(links) != 1:
        raise InputError(f"expected one link, found {len(links)}", source=path, field="link")
    link = links[0]
    geometry = link.find("visual/geometry/mesh")
    if geometry is None:  # elements without children are falsy, so no `or` here
        geometry = link.find("collision/geometry/mesh")
    if geometry is None:
        raise InputError("the link has no mesh geometry", source=path, field="visual/geometry/mesh")
    scale = _numbers(geometry.get("scale", "1 1 1"), 3, path, "visual/geometry/mesh/scale")
    vertices, faces = read_obj(path.parent / geometry.get("filename", ""), scale)
    origin = link.find("visual/origin")
    if origin is not None:
        rpy = _numbers(origin.get("rpy", "0 0 0"), 3, path, "visual/origin/rpy")
        xyz = _numbers(origin.get("xyz", "0 0 0"), 3, path, "visual/origin/xyz")
        vertices = se3.transform_points(se3.from_euler6(np.array([*rpy, *xyz])), vertices)
        check_solid(vertices, path)
    for element in ("inertial", "inertial/mass", "inertial/inertia"):
        if link.find(element) is None:
            raise InputError("the link's inertial needs a mass and an inertia", source=path, field=element)
    inertia = link.find("inertial/inertia")
    for moment in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        _numbers(inertia.get(moment, ""), 1, path, f"inertial/inertia/{moment}")
    color = link.find("visual/material/color")
    rgba = (_numbers(color.get("rgba", ""), 4, path, "visual/material/color/rgba") if color is not None
            else [0.7, 0.7, 0.7, 1.0])
    value = _numbers(link.find("inertial/mass").get("value", ""), 1, path, "inertial/mass/value")[0]
    if not value > 0:
        raise InputError(f"must be a positive mass in kg, got {value}", source=path, field="inertial/mass/value")
    inertial_origin = link.find("inertial/origin")
    if inertial_origin is not None:
        _numbers(inertial_origin.get("rpy", "0 0 0"), 3, path, "inertial/origin/rpy")
        centre = np.array(_numbers(inertial_origin.get("xyz", "0 0 0"), 3, path, "inertial/origin/xyz"))
        if (centre < vertices.min(axis=0)).any() or (centre > vertices.max(axis=0)).any():
            raise InputError(f"the centre of mass {centre.round(4).tolist()} m lies outside the mesh's bounds",
                             source=path, field="inertial/origin/xyz")
    return {"vertices": vertices, "faces": faces, "color": tuple(rgba[:3]), "mass": value}


def _numbers(text: str, count: int, path: Path, field: str) -> list[float]:
    """`count` finite numbers from a URDF attribute, or an error naming the attribute."""
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not np.isfinite(values).all():
        raise InputError(f"expected {count} finite number{'s' if count > 1 else ''}, got '{text}'", source=path,
                         field=field)
    return values
