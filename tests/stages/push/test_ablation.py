"""The ablation table: variants compared with the full model push by push."""

import numpy as np
import pandas as pd
import pytest

from stages.common.intervals import half_width, paired_difference
from stages.common.parquet_io import read_table, write_table
from stages.push.ablation import VARIANTS, ablation_table, predict_variant, summarise_ablation


def errors(variant: str, values, experiment: str = "exp1") -> pd.DataFrame:
    return pd.DataFrame({"experiment": experiment, "variant": variant, "predictor": VARIANTS[variant][0],
                         "pool_trials": 90, "train_trials": 81, "trial": np.arange(len(values)),
                         "E_av_norm": values, "E_f_norm": values, "finger_penetration": 1.0,
                         "ground_penetration": 2.0})


def test_a_variant_that_is_worse_on_every_push_differs_from_the_full_model_significantly():
    rng = np.random.default_rng(0)
    full = rng.uniform(0.2, 0.6, 30)
    worse = full + 0.1 + rng.uniform(0, 0.05, 30)
    table = ablation_table(pd.concat([errors("full", full), errors("global", worse),
                                      errors("no_floor", full + rng.normal(0, 0.01, 30))])).set_index("variant")
    assert table.loc["full", "vs_full"] == 0 and table.loc["full", "vs_full_p"] == 1
    assert table.loc["global", "vs_full_low"] > 0 and table.loc["global", "vs_full_p"] < 1e-3
    assert table.loc["no_floor", "vs_full_low"] < 0 < table.loc["no_floor", "vs_full_high"]
    assert table.loc["global", "E_av_norm"] == pytest.approx(worse.mean())
    assert table.loc["global", "E_av_norm_ci95"] == pytest.approx(half_width(worse))


def test_variants_judged_on_other_pushes_are_not_compared():
    table = ablation_table(pd.concat([errors("full", [0.3, 0.4]), errors("global", [0.5, 0.6, 0.7])]))
    assert table.set_index("variant")["vs_full"].isna().tolist() == [False, True]


def test_the_interval_of_a_difference_is_the_t_interval_of_the_differences():
    a, b = np.array([1.0, 2.0, 4.0, 3.0]), np.array([0.5, 1.0, 3.0, 3.5])
    paired = paired_difference(a, b)
    assert paired["difference"] == pytest.approx(0.5)
    assert paired["high"] - paired["difference"] == pytest.approx(half_width(a - b))
    assert np.isnan(half_width([1.0])) and half_width([1.0, np.nan, 3.0]) == pytest.approx(half_width([1.0, 3.0]))


def test_an_unknown_variant_is_named(tmp_path):
    with pytest.raises(ValueError, match="unknown variant 'nothing'"):
        predict_variant(tmp_path, {}, variant="nothing", experiment="exp1")


def test_the_stage_labels_each_part_by_its_variant_and_draws_the_figure(tmp_path):
    parts = []
    for variant, values in (("full", [0.3, 0.4, 0.5]), ("no_prior", [0.6, 0.7, 0.9])):
        frame = errors(variant, values).drop(columns="variant").assign(
            fold=0, E_av=0.01, E_f=0.02, violations=0, finger_violations=0, ground_violations=0)
        parts.append(tmp_path / f"errors-{variant}.parquet")
        write_table(frame, parts[-1], "prediction_errors")
    summary = summarise_ablation(tmp_path, {"errors": parts}, variants=["full", "no_prior"])
    assert summary == {"E_av_norm[exp1/full]": 0.4, "E_av_norm[exp1/no_prior]": 0.7333}
    table = read_table(tmp_path / "tables" / "push_ablation.parquet", "push_ablation").set_index("variant")
    assert table.loc["no_prior", "vs_full"] == pytest.approx(1 / 3)
    assert (tmp_path / "figures" / "ablation.png").is_file()
    with pytest.raises(ValueError, match="2 error parts for 1 variants"):
        summarise_ablation(tmp_path, {"errors": parts}, variants=["full"])
