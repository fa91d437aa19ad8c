"""One-step planar pose change and its normalised mean squared error, the metric of Bauza and
Rodriguez (2017) on the MIT pushing data set, so that our forward models can be set beside theirs.

For every step of a test push, a predictor starts from the object's true pose and the finger's
planned motion over the step, and predicts where the object ends (a rollout of one step, so that every
predictor, the physics replay too, is asked the same way); the change (dx, dy, dyaw) is taken in
the object's frame at the step's start. NMSE is each component's mean squared error divided by the
variance of its true value over the test steps, averaged over the three components: 1 is no better
than predicting the mean change, 0 is perfect.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from stages.common import se3
from stages.push.frames import push_yaw
from stages.push.predictor import PushPredictor
from stages.push.trials import PushTrial

COMPONENTS = ("dx", "dy", "dyaw")


def planar_change(T_from: np.ndarray, T_to: np.ndarray) -> np.ndarray:
    """(..., 3) the planar motion from `T_from` to `T_to` (..., 4, 4), in `T_from`'s frame: dx, dy (m), dyaw (rad)."""
    relative = se3.compose(se3.inverse(T_from), T_to)
    return np.stack([relative[..., 0, 3], relative[..., 1, 3],
                     np.arctan2(relative[..., 1, 0], relative[..., 0, 0])], axis=-1)


def one_step_changes(predictor: PushPredictor, trial: PushTrial) -> tuple[np.ndarray, np.ndarray]:
    """(true, predicted), each (T-1, 3): every step's planar change, from the true pose at its start."""
    truth, finger = trial.T_world_object_true, trial.planned_finger
    yaw = push_yaw(finger)
    predicted = np.stack([predictor.predict_trajectory(trial.model, truth[k], finger[k:k + 2], yaw)[-1]
                          for k in range(len(truth) - 1)])
    return planar_change(truth[:-1], truth[1:]), planar_change(truth[:-1], predicted)


def nmse(changes: pd.DataFrame) -> dict:
    """NMSE overall and per component, from rows of `true_dx`, `pred_dx`, … (a `one_step_changes` table)."""
    per = {}
    for component in COMPONENTS:
        true, predicted = changes[f"true_{component}"].to_numpy(), changes[f"pred_{component}"].to_numpy()
        variance = true.var()
        per[f"nmse_{component}"] = float(np.mean((predicted - true) ** 2) / variance) if variance > 0 else float("nan")
    return {"nmse": float(np.mean(list(per.values()))), **per, "steps": len(changes)}
