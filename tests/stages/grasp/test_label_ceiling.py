import numpy as np
import pandas as pd

from stages.grasp.features import FEATURES, POSE_COLUMNS, grasp_data
from stages.grasp.label_ceiling import label_ceiling, slip_ratio


def decided_by_pose(n=40, seed=0):
    """Grasps whose touch is noise and whose label is whether the hand sits left of the centre."""
    rng = np.random.default_rng(seed)
    rows, grasps = [], []
    for i in range(n):
        offset = rng.uniform(-0.05, 0.05)
        for k in range(3):
            rows.append({"grasp": f"g{i}", "sample": k, **dict(zip(FEATURES["tactile+joints"], rng.normal(size=43)))})
        grasps.append({"grasp": f"g{i}", "object": "box", "strategy": "side", "stable": offset < 0, "scale": 1.0,
                       **dict(zip(POSE_COLUMNS, [offset, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])),
                       "slip_translation": 0.002 if offset < 0 else 0.012, "slip_rotation": 1.0})
    return grasp_data(pd.DataFrame(rows), pd.DataFrame(grasps))


def test_a_label_the_pose_decides_is_told_by_the_pose_and_not_by_noisy_touch():
    data = decided_by_pose()
    [row] = label_ceiling(data, folds=5).to_dict("records")
    assert row["object"] == "box" and row["grasps"] == 40
    assert row["true_pose"] >= 0.9 and row["both"] >= 0.85
    assert row["touch"] <= 0.75
    assert row["near_bound"] == 1 - data.labels.mean()  # the unstable slipped 1.2 cm: within 1.5 times 1 cm


def test_the_slip_ratio_is_the_larger_slip_against_its_bound():
    grasps = pd.DataFrame({"slip_translation": [0.005, 0.02, np.inf], "slip_rotation": [20.0, 1.0, np.inf]})
    assert list(slip_ratio(grasps)) == [2.0, 2.0, np.inf]
