"""The windows a push is judged over: residuals of a module's predictions a second ahead.

From the observed pose at the start of each window of `WINDOW_STEPS` steps, a predictor predicts
open loop along the observed finger path to the window's end; the residual is the observed end
pose against the predicted one. `stages.push.contexts` turns residuals into evidence.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from stages.push import frames
from stages.push.experts import CONTACT_GAP
from stages.push.predictor import PushPredictor
from stages.push.trials import PushTrial

WINDOW_STEPS = 15  # one second at 15 Hz
RESIDUALS = ("dx", "dy", "dz", "rx", "ry", "rz")  # m and rotation vector, rad


def window_starts(steps: int) -> np.ndarray:
    """First steps of the windows a push of `steps` steps is judged over (the last, partial window
    dropped)."""
    return np.arange(0, steps - WINDOW_STEPS, WINDOW_STEPS)


def pose_residuals(observed: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """(..., 6) observed minus predicted pose: position (m), rotation vector (rad); poses (..., 4, 4)."""
    observed, predicted = np.asarray(observed), np.asarray(predicted)
    rotation = observed[..., :3, :3] @ np.swapaxes(predicted[..., :3, :3], -1, -2)
    rotvec = Rotation.from_matrix(rotation.reshape(-1, 3, 3)).as_rotvec().reshape(*rotation.shape[:-2], 3)
    return np.concatenate([observed[..., :3, 3] - predicted[..., :3, 3], rotvec], axis=-1)


def window_residuals(predictor: PushPredictor, trial: PushTrial) -> np.ndarray:
    """(W, 6) observed minus predicted end pose of each window: position (m), rotation vector (rad).

    The predictor's random stream restarts for each push, as in `predict_trajectory`, so the
    residuals of a push do not depend on what was judged before.
    """
    T, finger = trial.T_world_object, trial.finger
    yaw = frames.push_yaw(finger)
    predictor._rng = np.random.default_rng(getattr(predictor, "random_state", 0))
    starts = window_starts(len(finger))
    predicted = []
    for start in starts:
        pose = T[start]
        for t in range(start, start + WINDOW_STEPS):
            pose = predictor.predict_step(trial.model, pose, finger[t], finger[t + 1], yaw)
        predicted.append(pose)
    return pose_residuals(T[starts + WINDOW_STEPS], np.reshape(predicted, (-1, 4, 4)))


def window_contact(trial: PushTrial, finger_radius: float) -> np.ndarray:
    """(W,) whether the finger touches the object (observed) anywhere in each window."""
    T, finger = trial.T_world_object, trial.finger
    _, gap = frames.contact_frames(trial.model, T[:-1], finger[:-1], finger_radius)
    return np.array([np.any(gap[s:s + WINDOW_STEPS] <= CONTACT_GAP) for s in window_starts(len(finger))], dtype=bool)
