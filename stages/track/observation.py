"""How well a pose hypothesis explains a camera image: the tracker paper's matching (Eqs. 12, 13).

For every particle at once, the object's edge and surface samples (`appearance`) are projected
through the calibrated pinhole camera, and two cues are scored, each in [0, 1]:

* **edges** (Eq. 12): at each visible edge sample, how much of the image's gradient energy there
  lies across the projected edge, i.e. along the model's own gradient direction: nᵀJn / (tr J +
  floor²) with J the structure tensor of OpenCV's Sobel gradients. J is blurred by the observation
  noise (σ_v of Eq. 10, 4 px at zero confidence), which spreads each image edge over the pixels
  where a model edge may still count as on it, and makes the measure blind to the sign of the
  contrast; the floor (a twentieth of the window's strong-edge level) makes weak texture count as
  no edge.
* **hue** (Eq. 13): at each visible surface sample whose hue the tracker has learned, one minus
  the hue difference to the image's pixel, over a tolerance; pixels too grey for hue to mean
  anything score 0. `edge+hue` averages the two, or takes the edges alone for a pose that shows
  no learned sample.

The paper writes both as mean absolute differences; here they are the matching agreements
(1 − normalised difference), so that a particle's weight grows with the match and the
confidence c of Eq. (10) lies in [0, 1].

Projection is by hand (`project`) because OpenCV's `projectPoints` takes one pose per call and
the recordings carry no lens distortion; a test checks the two agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stages.common import se3
from stages.track.appearance import Appearance

CUES = ("edge", "hue", "edge+hue")
EDGE_LEVEL_PERCENTILE = 98.0  # the frame's "strong edge": gradient magnitude at this percentile
EDGE_FLOOR = 0.05  # gradients weaker than this fraction of a strong edge count as no edge
HUE_TOLERANCE_DEG = 30.0  # a hue this far from the model's scores 0
MIN_SATURATION = 60  # of 255: greyer pixels carry no hue
MIN_VALUE = 40  # of 255: darker pixels carry no hue


@dataclass(frozen=True)
class PinholeCamera:
    """A calibrated camera: intrinsics K (3x3, px), its pose in the world, the image size."""

    K: np.ndarray
    T_world_camera: np.ndarray
    width: int
    height: int


@dataclass(frozen=True)
class ImageCues:
    """One frame (or a window of it) prepared for matching: blurred gradient structure tensor and hue.

    Attributes:
        tensor: (h, w, 3) float32 blurred (gx², gx·gy, gy²) of the grey image.
        edge_level: gradient magnitude that counts as a strong edge in this window.
        hue: (h, w) float32 hue in degrees [0, 360).
        colourful: (h, w) bool, saturated and bright enough for hue to mean something.
        origin: (x, y) pixel of the window's top-left corner in the frame.
    """

    tensor: np.ndarray
    edge_level: float
    hue: np.ndarray
    colourful: np.ndarray
    origin: tuple[int, int] = (0, 0)


def image_cues(image_bgr: np.ndarray, spread_px: float, window: tuple[int, int, int, int] | None = None) -> ImageCues:
    """Gradient tensor (blurred by `spread_px`, the observation noise) and hue of a BGR frame.

    Args:
        window: (x0, y0, x1, y1) the part of the frame the hypotheses can reach, None for all of
            it; the work is only done there (the object covers a small part of a frame).
    """
    x0, y0, x1, y1 = window if window is not None else (0, 0, image_bgr.shape[1], image_bgr.shape[0])
    image_bgr = image_bgr[y0:y1, x0:x1]
    grey = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2GRAY).astype(np.float32)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    tensor = np.dstack([gx * gx, gx * gy, gy * gy])
    if spread_px > 0.3:
        tensor = cv2.GaussianBlur(tensor, (0, 0), spread_px)
    magnitude = np.sqrt(tensor[::2, ::2, 0] + tensor[::2, ::2, 2])
    edge_level = max(float(np.percentile(magnitude, EDGE_LEVEL_PERCENTILE)), 1e-3)
    hsv = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2HSV)
    colourful = (hsv[..., 1] >= MIN_SATURATION) & (hsv[..., 2] >= MIN_VALUE)
    return ImageCues(tensor, edge_level, hsv[..., 0].astype(np.float32) * 2.0, colourful, (x0, y0))


def window_around(camera: PinholeCamera, T_world_object: np.ndarray, corners: np.ndarray,
                  margin_px: int) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) the image window that holds the projected `corners` (N, 3, object frame) of
    every pose, widened by `margin_px`, clipped to the frame."""
    uv, depth = project(camera, T_world_object, corners)
    uv = uv[depth > 0]
    if len(uv) == 0:
        return 0, 0, camera.width, camera.height
    low = np.floor(uv.min(axis=0)).astype(int) - margin_px
    high = np.ceil(uv.max(axis=0)).astype(int) + margin_px + 1
    x0, y0 = max(int(low[0]), 0), max(int(low[1]), 0)
    x1, y1 = min(int(high[0]), camera.width), min(int(high[1]), camera.height)
    return (x0, y0, max(x1, x0 + 1), max(y1, y0 + 1))


