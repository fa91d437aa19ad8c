import numpy as np
import pytest

from schemas.errors import InputError
from pipeline.grasp_report import icra_table_iii
from stages.grasp.icra_thresholds import margin_rate, threshold_table
from synthetic_grasps import synthetic


def test_a_grasp_inside_the_margin_is_recognised_as_neither_class():
    stable = np.array([True, True, False, False])
    ratios = np.array([3.0, 0.5, -0.5, -3.0])
    assert margin_rate(stable, ratios, 0.0) == 1.0
    assert margin_rate(stable, ratios, 1.0) == 0.5  # the two near the middle fall inside the margin
    assert margin_rate(stable, -ratios, 0.0) == 0.0


def test_table_iii_has_each_threshold_per_protocol_its_best_structure_and_falls_with_the_margin():
    data = synthetic(n=40)
    table = threshold_table(data, "tactile", folds=2, seed=0, states=[2], mixtures=[1, 2])
    assert len(table) == 2 * 4 * 2
    chosen = table[table["chosen"]]
    assert sorted(zip(chosen["protocol"], chosen["threshold"])) == [
        (p, t) for p in ("cross_validation", "no_cross_validation") for t in ("th0", "th1", "th2", "th3")]
    for _, rows in table.groupby(["protocol", "n_states", "n_mix"]):
        rates = rows.set_index("threshold")["rate"]
        assert rates["th0"] >= rates["th1"] >= rates["th2"] >= rates["th3"]  # a wider margin recognises fewer
    assert chosen["rate"].max() > 0.5
    text = icra_table_iii(table)
    assert "87.2" in text and "(6, 3; 3, 5)" in text  # the paper's th1 with cross-validation, beside ours
    assert f"{100 * chosen.set_index(['protocol', 'threshold']).loc[('cross_validation', 'th1'), 'rate']:.1f}" in text


def test_too_few_grasps_of_a_class_for_the_folds_is_a_one_line_error():
    with pytest.raises(InputError, match="field 'icra_folds'.*needs at least 30 grasps of each class"):
        threshold_table(synthetic(n=40), "tactile", folds=30, states=[2], mixtures=[1])
