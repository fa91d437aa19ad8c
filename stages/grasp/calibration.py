"""Stage `calibrate`: the planner's calibration mode (TRO paper, Algorithm 1). A stability
classifier is trained on the executed, physically tested grasps of the calibration objects, with
as many stable as unstable grasps (the paper's 114 + 114), and saved for operation mode.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from schemas.errors import InputError
from stages.common.model_files import load_model, save_model
from stages.grasp.evaluate import CLASSIFIERS, check_classifier, stability_log_odds
from stages.grasp.experiments import load_grasps
from stages.grasp.features import GraspData


def calibrate(out_dir: Path, inputs: dict, *, classifier: str, features: str, settings: dict, seed: int) -> dict:
    """`models/stability-CLASSIFIER-FEATURES.joblib`, trained on the grasps of `inputs`' tables."""
    saved = calibrated(load_grasps(inputs), classifier, features, settings, seed,
                       source=str(inputs["grasps"][0].parent))
    save_model(saved, out_dir / "models" / f"stability-{classifier}-{features.replace('+', '_')}.joblib")
    return {"stable": saved["stable"], "unstable": saved["unstable"]}


def calibrated(data: GraspData, classifier: str, features: str, settings: dict, seed: int,
               source: str = "tables") -> dict:
    """The classifier fitted on a balanced draw of `data`, with what it takes to ask it again."""
    check_classifier(classifier, features)
    balanced = balance(data, seed, source)
    estimator, to_inputs = CLASSIFIERS[classifier](features, settings)
    estimator.fit(to_inputs(balanced), balanced.labels)
    stable = int(balanced.labels.sum())
    return {"classifier": classifier, "features": features, "settings": settings, "estimator": estimator,
            "stable": stable, "unstable": len(balanced.labels) - stable}


def balance(data: GraspData, seed: int, source: str = "tables") -> GraspData:
    """As many stable as unstable grasps, the larger class drawn at random down to the smaller."""
    counts = np.bincount(data.labels, minlength=2)
    if counts.min() == 0:
        raise InputError(f"the calibration grasps are all {'stable' if counts[0] == 0 else 'unstable'}; a classifier "
                         "needs both classes", source=source, field="stable")
    rng = np.random.default_rng(seed)
    keep = np.concatenate([rng.permutation(np.flatnonzero(data.labels == label))[:counts.min()] for label in (0, 1)])
    return data.subset(np.isin(np.arange(len(data.labels)), keep))


def load_judge(path: Path) -> Callable[[GraspData], float]:
    """A saved classifier as operation mode asks it: a held grasp's log-odds of stability."""
    return judge_of(load_model(path, expected=dict))


def judge_of(saved: dict) -> Callable[[GraspData], float]:
    """The log-odds of stability of a one-grasp `GraspData`, by a `calibrated` classifier."""
    _, to_inputs = CLASSIFIERS[saved["classifier"]](saved["features"], saved["settings"])
    return lambda held: float(stability_log_odds(saved["estimator"], to_inputs(held))[0])
