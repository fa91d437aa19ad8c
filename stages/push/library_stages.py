"""Stages of `push-self-extend` that build the module library and judge pushes with it.

Kept apart from the learner's stages because they are the costly part of the flow (every module
predicting every held-out push window by window) and depend only on the modules and the windows,
so that a change to how evidence is weighed does not redo them.
"""

from __future__ import annotations

from pathlib import Path

import joblib
import numpy as np

from schemas.errors import InputError
from stages.common.atomic import AtomicFile
from stages.common.parquet_io import read_table
from stages.push.modules import load_library, save_library, train_module
from stages.push.trials import PushTrial, load_trials
from stages.push.windows import window_contact, window_residuals


def trials_of(inputs: dict, dataset: str, object: str | None = None) -> list[PushTrial]:
    """The trials of one data set (and object) of the run's tables, in trial order.

    Raises:
        InputError: there are none (recordings of another flow given with `--from`), naming the table.
    """
    steps_path, trials_path = inputs["push_steps"][0], inputs["trials"][0]
    trials = read_table(trials_path, "trials")
    chosen = trials[(trials["dataset"] == dataset) & ((trials["object"] == object) if object else True)]
    if chosen.empty:
        raise InputError(f"no trials of data set '{dataset}'" + (f" with object '{object}'" if object else "")
                         + " (recordings of push-self-extend are needed)", source=trials_path, field="dataset")
    return load_trials(read_table(steps_path, "push_steps"), chosen, source=str(trials_path))


def object_of(trial: PushTrial) -> str:
    return trial.model.name


def fit_module(out_dir: Path, inputs: dict, *, object: str, dataset: str, params: dict) -> dict:
    """Stage `module[OBJECT]`: the object's module, trained on its pushes of `dataset`, kept as
    `parts/module-OBJECT.joblib`."""
    trials = trials_of(inputs, dataset, object)
    module = train_module(object, trials, params)
    with AtomicFile(out_dir / "parts" / f"module-{object}.joblib") as out:
        joblib.dump(module, out.file)
    return {"pushes": len(trials)}


def gather_library(out_dir: Path, inputs: dict) -> dict:
    """Stage `module-library`: the known objects' modules as the library `models/library/`."""
    modules = [joblib.load(path) for path in inputs["modules"]]
    save_library(modules, out_dir / "models" / "library")
    return {"modules": len(modules)}


def judge_pushes(out_dir: Path, inputs: dict, *, dataset: str, object: str, finger_radius: float,
                 predict: bool = False) -> dict:
    """Stage `judge[DATASET:OBJECT]`: every library module on every push of one object: window
    residuals, windows of contact and, if `predict`, the open-loop prediction of the whole push.
    Kept as `parts/judged-DATASET-OBJECT.joblib`, one dict per push."""
    modules = load_library(inputs["library"][0].parent)
    judged = []
    for trial in trials_of(inputs, dataset, object):
        entry = {"trial": trial.trial, "object": object,
                 "residuals": np.stack([window_residuals(m.predictor, trial) for m in modules]),
                 "contact": window_contact(trial, finger_radius)}
        if predict:
            entry["predictions"] = np.stack([m.predictor.predict_trajectory(trial.model, trial.T_world_object[0],
                                                                            trial.finger) for m in modules])
        judged.append(entry)
    with AtomicFile(out_dir / "parts" / f"judged-{dataset}-{object}.joblib") as out:
        joblib.dump({"modules": [m.name for m in modules], "pushes": judged}, out.file)
    return {"pushes": len(judged)}
