"""Whether a visit is new to a module: how far its open-loop prediction of each push goes wrong.

A push's score under a module is −log E_av^norm (Eqs. 15–16) of the module's prediction of the
push open loop, from the observed start pose along the observed finger path, against the
observed poses, up to the push's steady horizon (`steady_horizon`). Windows a second long that
restart from the observed pose (`stages.push.windows`, the posterior's evidence) tell contexts
apart, but hardly a new object from a known one that moves like it: over a second the object
moves little more than the tracker's noise, so a wedge under the polyflap's module scores about
a nat per window below a polyflap, within the polyflap's own spread. Over the whole push a
module's small errors in how the object turns and slides add up, and the wedge's E_av^norm
under the polyflap's module is about twice what the wedge's own module makes of it.

The steady horizon ends at the first window of contact in which the object tumbles (turns more
than `TUMBLE_DEGREES` about a horizontal axis). A tilt, topple or roll changes how the object
rests on the table, which no module foresees well from the few topples it learned from, and
after it open-loop predictions of every module are off by centimetres: they show that the
modules do not foresee topples, not which object was pushed. Steps at which the object has moved
less than `MIN_TRAVEL` are not divided by, since there the ratio is one of tracker noise to
tracker noise; a push whose object does not move that far within its horizon has no score.

Thresholds (`visit_thresholds`) are the lower prediction bound of the mean score of a visit's
pushes, from scores of a module on held-out pushes of its own context. The spread of one push's
score is pooled over the known contexts (`pooled_spread`): it is taken to be about the same for
every context (standard deviations 0.38 to 0.79 on seeds 0–2, where a context has 11 to 15
scored pushes). A module's own scored pushes are often too few to estimate a spread of its own:
a created module has a handful (from two, the 2 % bound lies 16 standard deviations down and
explains anything), and an upright cylinder topples before it has moved `MIN_TRAVEL` in most
pushes, which left 3 scored of 15, whose spread came out 0.07 on one seed and 1.05 on another.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import t as student_t

from stages.common import metrics
from stages.push.predictor import PushPredictor
from stages.push.trials import PushTrial
from stages.push.windows import WINDOW_STEPS, window_starts

TUMBLE_DEGREES = 3.0  # a window tumbles when the object turns more than this about a horizontal axis
MIN_TRAVEL = 0.01  # m: a step's error is divided by the object's travel only once it has gone this far
SCORE_POINTS = 100  # points on the object its errors are measured at (Eq. 13)


def window_tumble(trial: PushTrial) -> np.ndarray:
    """(W,) how far the object turns about a horizontal axis over each window, as observed [deg]
    (a turn about the vertical, a slide's, is not counted)."""
    T = trial.T_world_object
    starts = window_starts(len(trial.finger))
    turn = T[starts + WINDOW_STEPS, :3, :3] @ np.swapaxes(T[starts, :3, :3], -1, -2)
    return np.degrees(np.linalg.norm(Rotation.from_matrix(turn).as_rotvec()[:, :2], axis=1))


def steady_horizon(trial: PushTrial, contact: np.ndarray) -> int:
    """Steps of the push before its first window of `contact` in which the object tumbles (the
    whole push, `len(finger) - 1` steps, when there is none)."""
    tumbling = np.nonzero(np.asarray(contact, dtype=bool) & (window_tumble(trial) > TUMBLE_DEGREES))[0]
    return int(window_starts(len(trial.finger))[tumbling[0]]) if len(tumbling) else len(trial.finger) - 1


def push_score(predicted: np.ndarray, trial: PushTrial, horizon: int) -> float:
    """−log E_av^norm of an open-loop prediction (T, 4, 4) of the push over its first `horizon`
    steps, against the observed poses; NaN when the object moves less than `MIN_TRAVEL` in them."""
    if horizon < 1:
        return np.nan
    points = trial.model.sample_points(SCORE_POINTS, np.random.default_rng(0))
    steps = slice(0, horizon + 1)
    error = metrics.trajectory_errors(predicted[steps], trial.T_world_object[steps], points, MIN_TRAVEL)["E_av_norm"]
    return float(-np.log(max(error, 1e-6))) if np.isfinite(error) else np.nan  # an exact prediction: 13.8


def predicted_score(predictor: PushPredictor, trial: PushTrial, horizon: int) -> float:
    """`push_score` of the predictor's open-loop prediction of the push."""
    predicted = predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.finger)
    return push_score(predicted, trial, horizon)


def pooled_spread(groups: list[np.ndarray]) -> tuple[float, int]:
    """The standard deviation of one push's score within a context, pooled over contexts (each
    group one context's scores; NaN ones left out), and its degrees of freedom."""
    groups = [np.asarray(g, dtype=float)[np.isfinite(g)] for g in groups]
    dof = sum(len(g) - 1 for g in groups if len(g) > 1)
    if dof < 1:
        raise ValueError("pooling a spread needs a context with at least 2 scored pushes")
    return float(np.sqrt(sum(((g - g.mean()) ** 2).sum() for g in groups if len(g) > 1) / dof)), dof


def visit_thresholds(scores: np.ndarray, max_pushes: int, rate: float,
                     spread: tuple[float, int] | None = None) -> tuple[float, ...]:
    """Novelty thresholds for visits of 1 … `max_pushes` scored pushes: the lower `rate`
    prediction bound of the mean score of k new pushes of the module's own context.

    The n held-out scores are taken as normal, so the mean of k new ones lies below
    x̄ + t_rate · s · √(1/k + 1/n) with probability `rate`: a visit of more pushes strays less
    from the mean, and a mean of few held-out pushes gets the wider bound it warrants.

    Args:
        scores: the module's scores of held-out pushes of its context (NaN ones left out).
        spread: a pooled standard deviation and its degrees of freedom (`pooled_spread`) to use
            instead of the scores' own, for a module of too few pushes to estimate one.
    """
    scores = np.asarray(scores, dtype=float)
    scores = scores[np.isfinite(scores)]
    n = len(scores)
    if n < (1 if spread else 2):
        raise ValueError(f"need at least {1 if spread else 2} scored held-out pushes, got {n}")
    deviation, dof = spread if spread else (scores.std(ddof=1), n - 1)
    quantile = student_t.ppf(rate, dof)
    return tuple(float(scores.mean() + quantile * deviation * np.sqrt(1.0 / k + 1.0 / n))
                 for k in range(1, max_pushes + 1))


def context_thresholds(own_scores: dict[str, np.ndarray], max_pushes: int,
                       rate: float) -> tuple[dict[str, tuple[float, ...]], tuple[float, int]]:
    """Each known module's `visit_thresholds` from its scores on held-out pushes of its own
    context, all with the spread pooled over them (`pooled_spread`), and that spread. A module
    none of whose pushes is scored gets no thresholds of its own."""
    spread = pooled_spread(list(own_scores.values()))
    return {name: visit_thresholds(scores, max_pushes, rate, spread) for name, scores in own_scores.items()
            if np.isfinite(scores).any()}, spread
