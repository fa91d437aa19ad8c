"""Observation noise of the recorded object pose, shaped like a tracker's error.

A model-based tracker's pose error drifts smoothly from frame to frame rather than jumping, so
the noise is a first-order autoregressive process per axis: stationary standard deviation
`position` (m) and `rotation` (rad), correlation time `correlation_time` (s). Zero correlation
time gives independent noise per sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated

import numpy as np

from schemas.ranges import Range


@dataclass(frozen=True)
class NoiseParams:
    """Observation noise on the recorded object pose, like the paper's tracker (about ±2 mm)."""

    # Bounds: a tracker off by more than 10 cm or half a turn, or whose errors last a minute, tracks nothing.
    position: Annotated[float, Range(ge=0, le=0.1)] = 0.0012  # m, stationary standard deviation per axis
    rotation: Annotated[float, Range(ge=0, le=math.pi)] = 0.008  # rad, stationary standard deviation per axis
    correlation_time: Annotated[float, Range(ge=0, le=60)] = 0.3  # s


class TrackerNoise:
    """AR(1) noise on 3 position and 3 rotation-vector components, one instance per trial."""

    def __init__(self, params: NoiseParams, sample_period: float, rng: np.random.Generator):
        self.scale = np.array([params.position] * 3 + [params.rotation] * 3)
        self.rho = math.exp(-sample_period / params.correlation_time) if params.correlation_time > 0 else 0.0
        self.rng = rng
        self.state = rng.normal(size=6) * self.scale

    def sample(self) -> tuple[np.ndarray, np.ndarray]:
        """The error of the next sample: position offset (m) and rotation vector (rad)."""
        current = self.state
        innovation = self.rng.normal(size=6) * self.scale * math.sqrt(1.0 - self.rho**2)
        self.state = self.rho * self.state + innovation
        return current[:3], current[3:]
