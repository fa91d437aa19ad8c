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
# Poses are scored a chunk at a time, so that each (poses × samples) temporary holds at most this
# many float32 values (256 KiB): it stays in cache, and the C library's allocator reuses its memory
# instead of mapping fresh pages for every temporary, whose faults cost more than the arithmetic.
CHUNK_VALUES = 65_536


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
        tensor: (3, h, w) float32 blurred gx², gx·gy and gy² of the grey image.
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

    The window's outermost ring of pixels is blanked (no gradient, no hue): model samples that
    fall outside the window are clipped onto it, and score nothing.
    """
    x0, y0, x1, y1 = window if window is not None else (0, 0, image_bgr.shape[1], image_bgr.shape[0])
    image_bgr = image_bgr[y0:y1, x0:x1]
    grey = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2GRAY)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3, scale=1.0 / 8.0)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3, scale=1.0 / 8.0)
    tensor = np.stack([gx * gx, gx * gy, gy * gy])
    if spread_px > 0.3:
        for plane in tensor:
            cv2.GaussianBlur(plane, (0, 0), spread_px, dst=plane)
    magnitude = np.sqrt(tensor[0, ::2, ::2] + tensor[2, ::2, ::2])
    edge_level = max(float(np.percentile(magnitude, EDGE_LEVEL_PERCENTILE)), 1e-3)
    hsv = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2HSV)
    colourful = (hsv[..., 1] >= MIN_SATURATION) & (hsv[..., 2] >= MIN_VALUE)
    for rim in ((slice(None), 0), (slice(None), -1), (0, slice(None)), (-1, slice(None))):
        tensor[(slice(None), *rim)] = 0.0
        colourful[rim] = False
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
    depth = in_camera[..., 2]
    safe = np.where(depth > 1e-6, depth, 1e-6)
    K = camera.K
    uv = np.stack([K[0, 0] * in_camera[..., 0] / safe + K[0, 2], K[1, 1] * in_camera[..., 1] / safe + K[1, 2]], -1)
    return uv, depth


def _in_camera(camera: PinholeCamera, T_world_object: np.ndarray, points: np.ndarray):
    """(P, N, 3) object-frame points in the camera frame, by one matrix product for all poses."""
    T_camera_object = se3.inverse(camera.T_world_camera) @ T_world_object
    P = len(T_camera_object)
    turned = (T_camera_object[:, :3, :3].reshape(3 * P, 3) @ points.T).reshape(P, 3, -1)
    return (turned + T_camera_object[:, :3, 3:]).swapaxes(1, 2)


@dataclass(frozen=True)
class _Poses:
    """P pose hypotheses as the scoring needs them, in float32 (sub-micrometre at a metre, enough
    for pixels and half the memory traffic of float64): camera-from-object rotation and
    translation, and which faces of the appearance face the camera."""

    rotation: np.ndarray  # (3P, 3): the P rotations stacked, so that one matrix product moves all points
    translation: np.ndarray  # (P, 3, 1)
    facing: np.ndarray  # (P, F) bool

    @classmethod
    def of(cls, camera: PinholeCamera, appearance: Appearance, T_world_object: np.ndarray) -> "_Poses":
        T = se3.inverse(camera.T_world_camera) @ np.asarray(T_world_object, dtype=float)
        rotation, translation = T[:, :3, :3], T[:, :3, 3]
        # The camera centre in each object frame, -Rᵀt, is in front of a face when n · c > n · p.
        eye = -np.einsum("pji,pj->pi", rotation, translation)
        facing = eye @ appearance.planes[:, :3].T > appearance.planes[:, 3]
        return cls(rotation.reshape(-1, 3).astype(np.float32), translation[:, :, None].astype(np.float32), facing)

    def __len__(self) -> int:
        return len(self.translation)

    def __getitem__(self, rows: slice) -> "_Poses":
        start, stop, _ = rows.indices(len(self))
        return _Poses(self.rotation[3 * start:3 * stop], self.translation[rows], self.facing[rows])

    def turn(self, vectors: np.ndarray) -> np.ndarray:
        """(P, 3, N) object-frame directions (N, 3) in the camera frame."""
        return (self.rotation @ vectors.T.astype(np.float32)).reshape(len(self.translation), 3, -1)

    def in_camera(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, y, z (P, N) of object-frame points (N, 3) in the camera frame under every pose."""
        xyz = self.turn(points)
        xyz += self.translation
        return xyz[:, 0], xyz[:, 1], xyz[:, 2]


