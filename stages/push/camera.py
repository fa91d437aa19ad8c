"""The fixed calibrated camera that watches the pushes, rendered by pybullet's CPU renderer.

Conventions: the camera frame is OpenCV's (x right, y down, z forward); `T_world_camera` is its
pose in the world; K is the 3x3 pinhole matrix in pixels with the principal point at the image
centre, which is what pybullet's field-of-view projection can render exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated

import numpy as np

from schemas.ranges import Range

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
        self._projection = pybullet.computeProjectionMatrixFOV(fov_y, params.width / params.height, params.near,
                                                               params.far, physicsClientId=client)

    def render(self) -> np.ndarray:
        """One frame, (height, width, 3) uint8 BGR."""
        _, _, rgba, _, _ = pybullet.getCameraImage(
            self.params.width, self.params.height, self._view, self._projection,
            renderer=pybullet.ER_TINY_RENDERER, flags=pybullet.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(self.params.height, self.params.width, 4)[:, :, :3]
        return np.ascontiguousarray(rgb[:, :, ::-1])
