"""push-exp1 small: the physics baseline's learning curve, and the learned predictors against the
references, with the h-step table. LWPR beating standing still from 10 pushes is a strict xfail,
to turn into a test when it holds."""

import numpy as np
import pandas as pd
import pytest
from push_experiment_runs import predictors_flag, run_small, summary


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
    return run_small("push-exp1", tmp_path_factory, "trials=[20]", "folds=2", "horizon_trials=1",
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