def project(camera: PinholeCamera, T_world_object: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (P, N, 2) and depths (P, N) of object-frame points (N, 3) under P poses."""
    in_camera = _in_camera(camera, np.asarray(T_world_object), points)
    uv, depth, _ = _pinhole(camera, in_camera)
    return uv, depth


def _in_camera(camera: PinholeCamera, T_world_object: np.ndarray, vectors: np.ndarray, rotate_only: bool = False):
    """(P, N, 3) object-frame points (or, with `rotate_only`, directions) in the camera frame."""
    T_camera_object = se3.inverse(camera.T_world_camera) @ T_world_object
    turned = vectors @ T_camera_object[:, :3, :3].swapaxes(-1, -2)
    return turned if rotate_only else turned + T_camera_object[:, None, :3, 3]


def _pinhole(camera: PinholeCamera, in_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel coordinates, depths and safe (positive) depths of camera-frame points."""
    depth = in_camera[..., 2]
    safe = np.where(depth > 1e-6, depth, 1e-6)
    K = camera.K
    uv = np.stack([K[0, 0] * in_camera[..., 0] / safe + K[0, 2], K[1, 1] * in_camera[..., 1] / safe + K[1, 2]], -1)
    return uv, depth, safe


def _facing(camera: PinholeCamera, T_world_object: np.ndarray, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(P, N, ...) whether each outward normal (N, ..., 3) at its point (N, 3) faces the camera.

    In the object frame: the camera centre c of each pose faces n at p when n · (p − c) < 0,
    one matrix product for all poses."""
    eye = se3.inverse(T_world_object)[:, :3, :] @ np.append(camera.T_world_camera[:3, 3], 1.0)  # (P, 3)
    flat = normals.reshape(len(points), -1, 3)
    offset = np.einsum("nki,ni->nk", flat, points).reshape(-1)
    return ((flat.reshape(-1, 3) @ eye.T).T > offset).reshape(len(eye), *normals.shape[:-1])


def _lookup(cues: ImageCues, uv: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices into the cues' window of the points' pixels (clipped) and whether each lands in
    front of the camera, inside the window."""
    height, width = cues.hue.shape
    u = np.rint(uv[..., 0]).astype(np.intp) - cues.origin[0]
    v = np.rint(uv[..., 1]).astype(np.intp) - cues.origin[1]
    inside = (depth > 0) & (u >= 0) & (u < width) & (v >= 0) & (v < height)
    return np.clip(v, 0, height - 1) * width + np.clip(u, 0, width - 1), inside


def edge_scores(appearance: Appearance, camera: PinholeCamera, cues: ImageCues, T_world_object: np.ndarray) -> np.ndarray:
    """(P,) mean agreement of each pose's visible model edges with the image gradient, in [0, 1]."""
    T = np.asarray(T_world_object)
    front = _facing(camera, T, appearance.edge_points, appearance.edge_normals)  # (P, E, 2)
    shown = np.where(appearance.edge_crease, front[..., 0] | front[..., 1], front[..., 0] != front[..., 1])
    p = _in_camera(camera, T, appearance.edge_points)
    d = _in_camera(camera, T, appearance.edge_directions, rotate_only=True)
    uv, depth, z = _pinhole(camera, p)
    # The projected edge's direction, from the pinhole's Jacobian; the model gradient is across it.
    du = camera.K[0, 0] * (d[..., 0] * z - p[..., 0] * d[..., 2])
    dv = camera.K[1, 1] * (d[..., 1] * z - p[..., 1] * d[..., 2])
    norm = np.maximum(np.hypot(du, dv), 1e-12)
    nx, ny = -dv / norm, du / norm
    index, inside = _lookup(cues, uv, depth)
    J = cues.tensor.reshape(-1, 3)[index]  # (P, E, 3)
    across = J[..., 0] * nx * nx + 2.0 * J[..., 1] * nx * ny + J[..., 2] * ny * ny
    energy = J[..., 0] + J[..., 2] + (EDGE_FLOOR * cues.edge_level) ** 2
    agreement = np.maximum(across, 0.0) / energy * inside
    return _mean_where(agreement, shown)


def hue_scores(appearance: Appearance, camera: PinholeCamera, cues: ImageCues, T_world_object: np.ndarray,
               unseen: float = 0.0) -> np.ndarray:
    """(P,) mean hue agreement of each pose's visible, learned surface samples, in [0, 1];
    `unseen` for a pose that shows none of them."""
    T = np.asarray(T_world_object)
    known = ~np.isnan(appearance.surface_hue)
    if not known.any():
        return np.full(len(T), unseen)
    points, hue = appearance.surface_points[known], appearance.surface_hue[known]
    shown = _facing(camera, T, points, appearance.surface_normals[known])
    uv, depth = project(camera, T, points)
    index, inside = _lookup(cues, uv, depth)
    difference = np.abs((cues.hue.reshape(-1)[index] - hue + 180.0) % 360.0 - 180.0)
    agreement = np.maximum(1.0 - difference / HUE_TOLERANCE_DEG, 0.0) * (inside & cues.colourful.reshape(-1)[index])
    return _mean_where(agreement, shown, empty=unseen)


def scores(appearance: Appearance, camera: PinholeCamera, cues: ImageCues, T_world_object: np.ndarray,
           cue: str = "edge+hue") -> np.ndarray:
    """(P,) the match w_i of each pose: the edge cue, the hue cue, or their mean."""
    if cue not in CUES:
        raise ValueError(f"unknown cue '{cue}' (known: {', '.join(CUES)})")
    if cue == "edge":
        return edge_scores(appearance, camera, cues, T_world_object)
    if cue == "hue":
        return hue_scores(appearance, camera, cues, T_world_object)
    edge = edge_scores(appearance, camera, cues, T_world_object)
    hue = hue_scores(appearance, camera, cues, T_world_object, unseen=np.nan)
    # Where a pose shows no sample of known hue (faces not seen yet), the edges judge alone.
    return np.where(np.isnan(hue), edge, 0.5 * (edge + np.nan_to_num(hue)))


def learn_hue(appearance: Appearance, camera: PinholeCamera, cues: ImageCues, T_world_object: np.ndarray) -> Appearance:
    """The appearance with the hue of every surface sample seen at `T_world_object` (4, 4) taken
    from the image, as the paper's tracker captures its texture from the first frame. Samples
    facing away, outside the image or on grey pixels keep what they had."""
    T = np.asarray(T_world_object)[None]
    shown = _facing(camera, T, appearance.surface_points, appearance.surface_normals)[0]
    uv, depth = project(camera, T, appearance.surface_points)
    index, inside = _lookup(cues, uv[0], depth[0])
    seen = shown & inside & cues.colourful.reshape(-1)[index]
    return appearance.with_hue(np.where(seen, cues.hue.reshape(-1)[index], appearance.surface_hue))


def _mean_where(values: np.ndarray, mask: np.ndarray, empty: float = 0.0) -> np.ndarray:
    """Row means of `values` over `mask`; `empty` for a row with nothing shown."""
    counts = mask.sum(axis=-1)
    return np.where(counts > 0, (values * mask).sum(axis=-1) / np.maximum(counts, 1), empty)
