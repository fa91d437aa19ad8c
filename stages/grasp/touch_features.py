"""Features of a real hand's electrode snapshots (BTS3's BioTac SP), two ways.

`electrodes`: the 72 raw values (ff, mf, th; 24 each), left for each classifier to normalise on its
training fold. `summary`: per sensor the mean, the standard deviation, the smallest and the largest
value, in the spirit of the moments of order 0-2 that summarise our pads' images. The electrodes are
not a grid and the data set does not give where each sits on the fingertip, so spatial moments
(a centroid, a spread) cannot be taken; these are moments of the values alone.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from schemas.errors import InputError
from stages.grasp.bts3 import ELECTRODES, SENSORS

TOUCH_FEATURES = ("electrodes", "summary")
SUMMARY_STATISTICS = ("mean", "std", "min", "max")


def touch_features(table: pd.DataFrame, features: str) -> np.ndarray:
    """(N, F) features of the rows of a `touch_grasps` table."""
    if features not in TOUCH_FEATURES:
        raise InputError(f"unknown touch features '{features}' (known: {', '.join(TOUCH_FEATURES)})", source="config",
                         field="features")
    per_sensor = [table[[f"{sensor}_{k}" for k in range(1, ELECTRODES + 1)]].to_numpy(dtype=float) for sensor in SENSORS]
    if features == "electrodes":
        return np.hstack(per_sensor)
    return np.hstack([np.column_stack([values.mean(axis=1), values.std(axis=1), values.min(axis=1), values.max(axis=1)])
                      for values in per_sensor])

