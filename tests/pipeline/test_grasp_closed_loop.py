"""The grasp-closed-loop flow on a tiny planner run: calibration, analytic against executed, trials."""

import json

import pandas as pd
import pytest

from pipeline import config as configlib
from pipeline.configs import GraspClosedLoopConfig
from pipeline.engine import run_flow
from schemas.errors import InputError
from stages.common.rerun_log import summarize_rrd
from stages.grasp.closed_loop import POLICIES

TINY = ["calibration_objects=[cylinder]", "objects=[box]", "max_hypotheses=6", "calibration_repeats=2",
        "offsets=[0.0]", "trials=2", "max_attempts=2", "repeated_grasps=2", "repeated_times=2", "icra_folds=2",
        "icra_states=[2]", "icra_mixtures=[1]"]


def test_the_closed_loop_flow_calibrates_judges_and_tries_every_policy_on_the_held_out_object(tmp_path):
    config = configlib.to_dict(configlib.resolve(GraspClosedLoopConfig, overrides=TINY))
    out = run_flow("grasp-closed-loop", config, tmp_path / "run", show_progress=False)
    results = pd.read_parquet(out / "tables" / "closed_loop_results.parquet")
    assert len(results) == len(POLICIES) * 2 and set(results["policy"]) == set(POLICIES)
    assert results["attempts"].between(1, 2).all()
    assert (results["success"] == (results["outcome"] == "success")).all()
    assert not (results["success"] & results["dropped"]).any()
    planned = pd.read_parquet(out / "tables" / "planned_grasps.parquet")
    levels = pd.read_parquet(out / "tables" / "planned_levels.parquet")
    assert levels[["none", "reached", "lifted", "transported", "rotated", "pushed"]].to_numpy().sum() == len(planned)
    assert levels["with_offsets"].sum() == planned["hypothesis"].nunique() == 6
    repeated = pd.read_parquet(out / "tables" / "repeated_levels.parquet")
    assert len(repeated) == 2 and (repeated["executions"] == 2).all()
    summary = pd.read_parquet(out / "tables" / "closed_loop_summary.parquet")
    assert set(summary["object"]) == {"box", "all"}
    assert sorted(p.name for p in (out / "models").glob("*.joblib")) == [
        "stability-adaboost-tactile_joints.joblib", "stability-hmm_lr-tactile_joints.joblib",
        "stability-klr-tactile.joblib"]
    entities = summarize_rrd(out / "rerun" / "closed_loop.rrd").entity_paths
    frames = [p for p in entities if p.startswith("/world/box/hypotheses/") and p.endswith("/approach")]
    assert len(frames) == 6, "every hypothesis drawn as a gripper frame with its approach"
    assert {"/world/box/boxes/0", "/world/box/mesh"} <= entities
    table_iii = pd.read_parquet(out / "tables" / "icra_thresholds.parquet")
    assert len(table_iii) == 2 * 4 and table_iii["chosen"].all()  # one structure tried: chosen everywhere
    report = (out / "report.md").read_text()
    assert "ICRA Table I" in report and "| box | open_loop |" in report and "**ICRA Table III**" in report
    assert json.loads((out / "manifest.json").read_text())["flow"] == "grasp-closed-loop"


def test_tested_objects_must_be_held_out_from_calibration():
    with pytest.raises(InputError, match="field 'objects'.*also a calibration object"):
        configlib.resolve(GraspClosedLoopConfig, overrides=["calibration_objects=[box]", "objects=[box]"]).validate()
    with pytest.raises(InputError, match="field 'policies'.*unknown policy 'guess'"):
        configlib.resolve(GraspClosedLoopConfig, overrides=["policies=[guess]"]).validate()
