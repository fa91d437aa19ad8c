"""How much of a grasp's label its final state decides: the ceiling every classifier works under.

The world calls a grasp stable when the object slips in the hand by less than fixed bounds during
the physical test (1 cm, 10°). Where most grasps slip close to a bound, a few millimetres decide
the label and no percept of the static state can tell it. Per object this module gives the share
of grasps whose largest slip lies near a bound, and the cross-validated AdaBoost rate from what
the hand senses (moments, joints), from what it does not (its exact pose in the object frame and
the object's scale), and from both: the last is as much as the grasp's final state can say.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.model_selection import StratifiedKFold, cross_val_score

from stages.common.parquet_io import write_table
from stages.grasp.experiments import load_grasps
from stages.grasp.features import POSE_COLUMNS, GraspData
from stages.grasp.oneshot import adaboost
from stages.grasp.physical_test import ShakeParams

NEAR = 1.5
"""A slip within this factor of its bound, either way, is near it."""


def label_ceiling_stage(out_dir: Path, inputs: dict, *, objects: list[str], folds: int, seed: int,
                        shake: dict) -> dict:
    """Stage `label-ceiling`: `tables/grasp_label_ceiling.parquet` for the grasps of `objects`."""
    table = label_ceiling(load_grasps(inputs, objects), folds, seed, ShakeParams(**shake))
    write_table(table, out_dir / "tables" / "grasp_label_ceiling.parquet", "grasp_label_ceiling")
    return {"objects": len(table), "mean both": float(table["both"].mean())}


def slip_ratio(grasps: pd.DataFrame, bounds: ShakeParams = ShakeParams()) -> np.ndarray:
    """(N,) each grasp's largest slip as a multiple of its bound (1: on the bound; inf: dropped)."""
    return np.maximum(grasps["slip_translation"].to_numpy(float) / bounds.slip_translation,
                      grasps["slip_rotation"].to_numpy(float) / bounds.slip_rotation_deg)


def label_ceiling(data: GraspData, folds: int = 10, seed: int = 0, bounds: ShakeParams = ShakeParams()) -> pd.DataFrame:
    """Per object: its grasps, the share whose slip is near a bound, and the cross-validated
    AdaBoost rates from touch (moments and joints), from the true pose and scale, and from both
    (NaN where a class has fewer than two grasps)."""
    rows = []
    for object in sorted(data.grasps["object"].unique()):
        mine = data.subset((data.grasps["object"] == object).to_numpy())
        ratio = slip_ratio(mine.grasps, bounds)
        touch = mine.final("tactile+joints")
        pose = mine.grasps[list(POSE_COLUMNS) + ["scale"]].to_numpy(float)
        rarer = int(np.bincount(mine.labels, minlength=2).min())
        split = StratifiedKFold(min(folds, rarer), shuffle=True, random_state=seed) if rarer >= 2 else None

        def rate(features: np.ndarray) -> float:
            if split is None:
                return float("nan")
            return float(cross_val_score(adaboost(seed=seed), features, mine.labels, cv=split).mean())

        rows.append({"object": object, "grasps": len(mine.labels),
                     "near_bound": float(np.mean((ratio > 1 / NEAR) & (ratio < NEAR))),
                     "touch": rate(touch), "true_pose": rate(pose), "both": rate(np.hstack([touch, pose]))})
    return pd.DataFrame(rows)
