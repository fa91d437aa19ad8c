"""The evaluate stage: bad tables are named, small experiments give the tables the flows promise."""

import hashlib
import json
from dataclasses import asdict

import joblib
import numpy as np
import pandas as pd
import pytest
import sklearn

from schemas.errors import InputError
from stages.common.model_files import load_model
from stages.common.parquet_io import read_table
from stages.push import evaluate as evaluate_stage
from stages.push.baselines import StaticPredictor
from stages.push.evaluate import fit_model, predict_push, summarise_push
from stages.push.extract import extract_push
from stages.push.noise import NoiseParams
from stages.push.predictor import PushPredictor
from stages.push.simulate import simulate_batch
from stages.push.trials import load_trials
from stages.push.world import WorldParams


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pushes")
    for batch, (dataset, object, trials) in enumerate([("train", "box", range(4)), ("test", "small_box", [100])]):
        simulate_batch(folder, {}, batch=batch, trials=list(trials), object=object, family="random", seed=5,
                       world=asdict(WorldParams()), noise=asdict(NoiseParams()), dataset=dataset)
    extract_push(folder, {"episodes": sorted((folder / "episodes").glob("*.mcap"))})
    return folder / "tables"


def evaluate(out, tables, predictors=("static", "constant_velocity"), train_sizes=(2, 4), **overrides):
    """The stages as the flows wire them: predict per predictor and size, then evaluate."""
    inputs = {"push_steps": [tables / "push_steps.parquet"], "trials": [tables / "trials.parquet"]}
    params = dict(experiment="small", folds=2, n_points=20, seed=0, finger_radius=0.01, train_dataset="train")
    params |= overrides
    largest = max(train_sizes)
    for size in train_sizes:
        for name in predictors:
            predict_push(out, inputs, predictor=name, pool_trials=size, rerun_trials=int(size == largest), **params)
    errors = sorted((out / "parts").glob("errors-*.parquet"))
    curves = sorted((out / "parts").glob(f"curves-*@{largest}.npy"))
    return summarise_push(out, {"errors": errors, "curves": curves}, experiment="small")


def test_cross_validation_over_training_sizes(tmp_path, tables):
    evaluate(tmp_path, tables)
    results = read_table(tmp_path / "tables" / "push_results.parquet", "push_results")
    assert sorted(set(results["pool_trials"])) == [2, 4]
    assert sorted(set(results["train_trials"])) == [1, 2]  # two folds: each model learns from half the pool
    assert results.groupby(["pool_trials", "predictor"]).size().tolist() == [2, 2, 2, 2]  # folds
    summary = read_table(tmp_path / "tables" / "push_summary.parquet", "push_summary")
    assert summary.set_index(["pool_trials", "predictor"]).loc[(4, "static"), "n_test"] == 4
    assert (tmp_path / "figures" / "learning_curve.png").is_file()
    assert {path.name for path in (tmp_path / "rerun").iterdir()} == {"evaluate-static.rrd",
                                                                      "evaluate-constant_velocity.rrd"}


def test_model_stage_keeps_the_predictor_fitted_on_every_training_trial(tmp_path, tables):
    inputs = {"push_steps": [tables / "push_steps.parquet"], "trials": [tables / "trials.parquet"]}
    fit_model(tmp_path, inputs, experiment="small", predictor="constant_velocity", pool_trials=None,
              finger_radius=0.01, train_dataset="train")
    path = tmp_path / "models" / "small-constant_velocity.joblib"
    model = load_model(path, expected=PushPredictor)
    assert model.n_train_trials_ == 4


def test_a_model_file_dexter_did_not_write_loads_only_if_trusted(tmp_path, tables):
    inputs = {"push_steps": [tables / "push_steps.parquet"], "trials": [tables / "trials.parquet"]}
    fit_model(tmp_path, inputs, experiment="small", predictor="static", pool_trials=None, finger_radius=0.01,
              train_dataset="train")
    path = tmp_path / "models" / "small-static.joblib"
    versions = json.loads(path.with_name(path.name + ".json").read_text())["versions"]
    assert versions["scikit-learn"] == sklearn.__version__ and versions["numpy"] == np.__version__
    foreign = tmp_path / "foreign.joblib"
    joblib.dump(load_model(path), foreign)  # the same model, written by someone else
    with pytest.raises(InputError, match="trust_model=true") as error:
        load_model(foreign)
    assert error.value.field == "model" and "foreign.joblib" in str(error.value)
    assert load_model(foreign, trust=True).n_train_trials_ == 4
    with open(path, "ab") as handle:  # changed after it was written
        handle.write(b"\0")
    with pytest.raises(InputError, match="digest differs"):
        load_model(path)
    with pytest.raises(InputError, match="not the model asked for"):
        load_model(foreign, trust=True, expected=dict)


