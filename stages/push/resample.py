"""Stage `resample-push`: push tables resampled to another step rate, the forward models' by default.

The forward models step at the rate they learnt at (`SAMPLE_HZ`); real recordings come at their own
(the MIT pushes' motion capture at about 250 Hz, with uneven stamps). Each trial is sampled anew
every 1/rate s from its first stamp to its last: positions linearly, orientations by spherical
linear interpolation, contact from the nearest original sample. The trials can be sorted into
data sets by their objects on the way (train on these shapes, test on those).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation, Slerp

from schemas.errors import InputError
from schemas.tables import POSITION_SUFFIXES, QUATERNION_SUFFIXES
from stages.common.parquet_io import read_table, write_table
from stages.push.simulate import SAMPLE_HZ

POSES = ("finger", "object", "true_object")


def resample_push(out_dir: Path, inputs: dict, *, rate_hz: float = SAMPLE_HZ,
                  datasets: dict[str, list[str]] | None = None) -> dict:
    """`tables/resampled/push_steps.parquet` and `tables/resampled/trials.parquet` (`n_steps` updated).

    Args:
        inputs: the `push_steps` and `trials` tables.
        rate_hz: the new step rate.
        datasets: if given, data set name → objects: each trial's `dataset` becomes the one its
            object is in (a flow's training and test shapes), and trials of other objects are left out.
    """
    if rate_hz <= 0:
        raise InputError("must be positive", source="config", field="rate_hz")
    steps = read_table(inputs["push_steps"][0], "push_steps")
    trials = read_table(inputs["trials"][0], "trials")
    if datasets is not None:
        dataset_of = {object: name for name, objects in datasets.items() for object in objects}
        trials = trials[trials["object"].isin(dataset_of)].assign(dataset=lambda t: t["object"].map(dataset_of))
        steps = steps[steps["trial"].isin(trials["trial"])]
    resampled = pd.concat([resample_trial(frame.sort_values("time"), rate_hz)
                           for _, frame in steps.groupby("trial", sort=True)], ignore_index=True)
    trials = trials.assign(n_steps=trials["trial"].map(resampled.groupby("trial").size()).astype("int32"))
    write_table(resampled, out_dir / "tables" / "resampled" / "push_steps.parquet", "push_steps")
    write_table(trials, out_dir / "tables" / "resampled" / "trials.parquet", "trials")
    return {"trials": len(trials), "steps": len(resampled), "from steps": len(steps)}


def resample_trial(frame: pd.DataFrame, rate_hz: float) -> pd.DataFrame:
    """One trial's steps (in time order) every 1/rate_hz s from its first time to its last."""
    time = frame["time"].to_numpy()
    time, unique = np.unique(time, return_index=True)  # a repeated stamp keeps its first sample
    frame = frame.iloc[unique]
    if len(time) < 2:
        raise InputError(f"trial {int(frame['trial'].iloc[0])} has fewer than two distinct times",
                         source="push_steps", field="time")
    new = np.arange(time[0], time[-1] + 1e-9, 1.0 / rate_hz)
    columns = {"trial": int(frame["trial"].iloc[0]), "step": np.arange(len(new), dtype=np.int32), "time": new - time[0]}
    for pose in POSES:
        for axis in POSITION_SUFFIXES:
            columns[f"{pose}_{axis}"] = np.interp(new, time, frame[f"{pose}_{axis}"].to_numpy())
        quats = frame[[f"{pose}_{q}" for q in QUATERNION_SUFFIXES]].to_numpy()
        turned = Slerp(time, Rotation.from_quat(quats))(new).as_quat()
        for k, q in enumerate(QUATERNION_SUFFIXES):
            columns[f"{pose}_{q}"] = turned[:, k]
    nearest = np.clip(np.searchsorted(time, new), 1, len(time) - 1)
    nearest -= (new - time[nearest - 1]) < (time[nearest] - new)
    columns["contact"] = frame["contact"].to_numpy()[nearest]
    return pd.DataFrame(columns)
