"""Synthetic grasps the classifier tests share: separable by how hard and how soon the pads press."""

import numpy as np
import pandas as pd

from stages.grasp.features import FEATURES, POSE_COLUMNS, grasp_data


def synthetic(n=40, seed=0):
    """Grasps whose pads press harder, sooner and with the gripper lower when they are stable."""
    rng = np.random.default_rng(seed)
    rows, grasps = [], []
    for i in range(n):
        stable = i % 2 == 0
        samples = int(rng.integers(8, 14))
        for k in range(samples):
            rise = min(1.0, (k + 1) / (samples / (3.0 if stable else 1.5)))
            values = rng.normal(0.0, 0.3, size=43) + (2.0 if stable else 1.0) * rise
            rows.append({"grasp": f"g{i}", "sample": k, **dict(zip(FEATURES["tactile+joints"], values))})
        pose = [0.1, 0.0, (0.0 if stable else 0.05) + rng.normal(0.0, 0.005), 0.0, 0.0, 0.0, 1.0]
        grasps.append({"grasp": f"g{i}", "object": "box", "strategy": "box", "stable": stable,
                       **dict(zip(POSE_COLUMNS, pose)), "approach_angle": 1.5})
    return grasp_data(pd.DataFrame(rows), pd.DataFrame(grasps))
