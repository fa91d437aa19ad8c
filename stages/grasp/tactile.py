"""The tactile array sensor model of the TRO paper (Eqs. 11, 12): point forces to texel images.

RobWorkSim's model, written here by hand because no library has it: each point force f at (a, b)
on a pad deforms the surface by h(x, y) = (f · n) max(−β + α / (1 + x² + y²), 0), with (x, y) the
offset from the contact in millimetres, and each texel reads the integral of h over its area
(Eq. 11), approximated by the rectangle rule on a grid of sub-points. The response is linear in
the force, so the images of several contacts add. A real pad then adds noise, saturates and
quantises: its readings are whole numbers of a 12-bit converter.

The pads of the Schunk hand (Weiss Robotics DSA 9205): proximal 14 × 6 and distal 13 × 6 texels,
3.4 mm apart. α and β are the paper's fitted parameters; the paper does not print them, so the
defaults give a footprint of about a texel's size (h vanishes 3 mm from the contact) and a reading
of about 350 of 4095 in the texel under a 1 N press, so that a pad saturates near 12 N on one spot.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal

import numpy as np

from schemas.ranges import NonNegative, Positive, PositiveInt

TEXEL_PITCH = 0.0034  # m


@dataclass(frozen=True)
class PadShape:
    """A texel array: rows along the finger, columns across it."""

    rows: int
    cols: int
    pitch: float = TEXEL_PITCH

    @property
    def size(self) -> tuple[float, float]:
        """(length, width) of the sensing area, m."""
        return self.rows * self.pitch, self.cols * self.pitch


PROXIMAL = PadShape(14, 6)
DISTAL = PadShape(13, 6)


@dataclass(frozen=True)
class TactileParams:
    """Sensor model parameters; `alpha` in 1/mm², so that a texel reads force-like units."""

    alpha: Positive = 1.0  # 1/mm²
    beta: NonNegative = 0.1  # 1/mm²: h is zero beyond sqrt(alpha / beta − 1) mm = 3 mm
    gain: Positive = 100.0  # raw counts per N of integrated deformation (N/mm² · mm²)
    noise: NonNegative = 5.0  # counts, standard deviation of the reading noise
    saturation: PositiveInt = 4095  # 12-bit readings
    subsamples: PositiveInt = 6  # rectangle-rule points per texel side: within 1 % of the exact integral
    # How a press reaches the texels: `area`, shared by the compliant layer (`pad_layer`), or
    # `point`, pybullet's contact points as they are.
    contact: Literal["area", "point"] = "area"
    # The layer: the seed gives neither value; these are a soft silicone cover's (assumed).
    layer_thickness: Positive = 0.003  # m
    layer_modulus: Positive = 1.0e6  # Pa, Young's modulus

    @property
    def layer_stiffness(self) -> float:
        """The layer's spring rate per area, N/m³."""
        return self.layer_modulus / self.layer_thickness


def deformation(x_mm: np.ndarray, y_mm: np.ndarray, normal_force: np.ndarray, params: TactileParams) -> np.ndarray:
    """Eq. (12): the surface deformation at offsets (x, y) [mm] from point forces of normal
    component `normal_force` [N] (broadcast together)."""
    return normal_force * np.maximum(-params.beta + params.alpha / (1.0 + x_mm**2 + y_mm**2), 0.0)


def ideal_image(shape: PadShape, points: np.ndarray, normal_forces: np.ndarray, params: TactileParams) -> np.ndarray:
    """Eq. (11) without noise: (rows, cols) integrated deformation of point contacts.

    Args:
        points: (K, 2) contact positions on the pad, m: (along the rows, across the columns), from
            the pad's corner at texel (0, 0)'s outer corner.
        normal_forces: (K,) the forces' components along the texel normal, N (pressing: positive).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    normal_forces = np.maximum(np.asarray(normal_forces, dtype=float).reshape(-1), 0.0)
    s = params.subsamples
    offsets = (np.arange(s) + 0.5) / s  # sub-point centres within a texel, in texels
    rows = (np.arange(shape.rows)[:, None] + offsets[None, :]).reshape(-1) * shape.pitch
    cols = (np.arange(shape.cols)[:, None] + offsets[None, :]).reshape(-1) * shape.pitch
    x = (rows[None, :] - points[:, :1]) * 1000.0  # (K, rows·s) mm
    y = (cols[None, :] - points[:, 1:]) * 1000.0  # (K, cols·s) mm
    h = deformation(x[:, :, None], y[:, None, :], normal_forces[:, None, None], params).sum(axis=0)
    cell_mm2 = (shape.pitch * 1000.0 / s) ** 2
    return h.reshape(shape.rows, s, shape.cols, s).sum(axis=(1, 3)) * cell_mm2


def texel_centres(shape: PadShape) -> np.ndarray:
    """(rows · cols, 2) texel centres in pad coordinates, m: (along the rows, across the columns),
    row-major as the pad's image."""
    rows, cols = np.meshgrid(np.arange(shape.rows), np.arange(shape.cols), indexing="ij")
    return np.column_stack([rows.ravel() + 0.5, cols.ravel() + 0.5]) * shape.pitch


@functools.lru_cache(maxsize=8)
def texel_response(shape: PadShape, params: TactileParams) -> np.ndarray:
    """(rows · cols, rows · cols) the ideal image (flattened) of a unit force at each texel's
    centre: the linear map from texel forces to the ideal image, computed once per pad shape."""
    return np.stack([ideal_image(shape, centre[None], [1.0], params).ravel() for centre in texel_centres(shape)],
                    axis=1)


def reading(ideal: np.ndarray, params: TactileParams, rng: np.random.Generator | None = None) -> np.ndarray:
    """An ideal image scaled by the gain, with noise (if `rng`), saturated and quantised as the
    pad's converter does (uint16); no contact reads (noisy) zero."""
    raw = params.gain * ideal
    if rng is not None and params.noise > 0:
        raw = raw + rng.normal(0.0, params.noise, size=raw.shape)
    return np.clip(np.rint(raw), 0, params.saturation).astype(np.uint16)


def touched(image: np.ndarray, params: TactileParams) -> bool:
    """Whether a pad's reading shows a press: a texel above 4 σ of the noise (about one pad in 400
    reads that from noise alone)."""
    return bool(image.max() > 4.0 * params.noise)


def contact_summary(images: list[np.ndarray], params: TactileParams) -> tuple[float, float]:
    """How much of the pads a press reaches, over the pads `touched`: the mean number of texels
    above 3 σ of the noise, and the fraction of those texels at saturation (NaN, NaN: none touched)."""
    shown = [image for image in images if touched(image, params)]
    if not shown:
        return float("nan"), float("nan")
    pressed = [image > 3.0 * params.noise for image in shown]
    saturated = sum(int((image[mask] >= params.saturation).sum()) for image, mask in zip(shown, pressed))
    counts = [int(mask.sum()) for mask in pressed]
    return float(np.mean(counts)), saturated / sum(counts)
