"""Training and testing a stability classifier on grasp data: what each classifier sees, how fast
it learns and judges, and its rate of correct classification.

Classifiers by name: `adaboost` and `svm` judge the observation at the static state; `hmm_lr` and
`hmm_ergodic` the whole sequence; `klr` the static-state moments with the gripper pose and the
approach angle, its bandwidth σ_t and regulariser c chosen by cross-validation on each training set. Feature sets: `tactile` and `tactile+joints` for the first four (the TRO paper's
"wo/j" and "w/j"); `tactile`, `pose` and `tactile+pose` for `klr` (the IROS paper's three rows).
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np
from sklearn.model_selection import GridSearchCV

from schemas.errors import InputError
from stages.grasp.features import GraspData, moments_apart
from stages.grasp.folds import InnerFolds
from stages.grasp.hmm import HMMPairClassifier
from stages.grasp.klr import KernelLogisticRegression
from stages.grasp.oneshot import ONE_SHOT

_KLR_KERNELS = {"tactile": "tactile", "pose": "pose", "tactile+pose": "both"}


def _one_shot(name: str) -> Callable:
    return lambda features, settings: (ONE_SHOT[name](**settings), lambda data: data.final(features))


def _hmm(topology: str) -> Callable:
    def make(features, settings):
        return (HMMPairClassifier(topology=topology, n_moments=moments_apart(features), **settings),
                lambda data: data.series(features))
    return make


KLR_GRID = {"sigma_t": (0.5, 1.0, 2.0, 3.0, 5.0), "c": (0.001, 0.01, 0.1, 1.0)}
"""The IROS paper's cross-validated KLR settings: σ_t between 0.5 and 5, and the regulariser c."""
KLR_SEARCH_SAMPLES = 300  # the search's folds split at most this many training grasps (the IROS sets: 50–232)


def _klr(features, settings):
    """KLR with σ_t (when the kernel has touch) and c chosen by 5-fold cross-validation on the
    training set (a share of it, past `KLR_SEARCH_SAMPLES` grasps), unless `settings` fixes them."""
    estimator = KernelLogisticRegression(features=_KLR_KERNELS[features], **settings)
    grid = {key: list(values) for key, values in KLR_GRID.items()
            if key not in settings and not (key == "sigma_t" and features == "pose")}
    if grid:
        estimator = GridSearchCV(estimator, grid, cv=InnerFolds(max_samples=KLR_SEARCH_SAMPLES))
    return estimator, lambda data: data.touch_and_pose()


CLASSIFIERS = {"adaboost": _one_shot("adaboost"), "svm": _one_shot("svm"), "hmm_lr": _hmm("left_to_right"),
               "hmm_ergodic": _hmm("ergodic"), "klr": _klr}
"""Classifier name → (features, settings) → (unfitted estimator, its inputs from `GraspData`)."""

FEATURE_SETS = {"adaboost": ("tactile+joints", "tactile"), "svm": ("tactile+joints", "tactile"),
                "hmm_lr": ("tactile+joints", "tactile"), "hmm_ergodic": ("tactile+joints", "tactile"),
                "klr": ("tactile+pose", "tactile", "pose")}
"""The feature sets each classifier takes, the default first."""


def check_classifier(classifier: str, features: str) -> None:
    """A one-line error for an unknown classifier or a feature set it does not take."""
    if classifier not in CLASSIFIERS:
        raise InputError(f"unknown classifier '{classifier}' (known: {', '.join(CLASSIFIERS)})", source="config",
                         field="classifiers")
    if features not in FEATURE_SETS[classifier]:
        raise InputError(f"{classifier} takes the feature sets {', '.join(FEATURE_SETS[classifier])}, not "
                         f"'{features}'", source="config", field="features")


def fit_and_score(classifier: str, features: str, train: GraspData, test: GraspData,
                  settings: dict | None = None) -> dict:
    """Fit on `train`, judge `test`: the rate of correct classification, the set sizes, the
    training time (s), the judging time per grasp (ms) and each test grasp's `log_odds`."""
    check_classifier(classifier, features)
    estimator, inputs = CLASSIFIERS[classifier](features, settings or {})
    started = time.perf_counter()
    estimator.fit(inputs(train), train.labels)
    trained = time.perf_counter() - started
    test_inputs = inputs(test)
    started = time.perf_counter()
    predicted = estimator.predict(test_inputs)
    judged = time.perf_counter() - started
    return {"rate": float(np.mean(predicted == test.labels)), "n_train": len(train.labels),
            "n_test": len(test.labels), "train_seconds": trained, "classify_ms": 1000.0 * judged / len(test.labels),
            "log_odds": stability_log_odds(estimator, test_inputs)}


def stability_log_odds(estimator, X) -> np.ndarray:
    """(N,) how strongly each grasp is judged stable: the HMM pair's log-likelihood ratio less its
    threshold (equal priors, as the TRO paper), else log P(stable) / P(unstable). Positive means
    judged stable, as `predict` decides; the TRO paper's Fig. 11 plots the negative."""
    if isinstance(estimator, HMMPairClassifier):  # −inf against −inf: undecided
        return np.nan_to_num(estimator.decision_function(X) - estimator.threshold, nan=0.0, posinf=1e12, neginf=-1e12)
    estimator = getattr(estimator, "best_estimator_", estimator)  # a settings search: the model it chose
    if isinstance(estimator, KernelLogisticRegression):  # its log-odds, without the round trip through P
        return estimator.decision_function(X)
    stable = np.clip(estimator.predict_proba(X)[:, 1], 1e-15, 1.0 - 1e-15)
    return np.log(stable) - np.log1p(-stable)
