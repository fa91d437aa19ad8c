"""The fixed calibrated camera that watches the pushes, rendered by pybullet's CPU renderer.

TinyRenderer spends most of a 640x480 frame on the table, which never moves. With the `composite`
renderer the table is rendered once (colour and depth), and each frame renders only the window
where the moving bodies project, with the table hidden, then lays those pixels over the cached
table where they are nearer: the same images TinyRenderer gives for the whole scene (it casts no
shadows), at a fraction of the cost. `tiny` renders every frame whole.

Conventions: the camera frame is OpenCV's (x right, y down, z forward); `T_world_camera` is its
pose in the world; K is the 3x3 pinhole matrix in pixels with the principal point at the image
centre, which is what pybullet's field-of-view projection can render exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np

from schemas.ranges import Range

from stages.common import se3
from stages.common.bullet import pybullet


@dataclass(frozen=True)
class CameraParams:
    """Where the camera is and how it images; off by default (forward-model datasets need none)."""

    enabled: bool = False
    width: Annotated[int, Range(ge=1, le=8192)] = 640
    height: Annotated[int, Range(ge=1, le=8192)] = 480
    fps: Annotated[int, Range(ge=1, le=1000)] = 30
    focal_px: Annotated[float, Range(gt=0, le=100_000)] = 525.0
    eye: tuple[float, float, float] = (0.42, -0.32, 0.32)  # m, world frame
    target: tuple[float, float, float] = (0.0, 0.0, 0.03)
    near: Annotated[float, Range(gt=0, le=100)] = 0.05  # m
    far: Annotated[float, Range(gt=0, le=100)] = 3.0
    jpeg_quality: Annotated[int, Range(ge=1, le=100)] = 90
    blur_subframes: Annotated[int, Range(ge=1, le=64)] = 1  # > 1: average this many renders over each frame's exposure (motion blur)
    occluder: bool = False
    occluder_size: tuple[float, float] = (0.06, 0.12)  # m, width and height of the virtual occluder
    # fraction of the way from the object's start towards the camera
    occluder_placement: Annotated[float, Range(gt=0, lt=1)] = 0.35
    occluder_texture: str = "stripes"
    # When the occluder stands in the scene, in seconds from the push's start (the whole push by
    # default), and whether it moves with the object, re-stood in front of it at every frame (a
    # hand passing before the camera, hiding all of it) rather than standing where the object began.
    occluder_from: Annotated[float, Range(ge=0, le=60)] = 0.0
    occluder_until: Annotated[float, Range(ge=0, le=60)] = 60.0
    occluder_follows: bool = False
    renderer: Literal["composite", "tiny"] = "composite"


class Camera:
    """Renders BGR frames of a pybullet scene and knows its own calibration."""

    def __init__(self, params: CameraParams, client: int):
        self.params, self.client = params, client
        eye, target = np.array(params.eye, dtype=float), np.array(params.target, dtype=float)
        forward = (target - eye) / np.linalg.norm(target - eye)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        self.T_world_camera = np.eye(4)
        self.T_world_camera[:3, :3] = np.column_stack([right, down, forward])
        self.T_world_camera[:3, 3] = eye
        # OpenCV puts pixel centres at whole coordinates, so the image centre is (W - 1) / 2.
        self.K = np.array([[params.focal_px, 0.0, (params.width - 1) / 2.0],
                           [0.0, params.focal_px, (params.height - 1) / 2.0],
                           [0.0, 0.0, 1.0]])
        fov_y = math.degrees(2.0 * math.atan(params.height / 2.0 / params.focal_px))
        self._view = pybullet.computeViewMatrix(list(eye), list(target), list(-down), physicsClientId=client)
        projection = pybullet.computeProjectionMatrixFOV(fov_y, params.width / params.height, params.near,
                                                         params.far, physicsClientId=client)
        self._projection_matrix = np.array(projection).reshape(4, 4).T  # pybullet's is column-major
        self._background_rgb = self._background_depth = None
        self._static: set[int] = set()

    def freeze_background(self, static_bodies: list[int]) -> None:
        """Render the scene as it stands (the static bodies only) once, and hide those bodies from
        later renders, which draw the moving bodies over this background; no-op for `tiny`."""
        if self.params.renderer != "composite":
            return
        window = (0, 0, self.params.width, self.params.height)
        self._background_rgb, self._background_depth, _ = self._render_window(window)
        for body in static_bodies:
            pybullet.changeVisualShape(body, -1, rgbaColor=[1, 1, 1, 0], physicsClientId=self.client)
        self._static = set(static_bodies)

    def render(self) -> np.ndarray:
        """One frame, (height, width, 3) uint8 BGR."""
        if self._background_rgb is None:
            rgb, _, _ = self._render_window((0, 0, self.params.width, self.params.height))
            return np.ascontiguousarray(rgb[:, :, ::-1])
        rgb = self._background_rgb.copy()
        window = self._moving_window()
        if window is not None:
            x0, y0, w, h = window
            moving, depth, segmentation = self._render_window(window)
            background = self._background_depth[y0:y0 + h, x0:x0 + w]
            nearer = (segmentation >= 0) & (depth < background)
            rgb[y0:y0 + h, x0:x0 + w][nearer] = moving[nearer]
        return np.ascontiguousarray(rgb[:, :, ::-1])

    def _moving_window(self) -> tuple[int, int, int, int] | None:
        """The pixel rectangle (x0, y0, width, height) holding every moving body's bounding box, a
        pixel of margin around it; the whole image when a box reaches behind the camera, None when
        none is in view."""
        W, H = self.params.width, self.params.height
        corners = []
        for index in range(pybullet.getNumBodies(physicsClientId=self.client)):
            body = pybullet.getBodyUniqueId(index, physicsClientId=self.client)
            if body in self._static:
                continue
            corners.append(self._corners(body))
        if not corners:
            return None
        camera_points = (np.concatenate(corners) - self.T_world_camera[:3, 3]) @ self.T_world_camera[:3, :3]
        if np.any(camera_points[:, 2] <= self.params.near):
            return 0, 0, W, H
        pixels = camera_points @ self.K.T
        pixels = pixels[:, :2] / pixels[:, 2:]
        x0, y0 = np.floor(pixels.min(axis=0)).astype(int) - 1
        x1, y1 = np.ceil(pixels.max(axis=0)).astype(int) + 2
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
        return (x0, y0, x1 - x0, y1 - y0) if x1 > x0 and y1 > y0 else None

    def _corners(self, body: int) -> np.ndarray:
        """World corners of a box holding the body: its collision AABB, or for a visual-only body
        (whose AABB is a point) the boxes of its visual shapes."""
        low, high = (np.array(c) for c in pybullet.getAABB(body, physicsClientId=self.client))
        boxes = [(np.eye(4), low, high)]
        if np.all(high - low < 1e-9):
            T_body = se3.from_pos_quat(*(np.array(v) for v in pybullet.getBasePositionAndOrientation(
                body, physicsClientId=self.client)))
            boxes = []
            for shape in pybullet.getVisualShapeData(body, physicsClientId=self.client):
                half = _half_extents(shape[2], np.array(shape[3]))
                T_shape = T_body @ se3.from_pos_quat(np.array(shape[5]), np.array(shape[6]))
                boxes.append((T_shape, -half, half))
        unit = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)])
        return np.concatenate([se3.transform_points(T, lo + unit * (hi - lo)) for T, lo, hi in boxes])

    def _render_window(self, window: tuple[int, int, int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """RGB, depth buffer and segmentation of the pixels (x0, y0, width, height) of the full
        image, by an off-centre projection that crops the full frustum at whole pixels."""
        x0, y0, w, h = window
        W, H = self.params.width, self.params.height
        sx, sy = w / W, h / H
        cx, cy = (2.0 * x0 + w) / W - 1.0, 1.0 - (2.0 * y0 + h) / H
        crop = np.array([[1 / sx, 0, 0, -cx / sx], [0, 1 / sy, 0, -cy / sy], [0, 0, 1, 0], [0, 0, 0, 1]])
        projection = crop @ self._projection_matrix
        _, _, rgba, depth, segmentation = pybullet.getCameraImage(
            w, h, self._view, projection.T.ravel().tolist(), renderer=pybullet.ER_TINY_RENDERER,
            physicsClientId=self.client)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3]
        return rgb, np.asarray(depth, dtype=np.float32).reshape(h, w), np.asarray(segmentation).reshape(h, w)


def _half_extents(geometry: int, dimensions: np.ndarray) -> np.ndarray:
    """Half extents of a box around a pybullet visual shape, from getVisualShapeData's dimensions
    (a box's full extents; a sphere's radius; a cylinder's or capsule's length then radius)."""
    if geometry == pybullet.GEOM_BOX:
        return dimensions / 2.0
    if geometry == pybullet.GEOM_SPHERE:
        return np.full(3, dimensions[0])
    if geometry in (pybullet.GEOM_CYLINDER, pybullet.GEOM_CAPSULE):
        length, radius = dimensions[:2]
        return np.array([radius, radius, length / 2.0 + radius])
    raise ValueError(f"no extent is known for a visual-only body of pybullet geometry {geometry}")
