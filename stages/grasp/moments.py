"""Image moments of tactile images up to order 2 (TRO paper, Eq. 5): six numbers per pad.

m_pq = Σ_z Σ_y z^p y^q f(z, y) with z the horizontal (column) and y the vertical (row) texel
index: m00 is the total pressure, m10 and m01 its first moments, m20, m11, m02 its spread. Written
out with numpy: OpenCV's `cv2.moments` gives the same raw moments but for one image at a time
and as floats of its own, and grasp sequences need them for every pad and sample at once.
"""

from __future__ import annotations

import numpy as np

MOMENTS = ("m00", "m10", "m01", "m20", "m11", "m02")
ORDERS = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))  # (p, q) of each, in MOMENTS order


def image_moments(images: np.ndarray) -> np.ndarray:
    """(..., 6) the moments of (..., rows, cols) tactile images, in MOMENTS order."""
    images = np.asarray(images, dtype=float)
    y = np.arange(images.shape[-2], dtype=float)[:, None]  # row index: vertical
    z = np.arange(images.shape[-1], dtype=float)[None, :]  # column index: horizontal
    return np.stack([(images * z**p * y**q).sum(axis=(-2, -1)) for p, q in ORDERS], axis=-1)
