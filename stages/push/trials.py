"""Push trials as the predictors see them: observed object poses, the finger path, the object model.

Built from the `push_steps` and `trials` tables, so a predictor never reads a recording or the
simulator; everything here is what the robot observed or planned. The finger comes twice: as
measured, which lags the plan and stops where the object blocks it (so it carries some of the
outcome), and as planned, which is all a forward model may know before the push starts.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pandas as pd

from schemas.errors import InputError
from stages.common import se3
from stages.push.objects import ObjectModel, load_object
from stages.push.plans import FAMILIES, PushPlan


@dataclass(frozen=True)
class PushTrial:
    """One observed push."""

    trial: int
    model: ObjectModel
    T_world_object: np.ndarray  # (T, 4, 4) observed object poses
    finger: np.ndarray  # (T, 3) finger tip centres, world frame, m
    T_world_object_true: np.ndarray  # (T, 4, 4) ground truth, for evaluation only
    finger_planned: np.ndarray | None = None  # (T, 3) the commanded path; None: the measured one

    @property
    def planned_finger(self) -> np.ndarray:
        """(T, 3) the finger path as planned before the push: what predictions start from."""
        return self.finger if self.finger_planned is None else self.finger_planned


def planned_path(row, times: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """The commanded finger centres at the step `times` of a trials-table `row`.

    A simulated push follows a `PushPlan` with its holds and constant speed; an imported push's
    plan holds only its end points and no timing, so there the measured tip (a position-controlled
    robot's) is the best account of what was commanded.
    """
    if row.family not in FAMILIES:
        return measured
    start = np.array([row.push_start_x, row.push_start_y, row.push_start_z])
    end = np.array([row.push_end_x, row.push_end_y, row.push_end_z])
    return PushPlan(row.family, start, end).finger_at(times)


def poses_of(frame: pd.DataFrame, prefix: str) -> np.ndarray:
    """The (T, 4, 4) poses stored under `prefix` in a steps table."""
    position = frame[[f"{prefix}_{a}" for a in "xyz"]].to_numpy()
    quat = frame[[f"{prefix}_{a}" for a in ("qx", "qy", "qz", "qw")]].to_numpy()
    return se3.from_pos_quat(position, quat)


@functools.lru_cache(maxsize=64)
def _model(name: str) -> ObjectModel:
    return load_object(name)


def load_trials(steps: pd.DataFrame, trials: pd.DataFrame, source: str = "trials") -> list[PushTrial]:
    """The trials of the tables, in trial order.

    Raises:
        InputError: a trial whose object model cannot be loaded, or a trial without steps, naming it.
    """
    by_trial = dict(tuple(steps.groupby("trial", sort=True)))
    result = []
    for row in trials.sort_values("trial").itertuples(index=False):
        if row.trial not in by_trial:
            raise InputError(f"trial {row.trial} has no rows in push_steps", source=source, field="trial")
        try:
            model = _model(row.object)
        except InputError as error:
            raise InputError(f"trial {row.trial}: object model '{row.object}' not found ({error})",
                             source=source, field="object") from None
        frame = by_trial[row.trial].sort_values("step")
        finger = frame[["finger_x", "finger_y", "finger_z"]].to_numpy()
        result.append(PushTrial(int(row.trial), model, poses_of(frame, "object"), finger, poses_of(frame, "true_object"),
                                planned_path(row, frame["time"].to_numpy(), finger)))
    return result


def evenly(count: int, *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """At most `count` rows of each array, drawn evenly over them: consecutive steps of a push add
    little, so a learner that cannot take every step takes them spread over all pushes."""
    if len(arrays[0]) <= count:
        return arrays
    keep = np.linspace(0, len(arrays[0]) - 1, count).round().astype(int)
    return tuple(a[keep] for a in arrays)