def _pixels(camera: PinholeCamera, cues: ImageCues, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Flat indices into the cues' window of camera-frame points' nearest pixels; a point outside
    the window, or behind the camera, is clipped onto the window's blank rim (`image_cues`), so it
    scores nothing without a mask. Indices are formed in float32, exact below 2²⁴ pixels."""
    height, width = cues.hue.shape
    inverse_depth = 1.0 / np.maximum(z, 1e-6)
    K = camera.K.astype(np.float32)
    u = x * inverse_depth
    u *= K[0, 0]
    u += K[0, 2] - cues.origin[0] + 0.5  # the nearest pixel is the floor of this
    np.copyto(u, -1.0, where=z <= 1e-6)  # behind the camera: onto the rim
    v = y * inverse_depth
    v *= K[1, 1]
    v += K[1, 2] - cues.origin[1] + 0.5
    np.clip(u, 0, width - 1, out=u)
    np.clip(v, 0, height - 1, out=v)
    np.floor(u, out=u)
    np.floor(v, out=v)
    v *= width
    v += u
    return v.astype(np.int32)


def _lookup(cues: ImageCues, uv: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices into the cues' window of pixel coordinates already projected (as `project`
    gives them), clipped, and whether each lands in front of the camera, inside the window."""
    height, width = cues.hue.shape
    u = np.rint(uv[..., 0]).astype(np.intp) - cues.origin[0]
    v = np.rint(uv[..., 1]).astype(np.intp) - cues.origin[1]
    inside = (depth > 0) & (u >= 0) & (u < width) & (v >= 0) & (v < height)
    return np.clip(v, 0, height - 1) * width + np.clip(u, 0, width - 1), inside


def edge_scores(appearance: Appearance, camera: PinholeCamera, cues: ImageCues, T_world_object: np.ndarray) -> np.ndarray:
    """(P,) mean agreement of each pose's visible model edges with the image gradient, in [0, 1]."""
    return _edge_scores(appearance, camera, cues, _Poses.of(camera, appearance, T_world_object))


def _in_chunks(score, poses: _Poses, samples: int) -> np.ndarray:
    """`score(chunk)` over chunks of the poses of at most CHUNK_VALUES poses × samples, joined."""
    size = max(1, CHUNK_VALUES // max(samples, 1))
    return np.concatenate([score(poses[start:start + size]) for start in range(0, len(poses), size)])


def _edge_scores(appearance: Appearance, camera: PinholeCamera, cues: ImageCues, poses: _Poses) -> np.ndarray:
    if len(poses) * len(appearance.edge_points) > CHUNK_VALUES:
        return _in_chunks(lambda chunk: _edge_scores(appearance, camera, cues, chunk), poses,
                          len(appearance.edge_points))
    # Per straight edge: whether it shows, and the direction across it in the image, which is the
    # same all along a straight edge under a pinhole (the projection of a line is a line).
    a, b = poses.facing[:, appearance.segment_planes[:, 0]], poses.facing[:, appearance.segment_planes[:, 1]]
    shown = np.repeat(np.where(appearance.segment_crease, a | b, a != b), appearance.segment_counts, axis=-1)
    x, y, z = poses.in_camera(appearance.segment_points)
    d = poses.turn(appearance.segment_directions)
    du = float(camera.K[0, 0]) * (d[:, 0] * z - x * d[:, 2])
    dv = float(camera.K[1, 1]) * (d[:, 1] * z - y * d[:, 2])
    norm2 = np.maximum(du * du + dv * dv, 1e-24)
    # n = (−dv, du)/|·|: the weights of J's entries in nᵀJn, per edge, then per sample
    counts = appearance.segment_counts
    weights = np.repeat(np.stack([dv * dv / norm2, -2.0 * du * dv / norm2, du * du / norm2]), counts, axis=-1)
    index = _pixels(camera, cues, *poses.in_camera(appearance.edge_points))
    J = [np.take(plane.reshape(-1), index) for plane in cues.tensor]  # (P, E) each
    across = J[0] * weights[0] + J[1] * weights[1] + J[2] * weights[2]
    energy = J[0] + J[2] + np.float32((EDGE_FLOOR * cues.edge_level) ** 2)
    agreement = np.maximum(across, 0.0) / energy
    return _mean_where(agreement, shown, shown)


def hue_scores(appearance: Appearance, camera: PinholeCamera, cues: ImageCues, T_world_object: np.ndarray,
               unseen: float = 0.0) -> np.ndarray:
    """(P,) mean hue agreement of each pose's visible, learned surface samples, in [0, 1];
    `unseen` for a pose that shows none of them."""
    return _hue_scores(appearance, camera, cues, _Poses.of(camera, appearance, T_world_object), unseen)


def _hue_scores(appearance: Appearance, camera: PinholeCamera, cues: ImageCues, poses: _Poses,
                unseen: float = 0.0) -> np.ndarray:
    known = ~np.isnan(appearance.surface_hue)
    if not known.any():
        return np.full(len(poses), unseen)
    if len(poses) * known.sum() > CHUNK_VALUES:
        return _in_chunks(lambda chunk: _hue_scores(appearance, camera, cues, chunk, unseen), poses, known.sum())
    points, hue = appearance.surface_points[known], appearance.surface_hue[known].astype(np.float32)
    shown = poses.facing[:, appearance.surface_planes[known]]
    index = _pixels(camera, cues, *poses.in_camera(points))
    difference = np.abs(np.take(cues.hue.reshape(-1), index) - hue)
    difference = np.minimum(difference, 360.0 - difference)
    agreement = np.maximum(1.0 - difference / np.float32(HUE_TOLERANCE_DEG), 0.0)
    counted = shown & np.take(cues.colourful.reshape(-1), index)
    return _mean_where(agreement, counted, shown, empty=unseen)


def scores(appearance: Appearance, camera: PinholeCamera, cues: ImageCues, T_world_object: np.ndarray,
           cue: str = "edge+hue") -> np.ndarray:
    """(P,) the match w_i of each pose: the edge cue, the hue cue, or their mean."""
    if cue not in CUES:
        raise ValueError(f"unknown cue '{cue}' (known: {', '.join(CUES)})")
    poses = _Poses.of(camera, appearance, T_world_object)
    if cue == "edge":
        return _edge_scores(appearance, camera, cues, poses)
    if cue == "hue":
        return _hue_scores(appearance, camera, cues, poses)
    edge = _edge_scores(appearance, camera, cues, poses)
    hue = _hue_scores(appearance, camera, cues, poses, unseen=np.nan)
    # Where a pose shows no sample of known hue (faces not seen yet), the edges judge alone.
    return np.where(np.isnan(hue), edge, 0.5 * (edge + np.nan_to_num(hue)))


def learn_hue(appearance: Appearance, camera: PinholeCamera, cues: ImageCues, T_world_object: np.ndarray) -> Appearance:
    """The appearance with the hue of every surface sample seen at `T_world_object` (4, 4) taken
    from the image, as the paper's tracker captures its texture from the first frame. Samples
    facing away, outside the image or on grey pixels keep what they had."""
    T = np.asarray(T_world_object)[None]
    shown = _Poses.of(camera, appearance, T).facing[0, appearance.surface_planes]
    uv, depth = project(camera, T, appearance.surface_points)
    index, inside = _lookup(cues, uv[0], depth[0])
    seen = shown & inside & cues.colourful.reshape(-1)[index]
    return appearance.with_hue(np.where(seen, cues.hue.reshape(-1)[index], appearance.surface_hue))


def _mean_where(values: np.ndarray, counted: np.ndarray, shown: np.ndarray, empty: float = 0.0) -> np.ndarray:
    """Per row, the sum of `values` where `counted` over the number `shown` (a shown sample that
    counts nothing scores 0); `empty` for a row that shows nothing. Overwrites `values`."""
    counts = np.count_nonzero(shown, axis=-1)
    values *= counted
    return np.where(counts > 0, values.sum(axis=-1, dtype=np.float64) / np.maximum(counts, 1), empty)
