"""Area contact on a tactile pad: how a compliant layer shares a press among its texels.

pybullet touches a finger segment at one to four points, so Eq. 12 fed with those points draws a
few dots where a real pad pressed by a cylinder shows a stripe. A real pad is covered by an
elastic layer: the object sinks into it, and every texel under the footprint carries part of the
load. Here the layer is a Winkler foundation, a bed of independent springs of stiffness E/d per
unit area (modulus E, thickness d): the object's surface stands a gap g above the pad at each
texel (measured by a ray along the pad's normal), the object sinks by the depth δ at which the
springs carry the normal force pybullet reports on the segment's inner face,
F = (E/d) · A · Σ max(δ − g, 0), and each texel's share acts as a point force at its centre in
Eqs. 11–12. The layer covers the whole face, texels or not, because pybullet puts a flat contact's
force at the corners of the overlap, which may lie off the texels; the part the face carries
beyond the texels is not read, as on a real finger. The total force is pybullet's; the layer
decides only where it goes, so a flat face gives a patch, a cylinder a stripe, an edge a line.
No library models a compliant pad for pybullet, hence this module.
"""

from __future__ import annotations

import functools

import numpy as np

from stages.grasp.hand import Pad
from stages.grasp.tactile import PadShape, texel_centres


@functools.lru_cache(maxsize=16)
def face_grid(pad: Pad) -> tuple[np.ndarray, np.ndarray]:
    """The segment's inner face on the pad's texel grid, extended along the segment: (N, 2) points
    in pad coordinates, m, and (N,) whether each is a texel (those in the pad's row-major order)."""
    first = -int(np.floor(pad.start / pad.shape.pitch))
    last = int(np.floor((pad.segment_length - pad.start) / pad.shape.pitch))
    extended = PadShape(last - first, pad.shape.cols, pad.shape.pitch)
    points = texel_centres(extended) + [first * pad.shape.pitch, 0.0]
    row = np.repeat(np.arange(first, last), pad.shape.cols)
    points.flags.writeable = False  # shared by every call
    on_pad = (row >= 0) & (row < pad.shape.rows)
    on_pad.flags.writeable = False
    return points, on_pad


def layer_forces(gaps: np.ndarray, total_force: float, stiffness: float, texel_area: float) -> np.ndarray:
    """Each texel's share of `total_force` (N) when the object sinks into the layer.

    Args:
        gaps: (N,) the object's surface above each texel, m, measured from the deepest one
            (inf where the object is not within reach).
        total_force: the pad's normal force, N.
        stiffness: the layer's spring rate per area, E / d, N/m³.
        texel_area: m².

    Returns (N,) forces, N, summing to `total_force` (zeros when nothing presses or nothing is in
    reach). The depth δ solves the piecewise-linear F = k A Σ max(δ − g, 0): with the gaps sorted,
    the first m texels carry load when δ = (F / kA + Σ_{j ≤ m} g_j) / m lies below the next gap.
    """
    gaps = np.asarray(gaps, dtype=float)
    forces = np.zeros_like(gaps)
    reached = np.isfinite(gaps)
    if total_force <= 0.0 or not reached.any():
        return forces
    sorted_gaps = np.sort(gaps[reached])
    m = np.arange(1, sorted_gaps.size + 1)
    depths = (total_force / (stiffness * texel_area) + np.cumsum(sorted_gaps)) / m
    next_gap = np.append(sorted_gaps[1:], np.inf)
    depth = depths[np.argmax(depths <= next_gap)]
    forces[reached] = stiffness * texel_area * np.maximum(depth - gaps[reached], 0.0)
    return forces * (total_force / forces.sum())  # exact to rounding
