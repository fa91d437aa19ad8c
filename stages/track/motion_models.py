"""How the tracker's particles move from one camera frame to the next (tracker paper, Eqs. 7, 8).

* `static` (Eq. 8): not at all; the system noise alone must find the object again.
* `learned` (Eq. 7): by the forward model of the push paper, given the recorded finger motion:
  every particle moves by the model's single most likely motion of the object, predicted from the
  tracker's current estimate, as the paper does.
* `learned_sampling`: each particle moves by its own draw from the model's density conditioned on
  that particle's pose (the paper's future work: "the predictor provides only the most likely
  pose ... we do not make full use yet of the probabilistic framework"), so the cloud keeps the
  spread of plausible outcomes while the image cannot correct it, and a particle the finger does
  not reach stays where it is, on average.

The forward models predict one step of their training data (15 Hz); the camera runs faster
(30 Hz). At the first frame of each step the model predicts the step from the tracker's estimate
and the finger's motion over it, and in each frame of the step the particles move by the share
of it that one frame takes (`se3.power`, along the motion's screw).
"""

from __future__ import annotations

import numpy as np

from stages.common import se3
from stages.push.frames import push_yaw
from stages.push.objects import ObjectModel
from stages.push.predictor import PushPredictor

MOTION_MODELS = ("static", "learned", "learned_sampling")


class StaticMotion:
    """Eq. (8): the particles stay where they are."""

    def motion(self, estimate: np.ndarray, particles: np.ndarray | None, frame: int,
               rng: np.random.Generator) -> np.ndarray:
        return np.eye(4)


class LearnedMotion:
    """Eq. (7): the particles move as a push forward model predicts.

    Args:
        predictor: a fitted forward model (`sample_steps` is needed for `sampling`).
        model: the tracked object's model.
        finger: (F, 3) finger tip centre at every camera frame, world frame, m.
        frames_per_step: camera frames in one step of the predictor (camera fps / its rate).
        sampling: draw one motion per particle from the model's density at that particle, instead
            of every particle's moving by its mode at the estimate.
    """

    def __init__(self, predictor: PushPredictor, model: ObjectModel, finger: np.ndarray, frames_per_step: int,
                 sampling: bool = False):
        if frames_per_step < 1:
            raise ValueError(f"frames_per_step must be at least 1, got {frames_per_step}")
        if sampling and not hasattr(predictor, "sample_steps"):
            raise ValueError(f"{type(predictor).__name__} cannot sample motions; learned_sampling needs an "
                             "expert predictor (single_expert or multi_expert)")
        self.predictor, self.model, self.finger = predictor, model, np.asarray(finger, dtype=float)
        self.frames_per_step, self.sampling = frames_per_step, sampling
        self.yaw = push_yaw(self.finger)
        self._share: np.ndarray | None = None  # the current step's motion per frame

    def motion(self, estimate: np.ndarray, particles: np.ndarray | None, frame: int,
               rng: np.random.Generator) -> np.ndarray:
        """Body-frame motion from frame `frame` − 1 to `frame`: (4, 4), or with sampling (P, 4, 4),
        one per particle of `particles` (P, 4, 4).

        The most likely motion is predicted at a step's first frame, from the estimate then, and
        its share serves every frame of the step (one optimisation per step of the model). Draws
        are made afresh at every frame, from each particle's pose then, since resampling
        reorders the particles in between."""
        start = frame - 1
        first = start - start % self.frames_per_step
        if self.sampling or start == first or self._share is None:
            end = min(first + self.frames_per_step, len(self.finger) - 1)
            if end <= first:
                return np.eye(4)
            finger, finger_next = self.finger[first], self.finger[end]
            if self.sampling:
                before = np.asarray(particles)
                after = self.predictor.sample_steps(self.model, before, finger, finger_next, self.yaw, rng)
            else:
                before = estimate
                after = self.predictor.predict_step(self.model, estimate, finger, finger_next, self.yaw)
            self._share = se3.power(se3.relative(before, after), 1.0 / (end - first))
        return self._share


def motion_model(name: str, predictor: PushPredictor | None, model: ObjectModel, finger: np.ndarray,
                 frames_per_step: int):
    """A motion model by its name in the tables."""
    if name not in MOTION_MODELS:
        raise ValueError(f"unknown motion model '{name}' (known: {', '.join(MOTION_MODELS)})")
    if name == "static":
        return StaticMotion()
    if predictor is None:
        raise ValueError(f"motion model '{name}' needs a fitted predictor")
    return LearnedMotion(predictor, model, finger, frames_per_step, sampling=name == "learned_sampling")
