import numpy as np
import pandas as pd
import pytest

from schemas.errors import InputError
from stages.grasp.calibration import balance, calibrated, judge_of
from stages.grasp.closed_loop import closed_loop_trials
from stages.grasp.features import FEATURES, POSE_COLUMNS, grasp_data


def tables(stable):
    """Grasp tables whose stable grasps press twice as hard."""
    rng = np.random.default_rng(0)
    rows = [{"grasp": f"g{i}", "sample": k, **dict(zip(FEATURES["tactile+joints"],
                                                        rng.normal(2.0 if s else 1.0, 0.2, size=43)))}
            for i, s in enumerate(stable) for k in range(4)]
    grasps = pd.DataFrame([{"grasp": f"g{i}", "object": "box", "strategy": "planner", "stable": s,
                            **dict(zip(POSE_COLUMNS, [0.0] * 6 + [1.0])), "approach_angle": 1.5}
                           for i, s in enumerate(stable)])
    return pd.DataFrame(rows), grasps


def test_calibration_balances_the_classes_and_its_classifier_judges_a_grasp():
    sequences, grasps = tables([True] * 6 + [False] * 14)
    data = grasp_data(sequences, grasps)
    assert np.bincount(balance(data, seed=0).labels).tolist() == [6, 6]
    saved = calibrated(data, "adaboost", "tactile+joints", {}, seed=0)
    assert (saved["stable"], saved["unstable"]) == (6, 6)
    judge = judge_of(saved)
    assert judge(data.subset(np.arange(20) == 0)) > 0 > judge(data.subset(np.arange(20) == 19))


def test_one_class_of_calibration_grasps_is_a_one_line_error():
    sequences, grasps = tables([True] * 5)
    with pytest.raises(InputError, match="field 'stable'.*all stable"):
        balance(grasp_data(sequences, grasps), seed=0)


def test_a_policy_without_its_calibrated_classifier_or_an_unknown_policy_is_an_error(tmp_path):
    common = dict(object="cylinder", trials=1, max_attempts=1, seed=0, preshape="parallel", offsets=[0.0],
                  max_boxes=1, uncertainty={}, world={}, tactile={}, shake={}, setup={})
    with pytest.raises(InputError, match="field 'policies'.*unknown policy 'guess'"):
        closed_loop_trials(tmp_path, {"planned": [], "models": []}, policies=["guess"], **common)
    with pytest.raises(InputError, match="policy 'assess_hmm' needs the calibrated classifier"):
        closed_loop_trials(tmp_path, {"planned": [], "models": []}, policies=["assess_hmm"], **common)