def test_a_sidecar_anyone_could_write_does_not_make_a_model_file_trusted(tmp_path, tables, monkeypatch):
    inputs = {"push_steps": [tables / "push_steps.parquet"], "trials": [tables / "trials.parquet"]}
    fit_model(tmp_path, inputs, experiment="small", predictor="static", pool_trials=None, finger_radius=0.01,
              train_dataset="train")
    path = tmp_path / "models" / "small-static.joblib"
    sidecar = json.loads(path.with_name(path.name + ".json").read_text())
    forged = tmp_path / "forged.joblib"
    joblib.dump(["any object a pickle may hold"], forged)
    digest = hashlib.sha256(forged.read_bytes()).hexdigest()
    forged.with_name(forged.name + ".json").write_text(json.dumps({**sidecar, "sha256": digest}))
    with pytest.raises(InputError, match="not signed by this Dexter home"):
        load_model(forged)
    load_model(path)  # this home signed it
    monkeypatch.setenv("DEXTER_HOME", str(tmp_path / "another-home"))
    with pytest.raises(InputError, match="not signed by this Dexter home"):
        load_model(path)
    assert oct((tmp_path / "another-home" / "model-key").stat().st_mode & 0o777) == "0o600"


def test_transfer_tests_on_the_other_data_set_and_its_object(tmp_path, tables):
    evaluate(tmp_path, tables, test_dataset="test", train_sizes=(4,))
    errors = read_table(tmp_path / "tables" / "prediction_errors.parquet", "prediction_errors")
    assert set(errors["trial"]) == {100} and set(errors["train_trials"]) == set(errors["pool_trials"]) == {4}


def test_predictors_see_the_planned_finger_path_not_the_measured_one(tmp_path, tables, monkeypatch):
    seen = []

    class Spy(StaticPredictor):
        def predict_trajectory(self, model, T_world_object_0, finger, yaw=None):
            seen.append(np.array(finger))
            return super().predict_trajectory(model, T_world_object_0, finger, yaw)

    monkeypatch.setitem(evaluate_stage.PREDICTORS, "spy", lambda radius, settings: Spy())
    evaluate(tmp_path, tables, predictors=("spy",), train_sizes=(4,), one_step=True, horizon_trials=1)
    steps, trials = pd.read_parquet(tables / "push_steps.parquet"), pd.read_parquet(tables / "trials.parquet")
    pushes = load_trials(steps, trials[trials["dataset"] == "train"])
    planned = [trial.planned_finger for trial in pushes]
    assert not any(np.allclose(trial.finger, path) for trial, path in zip(pushes, planned))  # the arm lags the plan
    whole = [path for path in seen if len(path) == len(planned[0])]
    assert len(whole) == 4 + 2 and all(any(np.array_equal(path, p) for p in planned) for path in whole)  # and h=150
    pieces = [path for path in seen if len(path) < len(planned[0])]  # one-step and h-step restarts
    assert pieces and all(any(np.array_equal(path, p[k:k + len(path)]) for p in planned for k in range(len(p)))
                          for path in pieces[:40])


def test_unknown_data_set_is_named(tmp_path, tables):
    with pytest.raises(InputError, match="'validation'.*has: test, train"):
        evaluate(tmp_path, tables, test_dataset="validation")


def test_trials_table_without_a_needed_column_names_it(tmp_path, tables):
    broken = tmp_path / "broken"
    broken.mkdir()
    pd.read_parquet(tables / "trials.parquet").drop(columns="object").to_parquet(broken / "trials.parquet")
    (broken / "push_steps.parquet").write_bytes((tables / "push_steps.parquet").read_bytes())
    with pytest.raises(InputError) as error:
        evaluate(tmp_path / "out", broken)
    assert "trials.parquet" in str(error.value) and "'object'" in str(error.value)


def test_missing_object_model_of_a_trial_names_the_trial_and_the_model(tables):
    trials = pd.read_parquet(tables / "trials.parquet")
    trials.loc[0, "object"] = "/nowhere/teapot.obj"
    with pytest.raises(InputError) as error:
        load_trials(pd.read_parquet(tables / "push_steps.parquet"), trials, source="trials.parquet")
    assert "trial 0" in str(error.value) and "teapot.obj" in str(error.value) and error.value.field == "object"
