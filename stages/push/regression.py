"""The regression predictor: LWPR learning the quasi-static map F_qs of Eq. (2).

F_qs : T^{A_t,B_t}, T^{B_t,O}, T^{A_t,A_{t+1}} → T^{B_t,B_{t+1}}, with the conditioning of the
global expert as input (`frames.global_features`) and the body-frame object motion as the
paper's 6 numbers as output; a push is predicted by iterating it.

Ours beyond the paper: the map is learned, and applied, only where the finger is within
`CONTACT_MARGIN` of the object; farther away the quasi-static object stays put. Learned from every
step, a smooth regressor blurs the sharp edge of contact over centimetres and predicts motion
before the finger arrives, and on untouched steps the observed "motion" is the tracker's noise
alone. LWPR's settings are chosen per training pool by grouped cross-validation of the one-step
error (`select_settings`).
"""

from __future__ import annotations

import numpy as np
from sklearn.metrics import make_scorer
from sklearn.model_selection import GridSearchCV, GroupKFold

from stages.common import se3
from stages.push import frames
from stages.push.lwpr import LWPRRegressor
from stages.push.objects import ObjectModel
from stages.push.predictor import PushPredictor
from stages.push.trials import PushTrial, evenly

CONTACT_MARGIN = 0.005  # m: a step is learned and predicted while the finger is this near the object

# The search's start and its fixed part: inputs in the global feature scales, metrics held fixed
# (LWPR's own metric descent, from narrow fields at its default rate, shrank fields ten-thousandfold
# along some inputs and fitted the tracker noise), three passes over the data.
LWPR_SETTINGS = {"init_D": 0.2, "update_D": False, "norm_in": np.array(frames.GLOBAL_FEATURE_SCALES), "n_epochs": 3}
LWPR_GRID = {"init_D": (0.003, 0.01, 0.03, 0.1)}


def one_step_pairs(trials: list[PushTrial], finger_radius: float,
                   margin: float = CONTACT_MARGIN) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The observed steps with the finger within `margin` of the object: global conditioning
    (N, 16), body-frame motion (N, 6) and the trial each came from (N,)."""
    X, Y, groups = [], [], []
    for trial in trials:
        T, finger = trial.T_world_object, trial.finger
        near = touching(trial.model, T[:-1], finger[:-1], finger_radius, margin)
        X.append(frames.global_features(T[:-1], finger[:-1], finger[1:], frames.push_yaw(finger))[near])
        Y.append(se3.to_euler6(se3.motion_in_body(T[:-1], T[1:]))[near])
        groups.append(np.full(int(near.sum()), trial.trial))
    return np.concatenate(X), np.concatenate(Y), np.concatenate(groups)


def touching(model: ObjectModel, T_world_object: np.ndarray, finger: np.ndarray, finger_radius: float,
             margin: float = CONTACT_MARGIN) -> np.ndarray:
    """(N,) whether the finger tip is within `margin` of the object at each pose."""
    _, gap = frames.contact_frames(model, np.asarray(T_world_object), np.asarray(finger), finger_radius)
    return gap <= margin


def standardised_error(Y: np.ndarray, predicted: np.ndarray) -> float:
    """Mean squared one-step error, each output over its own variance (rad and m made comparable)."""
    return float(np.mean((predicted - Y) ** 2 / np.maximum(Y.var(axis=0), 1e-18)))


def select_settings(X: np.ndarray, Y: np.ndarray, groups: np.ndarray, grid: dict, start: dict,
                    folds: int = 3, random_state=0) -> tuple[dict, list[dict]]:
    """The `grid` point (over the `start` settings) with the lowest held-out one-step error,
    folds grouped by push; and every point's score."""
    search = GridSearchCV(LWPRRegressor(random_state=random_state, **start), {k: list(v) for k, v in grid.items()},
                          scoring=make_scorer(standardised_error, greater_is_better=False),
                          cv=GroupKFold(min(folds, len(np.unique(groups)))))
    search.fit(X, Y, groups=groups)
    scores = [{**params, "error": -score} for params, score in
              zip(search.cv_results_["params"], search.cv_results_["mean_test_score"])]
    return search.best_params_, scores


class TouchedStepRegression(PushPredictor):
    """Base of the one-step regressions: learned from the touched steps (`one_step_pairs`), applied
    while the finger touches, the object left still otherwise. Subclasses fill `_motion`."""

    def _training_pairs(self, trials: list[PushTrial]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        X, Y, groups = one_step_pairs(trials, self.finger_radius)
        if not len(X):
            raise ValueError(f"no training step has the finger within {CONTACT_MARGIN * 1000:.0f} mm of the object")
        return X, Y, groups

    def _motion(self, x: np.ndarray) -> np.ndarray:
        """(6,) the body-frame motion the model predicts for one conditioning vector (1, 16)."""
        raise NotImplementedError

    def predict_step(self, model: ObjectModel, T_world_object, finger, finger_next, yaw) -> np.ndarray:
        T = np.asarray(T_world_object, dtype=float)
        if not touching(model, T[None], finger[None], self.finger_radius)[0]:
            return T
        return T @ se3.from_euler6(self._motion(frames.global_features(T[None], finger[None], finger_next[None], yaw)))


class RegressionPredictor(TouchedStepRegression):
    """One LWPR model from the global conditioning to the one-step motion of a touched object.

    Args:
        lwpr: keyword arguments of `LWPRRegressor` over `LWPR_SETTINGS`, the search's start.
        grid: candidate values of LWPR settings, searched on the training pushes (3 folds grouped
            by push) on `tuning_samples` of their steps; None or {} keeps the start.
        max_samples: at most this many training steps, drawn evenly from all trials: LWPR learns
            sample by sample, and consecutive steps of a push add little.
        tuning_samples: steps the search learns from in each of its folds.
        finger_radius: tip radius, m, for the contact test.
        random_state: seeds LWPR's sample order.

    Fitted attributes: `settings_` (what the final model used) and `tuning_scores_` (each grid
    point's held-out standardised one-step error).
    """

    def __init__(self, lwpr: dict | None = None, grid: dict | None = LWPR_GRID, max_samples: int = 20000,
                 tuning_samples: int = 2000, finger_radius: float = 0.01, random_state=0):
        self.lwpr = lwpr
        self.grid = grid
        self.max_samples = max_samples
        self.tuning_samples = tuning_samples
        self.finger_radius = finger_radius
        self.random_state = random_state

    def fit(self, trials: list[PushTrial]) -> "RegressionPredictor":
        X, Y, groups = self._training_pairs(trials)
        settings = {**LWPR_SETTINGS, **(self.lwpr or {})}
        self.tuning_scores_ = []
        if self.grid and len(np.unique(groups)) >= 2:
            chosen, self.tuning_scores_ = select_settings(*evenly(self.tuning_samples, X, Y, groups), self.grid,
                                                          settings, random_state=self.random_state)
            settings |= chosen
        self.settings_ = settings
        X, Y = evenly(self.max_samples, X, Y)
        self.model_ = LWPRRegressor(random_state=self.random_state, **settings).fit(X, Y)
        return super().fit(trials)

    def chosen_settings(self) -> dict[str, float]:
        """The searched LWPR settings the final model used."""
        return {name: self.settings_[name] for name in (self.grid or {})}

    def _motion(self, x: np.ndarray) -> np.ndarray:
        return self.model_.predict(x)[0]
