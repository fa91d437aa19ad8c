"""The interface every push forward model follows, and the rollout loop they share.

A predictor is fitted on observed trials and predicts a whole push open loop: from the object's
observed start pose and the planned finger path alone, each step's prediction feeds the next,
with no correction (push paper, Section VI-B). Subclasses fill `predict_step`; the base class
owns the loop (as hmmlearn's base class owns EM).
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator

from stages.push.frames import push_yaw
from stages.push.objects import ObjectModel
from stages.push.trials import PushTrial


class PushPredictor(BaseEstimator):
    """Base class: `fit(trials)`, `predict_step(...)`, `predict_trajectory(...)`."""

    def fit(self, trials: list[PushTrial]) -> "PushPredictor":
        """Learn from observed trials; the base learns nothing."""
        self.n_train_trials_ = len(trials)
        return self

    def chosen_settings(self) -> dict[str, float]:
        """What `fit` chose from the training pushes (estimated parameters, selected settings), by
        name, for reports; the base chooses nothing."""
        return {}

    def predict_step(self, model: ObjectModel, T_world_object: np.ndarray, finger: np.ndarray,
                     finger_next: np.ndarray, yaw: float) -> np.ndarray:
        """The object's pose after one step (4x4), from its pose and the finger's motion.

        Args:
            model: the object's model (a new shape at test time is allowed).
            T_world_object: current object pose, 4x4.
            finger, finger_next: finger tip centre now and one step later, m.
            yaw: the push's horizontal direction, rad (orients the finger frame).
        """
        raise NotImplementedError

    def predict_trajectory(self, model: ObjectModel, T_world_object_0: np.ndarray, finger: np.ndarray,
                           yaw: float | None = None) -> np.ndarray:
        """(T, 4, 4) predicted poses for a finger path (T, 3), starting at the observed start pose.

        Args:
            yaw: the push's direction (rad); None: that of `finger`. A piece of a push (a few steps
                of it, maybe where the finger rests) passes its whole path's.
        """
        yaw = push_yaw(finger) if yaw is None else yaw
        poses = [np.asarray(T_world_object_0, dtype=float)]
        for t in range(len(finger) - 1):
            poses.append(self.predict_step(model, poses[-1], finger[t], finger[t + 1], yaw))
        return np.stack(poses)
