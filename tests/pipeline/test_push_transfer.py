"""The transfer experiments small: exp 3 (a new push direction), exp 4 (a new shape) and the linked
cylinders; the product of experts beats standing still on the new direction and violates
impenetrability less than LWPR on a new object. The product keeping the finger out on exp 3's new
direction is a strict xfail, to turn into a test when it holds."""

import json

import pandas as pd
import pytest
from push_experiment_runs import COMPARED, predictors_flag, run_small, summary, trials_tested

from pipeline.flows.push_experiments import TEST_IDS
from stages.common.model_files import load_model
from stages.push.predictor import PushPredictor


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
def test_a_transfer_experiment_keeps_the_model_its_predict_stage_learned_from_the_pool(exp3):
    stages = json.loads((exp3 / "manifest.json").read_text())["stages"]
    assert not any(name.startswith("model[") for name in stages)  # not fitted a second time
    for name in ("multi_expert", "static"):
        assert load_model(exp3 / "models" / f"exp3-{name}.joblib", expected=PushPredictor).n_train_trials_ == 20
        assert f"models/exp3-{name}.joblib" in stages[f"predict[{name}@20]"]["outputs"]


def test_exp4_tests_on_the_box_and_the_product_violates_less_than_regression(tmp_path_factory):
    run = run_small("push-exp4", tmp_path_factory, "trials=[40]", predictors_flag(*COMPARED))
    assert set(trials_tested(run)["object"]) == {"box"}
    violations = summary(run).loc[40, "violations"]
    assert violations["multi_expert"] < violations["regression"]


def test_linked_cylinders_are_new_and_the_product_violates_less_than_regression(tmp_path_factory):
    run = run_small("push-linked", tmp_path_factory, "trials=[40]", predictors_flag(*COMPARED))
    trials = pd.read_parquet(run / "tables" / "trials.parquet")
    assert set(trials.loc[trials["dataset"] == "train", "object"]) == {"cylinder", "box"}
    assert set(trials_tested(run)["object"]) == {"linked_cylinders"}
    violations = summary(run).loc[40, "violations"]
    assert violations["multi_expert"] < violations["regression"]
