"""push-exp2 and push-exp5 small: each tests on the data set its design names; the smallest run is
also computed again on the dask runner, to the same tables."""

import json

import pandas as pd
import pytest
from push_experiment_runs import predictors_flag, run_small, small_config, summary, trials_tested

from pipeline.engine import run_flow

# Two simulate batches and a learned predictor besides the references: work for the dask runner to share out.
EXP2 = ["trials=[4]", "folds=2", "batch_size=2", predictors_flag("regression", "static", "constant_velocity")]


@pytest.fixture(scope="module")
def exp2(tmp_path_factory):
    return run_small("push-exp2", tmp_path_factory, *EXP2)


def test_exp2_is_the_small_box_and_every_push_moves_it(exp2):
    assert set(trials_tested(exp2)["object"]) == {"small_box"}
    # Predicting no motion is off by about the whole range exactly when every push moves the box.
    assert 0.8 < summary(exp2).loc[(4, "static"), "E_av_norm"] < 1.2


def test_the_dask_runner_gives_the_same_tables(exp2, tmp_path, monkeypatch):
    monkeypatch.setenv("DEXTER_HOME", str(tmp_path / "fresh-home"))  # nothing cached: really compute
    dasked = run_flow("push-exp2", small_config("push-exp2", *EXP2), tmp_path / "dask", runner="dask", workers=2,
                      show_progress=False)
    for run in (exp2, dasked):
        stages = json.loads((run / "manifest.json").read_text())["stages"].values()
        assert not any(stage["cache_hit"] for stage in stages)
    for table in ("push_steps", "trials", "prediction_errors", "push_results", "push_summary"):
        pd.testing.assert_frame_equal(pd.read_parquet(dasked / "tables" / f"{table}.parquet"),
                                      pd.read_parquet(exp2 / "tables" / f"{table}.parquet"))


def test_exp5_flange_angles_vary_between_pushes(tmp_path_factory):
    run = run_small("push-exp5", tmp_path_factory, "trials=[6]", "folds=2", predictors_flag("static"))
    objects = trials_tested(run)["object"]
    assert objects.nunique() == 6 and all(name.startswith("polyflap:") for name in objects)
    angles = [float(name.split(":")[1]) for name in objects]
    assert 60.0 <= min(angles) and max(angles) <= 120.0


