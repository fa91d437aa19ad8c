"""The grasp-stability experiment flow on a small recorded data set, and the splits it tests by."""

import numpy as np
import pandas as pd
import pytest

from pipeline import config as configlib
from pipeline.configs import GraspExpConfig
from pipeline.engine import run_flow
from schemas.errors import InputError
from stages.grasp.experiments import splits
from stages.grasp.features import GraspData


def test_known_unknown_and_all_split_the_objects_as_the_paper_did():
    grasps = pd.DataFrame({"object": ["a"] * 8 + ["b"] * 8, "stable": [True, False] * 8})
    data = GraspData(grasps, [np.zeros((2, 43))] * 16)
    known = list(splits(data, "known", 2, 0))
    assert [(node, fold) for node, fold, _, _ in known] == [("a", 0), ("a", 1), ("b", 0), ("b", 1)]
    for node, _, train, test in known:
        objects = grasps["object"].to_numpy()
        assert set(objects[train]) == set(objects[test]) == {node} and not np.any(train & test)
        assert grasps["stable"][test].mean() == 0.5  # stratified
    unknown = list(splits(data, "unknown", 2, 0))
    assert [(node, train.sum(), test.sum()) for node, _, train, test in unknown] == [("a", 8, 8), ("b", 8, 8)]
    assert all(set(grasps["object"][test]) == {node} != set(grasps["object"][train]) for node, _, train, test in unknown)
    pooled = list(splits(data, "all", 4, 0))
    assert len(pooled) == 4 and sum(test.sum() for *_, test in pooled) == 16
    with pytest.raises(InputError, match="fewer than the 5 folds"):
        list(splits(data, "known", 5, 0))


def test_a_small_run_writes_the_results_and_the_summary(tmp_path):
    config = configlib.to_dict(configlib.resolve(GraspExpConfig, overrides=[
        "objects=[cylinder,box]", "strategies=[side]", "per_class=3", "shards=1", "folds=3",
        "classifiers=[adaboost,klr,hmm_lr]", "experiments=[known,unknown]", "hmm_states=2", "hmm_mix=1"]))
    out = run_flow("grasp-exp-objects", config, tmp_path / "run", show_progress=False)
    results = pd.read_parquet(out / "tables" / "grasp_results.parquet")
    assert set(results["experiment"]) == {"known", "unknown"} and set(results["node"]) == {"cylinder", "box"}
    assert set(results["features"]) == {"tactile", "tactile+joints", "pose", "tactile+pose"}
    assert len(results) == 2 * 3 * 7 + 2 * 7  # known: objects x folds x feature sets; unknown: objects x sets
    assert results["rate"].between(0.0, 1.0).all()
    tested = results.groupby("experiment")["n_test"].unique()
    assert list(tested["known"]) == [2] and list(tested["unknown"]) == [6]  # a third of 6 grasps; all 6
    summary = pd.read_parquet(out / "tables" / "grasp_summary.parquet")
    assert {"mean", "cylinder", "box"} == set(summary["node"])
    assert (out / "figures" / "grasp_rates.png").is_file() and "| known | mean | adaboost |" in (out / "report.md").read_text()


def test_the_hmm_structure_is_both_numbers_or_neither():
    with pytest.raises(InputError, match="hmm_mix"):
        configlib.resolve(GraspExpConfig, overrides=["hmm_states=3"]).validate()
