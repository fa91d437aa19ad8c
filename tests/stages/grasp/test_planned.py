import pandas as pd
import pytest

from schemas.errors import InputError
from stages.grasp.extract import extract_grasps
from stages.grasp.planned import simulate_planned

SMALL = dict(object="cylinder", seed=0, preshape="parallel", offsets=[0.0], max_boxes=4, max_hypotheses=2,
             uncertainty={}, thresholds={}, world={}, tactile={}, shake={}, setup={})


def test_each_execution_sits_beside_its_hypothesis_and_its_recording_extracts_to_the_same_level(tmp_path):
    summary = simulate_planned(tmp_path, {}, repeats=2, **SMALL)
    table = pd.read_parquet(tmp_path / "parts" / "planned_grasps-cylinder.parquet")
    assert len(table) == 4 and summary["executions"] == 4 and table["hypothesis"].nunique() == 2
    assert list(table["repeat"]) == [0, 1, 0, 1]
    assert table.groupby("hypothesis")["analytic_level"].nunique().eq(1).all()  # one analytic verdict each
    extract_grasps(tmp_path, {"episodes": [tmp_path / "episodes" / "planned-cylinder.mcap"]}, rerun_grasps=0)
    grasps = pd.read_parquet(tmp_path / "tables" / "grasps.parquet").set_index("grasp")
    recorded = table[table["grasp"] != ""].set_index("grasp")
    assert len(grasps) == summary["recorded"] == len(recorded)
    assert (grasps.loc[recorded.index, "level"] == recorded["level"]).all()
    assert (grasps["strategy"] == "planner").all()


def test_the_same_seed_gives_the_same_executions_and_no_repeat_is_an_error(tmp_path):
    first = simulate_planned(tmp_path / "a", {}, repeats=1, **{**SMALL, "max_hypotheses": 1})
    again = simulate_planned(tmp_path / "b", {}, repeats=1, **{**SMALL, "max_hypotheses": 1})
    assert first == again
    a, b = (pd.read_parquet(tmp_path / run / "parts" / "planned_grasps-cylinder.parquet") for run in "ab")
    pd.testing.assert_frame_equal(a, b)
    with pytest.raises(InputError, match="field 'repeats'"):
        simulate_planned(tmp_path / "c", {}, repeats=0, **SMALL)
