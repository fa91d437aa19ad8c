"""h-step prediction errors restarted from the true pose: a poor one-step model or open-loop drift.

An open-loop error (E_av) mixes how wrong each step is with how the errors compound over a push.
Here every `stride`-th step of a test push starts a fresh prediction from the true pose there,
along the planned finger path; its point error h steps later (Eq. 13) is set against the error of
predicting no motion over those h steps (the object's true displacement), so that E_norm is 1 for
standing still, whatever the horizon.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from stages.common import metrics
from stages.push.frames import push_yaw
from stages.push.predictor import PushPredictor
from stages.push.trials import PushTrial

HORIZONS = (1, 5, 15, 50, 150)
STRIDE = 15  # steps between restarts: one second at the sample rate


def horizon_errors(predictor: PushPredictor, trial: PushTrial, points: np.ndarray,
                   horizons: tuple[int, ...] = HORIZONS, stride: int = STRIDE) -> list[dict]:
    """Per horizon the push can hold: the summed error of its h-step predictions (`E_sum`, m), the
    summed error of standing still (`R_sum`, m) and the number of restarts (`starts`).

    One rollout per restart, as long as the longest horizon that fits, serves every horizon.
    """
    truth, finger = trial.T_world_object_true, trial.planned_finger
    yaw, last = push_yaw(finger), len(truth) - 1
    sums = {h: [0.0, 0.0, 0] for h in horizons}
    for start in range(0, last, stride):
        reach = min(max(horizons), last - start)
        if reach < min(horizons):
            break
        predicted = predictor.predict_trajectory(trial.model, truth[start], finger[start:start + reach + 1], yaw)
        for h in (h for h in horizons if h <= reach):
            sums[h][0] += float(metrics.point_errors(predicted[h], truth[start + h], points))
            sums[h][1] += float(metrics.point_errors(truth[start], truth[start + h], points))
            sums[h][2] += 1
    return [{"horizon": h, "E_sum": e, "R_sum": r, "starts": n} for h, (e, r, n) in sums.items() if n]


def horizon_table(parts: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """`push_horizons` from per-push `horizon_errors` rows: per `keys` and horizon, the mean h-step
    error `E` (m) and `E_norm`, its ratio to standing still's (sums over every restart of every push)."""
    grouped = parts.groupby([*keys, "horizon"], sort=False)
    sums = grouped[["E_sum", "R_sum", "starts"]].sum()
    table = pd.DataFrame({"E": sums["E_sum"] / sums["starts"],
                          "E_norm": sums["E_sum"] / sums["R_sum"].where(sums["R_sum"] > 0),
                          "starts": sums["starts"], "pushes": grouped.size()})
    return table.reset_index()
