"""Small versions of the push paper's experiments: each flow end to end, and what it should show.

Sizes are far below the paper's (tens of training pushes, a few test pushes), so only the
properties that already hold clearly at this size are asserted: the product of experts beats
standing still and constant velocity, and violates impenetrability less than LWPR on a new
object (exp 4, linked cylinders); the physics baseline beats predicting no motion; every flow
tests on the data set its design names. Two of the paper's claims are strict xfails, to turn
into tests when they hold: LWPR beating standing still from 10 pushes, and the product keeping
the finger out of the object on exp 3's new push direction. The smallest run is also computed again on the dask runner, to the same tables.
"""

import json

import numpy as np
import pandas as pd
import pytest

from pipeline import config as configlib
from pipeline.engine import run_flow
from pipeline.flows import FLOWS
from pipeline.flows.push_experiments import TEST_IDS

SMALL = ["test_trials=4", "batch_size=8", "n_points=30", "rerun_trials=1"]
COMPARED = ["multi_expert", "regression"]  # what the claims compare; the single expert would only add time


def small_config(flow, *overrides):
    return configlib.to_dict(configlib.resolve(FLOWS[flow].config, overrides=[*SMALL, *overrides]))


def run_small(flow, tmp_path_factory, *overrides):
    return run_flow(flow, small_config(flow, *overrides), tmp_path_factory.mktemp(flow) / "run", show_progress=False)


def predictors_flag(*names):
    return "predictors=[" + ",".join(f'"{name}"' for name in names) + "]"


# Two simulate batches and a learned predictor besides the references: work for the dask runner to share out.
EXP2 = ["trials=[4]", "folds=2", "batch_size=2", predictors_flag("regression", "static", "constant_velocity")]


def summary(run):
    return pd.read_parquet(run / "tables" / "push_summary.parquet").set_index(["pool_trials", "predictor"])


def trials_tested(run):
    trials = pd.read_parquet(run / "tables" / "trials.parquet").set_index("trial")
    return trials.loc[sorted(pd.read_parquet(run / "tables" / "prediction_errors.parquet")["trial"].unique())]


@pytest.fixture(scope="module")
def exp1(tmp_path_factory):
    # Physics replays every training push over its tuning grid, so the sizes are kept tiny; it beats
    # standing still by a factor of five or more from two trials on (seeds 0-2).
    return run_small("push-exp1", tmp_path_factory, "trials=[2,4]", "folds=2", predictors_flag("physics", "static"))


def test_exp1_learning_curve_over_both_sizes_and_physics_beats_standing_still(exp1):
    table = summary(exp1)
    assert sorted(table.index.get_level_values("pool_trials").unique()) == [2, 4]
    assert table.loc[(4, "physics"), "train_trials"] == 2  # two folds of four
    assert table.loc[(4, "physics"), "n_test"] == 4 and table.loc[(4, "physics"), "folds"] == 2
    assert table.loc[(4, "physics"), "E_av_norm"] < 0.5 * table.loc[(4, "static"), "E_av_norm"]
    assert (exp1 / "figures" / "learning_curve.png").is_file() and (exp1 / "figures" / "errors.png").is_file()
    assert "| exp1 |" in (exp1 / "report.md").read_text()


@pytest.fixture(scope="module")
def learned_exp1(tmp_path_factory):
    return run_small("push-exp1", tmp_path_factory, "trials=[20]", "folds=2",
                     predictors_flag("multi_expert", "regression", "static", "constant_velocity"))


def test_exp1_product_of_experts_beats_constant_velocity_and_standing_still(learned_exp1):
    table = summary(learned_exp1).loc[20]
    assert table.loc["multi_expert", "E_av_norm"] < table.loc["constant_velocity", "E_av_norm"]
    assert table.loc["multi_expert", "E_av_norm"] < table.loc["static", "E_av_norm"]
    horizons = pd.read_parquet(learned_exp1 / "tables" / "push_horizons.parquet")
    assert set(horizons["horizon"]) == {1, 5, 15, 50, 150}
    assert np.allclose(horizons.loc[horizons["predictor"] == "static", "E_norm"], 1.0)
    assert (learned_exp1 / "figures" / "horizons.png").is_file()


@pytest.mark.xfail(strict=True, reason="from 10 pushes per fold LWPR's mean E_av^norm is 1.7 against static's 1.0, "
                                       "one push with little motion dominating it")
def test_exp1_regression_beats_standing_still(learned_exp1):
    table = summary(learned_exp1).loc[20]
    assert table.loc["regression", "E_av_norm"] < table.loc["static", "E_av_norm"]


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


@pytest.fixture(scope="module")
def exp3(tmp_path_factory):
    return run_small("push-exp3", tmp_path_factory, "trials=[20]", predictors_flag("multi_expert", "static"))


def test_exp3_product_of_experts_predicts_the_new_push_direction(exp3):
    tested = trials_tested(exp3)
    assert set(tested["family"]) == {"inside"} and tested.index.min() >= TEST_IDS
    table = summary(exp3).loc[20]
    assert table.loc["multi_expert", "E_av_norm"] < table.loc["static", "E_av_norm"]


@pytest.mark.xfail(strict=True, reason="the product of experts moves the polyflap too little on inside pushes: "
                                       "137 mm·steps of finger penetration against standing still's 79 at 20 pushes")
def test_exp3_product_of_experts_keeps_the_finger_out_on_the_new_push_direction(exp3):
    # Against standing still rather than LWPR: at 4 test pushes LWPR's order turns on its chosen settings.
    table = summary(exp3).loc[20]
    assert table.loc["multi_expert", "finger_penetration"] < table.loc["static", "finger_penetration"]


# Exp 4 and the linked cylinders keep 40 trials: at 20 the order of the violations turns on the seed.
def test_exp4_tests_on_the_box_and_the_product_violates_less_than_regression(tmp_path_factory):
    run = run_small("push-exp4", tmp_path_factory, "trials=[40]", predictors_flag(*COMPARED))
    assert set(trials_tested(run)["object"]) == {"box"}
    violations = summary(run).loc[40, "violations"]
    assert violations["multi_expert"] < violations["regression"]


def test_exp5_flange_angles_vary_between_pushes(tmp_path_factory):
    run = run_small("push-exp5", tmp_path_factory, "trials=[6]", "folds=2", predictors_flag("static"))
    objects = trials_tested(run)["object"]
    assert objects.nunique() == 6 and all(name.startswith("polyflap:") for name in objects)
    angles = [float(name.split(":")[1]) for name in objects]
    assert 60.0 <= min(angles) and max(angles) <= 120.0


def test_linked_cylinders_are_new_and_the_product_violates_less_than_regression(tmp_path_factory):
    run = run_small("push-linked", tmp_path_factory, "trials=[40]", predictors_flag(*COMPARED))
    trials = pd.read_parquet(run / "tables" / "trials.parquet")
    assert set(trials.loc[trials["dataset"] == "train", "object"]) == {"cylinder", "box"}
    assert set(trials_tested(run)["object"]) == {"linked_cylinders"}
    violations = summary(run).loc[40, "violations"]
    assert violations["multi_expert"] < violations["regression"]
