"""Sequential importance resampling over the object's pose (tracker paper, Section V-A).

One frame, as in the paper's Fig. 3: move every particle by the motion model (Eq. 7; the static
model of Eq. 8 does not move them), perturb it by system noise σ = (1 − c)σ₀ (Eq. 10), weigh it by
its match with the image (Eq. 9), and resample. With iterative filtering the
perturb-weigh-resample loop runs more than once per frame.

Confidence: c is the particles' mean match, each weighted as resampling weighs it (the mean over
the resampled set), so it says how well the cloud the filter keeps explains the frame. The
noise of Eq. (10) is scaled per particle by its own match in the last frame: a hypothesis that
explains the image well is perturbed little, a poor one searches widely; the best particle is
kept as it is, so a frame can never lose the best pose found. The image's edges are spread by the
observation noise (1 − c) · 4 px in the same way.

Below the confidence threshold c_th (Eq. 11) the tracker relies on the motion model alone: no
noise, and no resampling either, so the image cannot drag the particles to whatever else it
shows (the paper's tracker drifting onto the robot hand behind an occluder). The estimate is then
the motion model's: the previous estimate moved as the particles were.

Weights: the paper writes p(z | T_i) ∝ exp(w_i) with w_i a match whose scale it leaves open.
Ours lie in [0, 1], so weights are exp(`sharpness` · w_i): `sharpness` says how many times
likelier a perfectly matching pose is than one that matches nothing, on a log scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.errors import InputError
from stages.common import se3
from stages.track.appearance import Appearance
from stages.track.observation import CUES, ImageCues, PinholeCamera, image_cues, scores, window_around


@dataclass(frozen=True)
class FilterParams:
    """The tracker's settings; defaults are the paper's where it gives them.

    Attributes:
        particles: particles per frame (the paper's real-time setting: 100).
        sigma_position: σ₀ of the system noise for translation, m (Eq. 10: 0.03).
        sigma_rotation: σ₀ for rotation, rad (Eq. 10: 0.5).
        sigma_pixels: σ₀ of the observation noise, px (4): how far the image's edges are spread.
        min_sigma_pixels: the spread at full confidence, px (ours: the blur of a sharp edge).
        confidence_threshold: c_th of Eq. (11) (the paper: between 0.3 and 0.5).
        iterations: perturb-weigh-resample rounds per frame (the paper's experiments: 1).
        sharpness: weights ∝ exp(sharpness · w_i) (ours; see the module docstring).
        cue: matching cue: "edge" (Eq. 12), "hue" (Eq. 13) or "edge+hue" (their mean).
    """

    particles: int = 100
    sigma_position: float = 0.03
    sigma_rotation: float = 0.5
    sigma_pixels: float = 4.0
    min_sigma_pixels: float = 1.0
    confidence_threshold: float = 0.4
    iterations: int = 1
    sharpness: float = 50.0
    cue: str = "edge+hue"

    def __post_init__(self):
        """Reject settings no filter could run with, naming the config key (`filter.*`)."""
        for name in ("particles", "iterations"):
            if getattr(self, name) < 1:
                raise InputError("must be at least 1", source="config", field=f"filter.{name}")
        if self.cue not in CUES:
            raise InputError(f"unknown cue '{self.cue}' (known: {', '.join(CUES)})", source="config",
                             field="filter.cue")
        if not 0.0 <= self.confidence_threshold <= 1.0:
            raise InputError("must lie in [0, 1]", source="config", field="filter.confidence_threshold")
        for name in ("sigma_position", "sigma_rotation", "sigma_pixels", "min_sigma_pixels", "sharpness"):
            if getattr(self, name) < 0:
                raise InputError("must not be negative", source="config", field=f"filter.{name}")


@dataclass(frozen=True)
class FrameEstimate:
    """The filter's output for one frame."""

    pose: np.ndarray  # (4, 4) estimated T_world_object
    confidence: float  # c of Eq. (10): the particles' mean match, weighted as resampling weighs them
    particles: np.ndarray  # (P, 4, 4) the particle set after the frame
    visual: bool  # whether the image was used (c above c_th), else the motion model alone


class ParticleFilter:
    """Tracks one object through a sequence of frames.

    Args:
        appearance: the object's edge and surface samples (with hue learned, for the hue cue).
        camera: the calibrated camera.
        params: the filter's settings.
        rng: seed or generator; the same seed gives the same track.
    """

    def __init__(self, appearance: Appearance, camera: PinholeCamera, params: FilterParams = FilterParams(),
                 rng: np.random.Generator | int | None = 0):
        self.appearance, self.camera, self.params = appearance, camera, params
        self.rng = np.random.default_rng(rng)
        low, high = appearance.edge_points.min(axis=0), appearance.edge_points.max(axis=0)
        self._corners = np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                                  for z in (low[2], high[2])])  # of the model's bounding box

    def start(self, T_world_object: np.ndarray, image: np.ndarray) -> FrameEstimate:
        """All particles at the initial pose (the paper initialises by recognition); the first
        confidence is the match there."""
        T = np.asarray(T_world_object, dtype=float)
        self.particles = np.repeat(T[None], self.params.particles, axis=0)
        self.pose = T
        cues = image_cues(image, self.params.min_sigma_pixels)
        self.confidence = float(scores(self.appearance, self.camera, cues, T[None], self.params.cue)[0])
        self.match = np.full(self.params.particles, self.confidence)
        return FrameEstimate(T, self.confidence, self.particles, True)

    def step(self, image: np.ndarray, motion: np.ndarray) -> FrameEstimate:
        """One frame.

        Args:
            image: (H, W, 3) BGR frame.
            motion: the motion model's body-frame motion of the object since the last frame,
                (4, 4) for all particles alike or (P, 4, 4) one per particle.
        """
        motion = np.asarray(motion, dtype=float)
        self.particles = self.particles @ motion
        moved_pose = self.pose @ (motion if motion.ndim == 2 else se3.mean(motion, np.ones(len(motion))))
        params = self.params
        visual = False
        for _ in range(params.iterations):
            quiet = self.confidence <= params.confidence_threshold  # Eq. (11): the motion model alone
            unperturbed = self.particles
            if not quiet:
                self.particles = self.particles @ self._noise()
            match = self._weigh(self._cues(image), self.particles)
            weights = np.exp(params.sharpness * (match - match.max()))
            weights /= weights.sum()
            self.confidence = float(weights @ match)
            if quiet or self.confidence <= params.confidence_threshold:
                if quiet:  # the cloud as the motion model moved it, its best hypothesis first
                    order = np.argsort(-match, kind="stable")
                    self.particles, self.match = self.particles[order], match[order]
                else:  # lost in this frame: no noise after all (Eq. 11)
                    self.particles = unperturbed
                break
            self.pose = se3.mean(self.particles, weights)
            chosen = self._resample(weights)
            chosen[0] = np.argmax(weights)
            self.particles, self.match = self.particles[chosen], match[chosen]
            visual = True
        if not visual:
            self.pose = moved_pose
        return FrameEstimate(self.pose, self.confidence, self.particles, visual)

    def _cues(self, image: np.ndarray) -> ImageCues:
        """The frame's cues, its edges spread by the observation noise (1 − c)σ₀ (Eq. 10), in the
        window the particles can see."""
        spread = max((1.0 - self.confidence) * self.params.sigma_pixels, self.params.min_sigma_pixels)
        window = window_around(self.camera, self.particles, self._corners, int(np.ceil(3.0 * spread)) + 2)
        return image_cues(image, spread, window)

    def _weigh(self, cues: ImageCues, particles: np.ndarray) -> np.ndarray:
        return scores(self.appearance, self.camera, cues, particles, self.params.cue)

    def _noise(self) -> np.ndarray:
        """Body-frame perturbations, σ = (1 − c)σ₀ (Eq. 10) with c each particle's own match, so
        that a good hypothesis spawns a tight cloud and a poor one a wide search; the best
        particle (first after resampling) is kept as it is."""
        scale = (1.0 - self.match)[:, None]
        scale[0] = 0.0
        sigma = np.repeat([self.params.sigma_rotation, self.params.sigma_position], 3)
        return se3.from_euler6(self.rng.normal(size=(len(self.particles), 6)) * sigma * scale)

    def _resample(self, weights: np.ndarray) -> np.ndarray:
        """Systematic resampling: low variance, one random number per frame."""
        positions = (self.rng.uniform() + np.arange(len(weights))) / len(weights)
        return np.minimum(np.searchsorted(np.cumsum(weights), positions), len(weights) - 1)

