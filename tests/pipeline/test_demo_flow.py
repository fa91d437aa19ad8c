"""The demo flow end to end: outputs, caching across runs, re-processing, independent readers.

The dask runner is compared with the local one on a tiny push experiment (test_push_experiments).
"""

import json
import subprocess
from pathlib import Path

import pandas as pd
import pytest
from mcap.reader import make_reader

from pipeline import config as configlib
from pipeline.configs import DemoConfig
from pipeline.engine import run_flow
from pipeline.flows.demo import FIRST_ID, TRACK_ID
from schemas.channels import GRASP_TOPICS, PUSH_REQUIRED_TOPICS, TOUCH_TOPICS
from stages.common.rerun_log import rerun_executable, verify_rrd

# The self-extending learner's step is the `push-self-extend` flow's, tested there at a tiny size.
# The filmed push keeps the demo's 320x240: at 160x120 both image trackers lose this push's box.
# The h-step table (five pushes' predictions per push measured) is tested with the push experiments.
SMALL = ["trials=4", "batch_size=2", "n_points=50", "closed_loop.max_hypotheses=3", "closed_loop.trials=2",
         "closed_loop.max_attempts=2", "self_extend=false", "horizon_trials=0"]
GRASP_STAGES = {"simulate-grasps[cylinder/side/0]", "extract-grasps", "evaluate-grasps[known/adaboost/tactile+joints]",
                "evaluate-grasps[known/klr/tactile+pose]", "grasp-summary", "label-ceiling", "simulate-planned[box]",
                "calibrate[adaboost/tactile+joints]", "closed-loop[box]", "closed-loop-summary"}
REAL = DemoConfig().real.folder().is_dir()  # the shared data sets beside the project
if REAL:
    GRASP_STAGES |= {"import-bts3", "extract-touch", "evaluate-touch[stratified/both/svm/electrodes]",
                     "evaluate-touch[objects/both/svm/electrodes]", "touch-summary", "published"}
PREDICTORS = DemoConfig().predictors


def demo_config(*overrides):
    return configlib.to_dict(configlib.resolve(DemoConfig, overrides=[*SMALL, *overrides]))


def manifest(run_dir: Path) -> dict:
    return json.loads((run_dir / "manifest.json").read_text())


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    """The demo run into a cache of its own: another test on this worker may have cached a shared stage."""
    folder = tmp_path_factory.mktemp("demo")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("DEXTER_HOME", str(folder / "home"))
        run_flow("demo", demo_config(), folder / "run", show_progress=False)
        yield folder / "run"


def test_run_folder_has_every_part(first_run):
    for part in ("manifest.json", "report.md", "episodes/batch-0000.mcap", "episodes/batch-0001.mcap",
                 "tables/push_steps.parquet", "tables/trials.parquet", "tables/push_results.parquet", "tables/push_summary.parquet",
                 "tables/prediction_errors.parquet", "figures/errors.png", "rerun/extract.rrd",
                 "rerun/evaluate-multi_expert.rrd", "rerun/evaluate-static.rrd", "episodes/track-batch-0002.mcap",
                 "tables/track_summary.parquet", "tables/track_poses.parquet", "rerun/track-demo.rrd",
                 "episodes/grasps-cylinder-side-00.mcap", "tables/grasps.parquet", "tables/grasp_sequences.parquet",
                 "rerun/grasps.rrd", "tables/grasp_summary.parquet", "rerun/grasp_results.rrd"):
        assert (first_run / part).is_file(), part
    assert {path.name for path in (first_run / "models").glob("*.joblib")} == {
        f"demo-{name}.joblib" for name in ("multi_expert", "regression", "physics", "static", "constant_velocity")} | {
        "stability-adaboost-tactile_joints.joblib"}
    assert all(path.with_name(path.name + ".json").is_file() for path in (first_run / "models").glob("*.joblib"))
    steps = pd.read_parquet(first_run / "tables" / "push_steps.parquet")
    assert sorted(steps["trial"].unique()) == [FIRST_ID + k for k in range(4)] + [TRACK_ID]  # and the filmed push, tracked
    assert steps.groupby("trial").size().tolist() == [151] * 5
    tracked = pd.read_parquet(first_run / "tables" / "track_summary.parquet").set_index("motion_model")
    assert list(tracked.index) == ["static", "learned", "pure_prediction"]
    assert tracked.loc["learned", "E_mean"] < 0.5 * tracked.loc["pure_prediction", "E_mean"]  # the image corrects
    results = pd.read_parquet(first_run / "tables" / "push_summary.parquet")
    assert set(results["predictor"]) == {"multi_expert", "regression", "physics", "static", "constant_velocity"}
    assert len(pd.read_parquet(first_run / "tables" / "push_results.parquet")) == 5 * 2  # predictors x folds
    # Every push moves the box, so predicting no motion is off by about the whole range.
    static = results.set_index("predictor").loc["static"]
    assert 0.8 < static["E_av_norm"] < 1.2
    assert "| static |" in (first_run / "report.md").read_text()
    grasps = pd.read_parquet(first_run / "tables" / "grasps.parquet")
    report = (first_run / "report.md").read_text()
    assert len(grasps) == 8 and grasps["stable"].sum() == 4 and "| cylinder | side |" in report
    judged = pd.read_parquet(first_run / "tables" / "grasp_results.parquet")
    assert set(zip(judged["classifier"], judged["features"])) == {("adaboost", "tactile+joints"), ("klr", "tactile+pose")}
    assert len(judged) == 2 * 2 and "| known | cylinder | own |" in report  # classifiers x folds
    planned = pd.read_parquet(first_run / "tables" / "planned_grasps.parquet")
    assert set(planned["object"]) == {"box"} and planned["hypothesis"].nunique() == 3
    closed = pd.read_parquet(first_run / "tables" / "closed_loop_results.parquet")
    assert sorted(closed["policy"]) == ["assess_oneshot"] * 2 + ["open_loop"] * 2 and closed["attempts"].le(2).all()
    assert "| box | open_loop |" in report
    if REAL:
        real = pd.read_parquet(first_run / "tables" / "touch_summary.parquet").set_index("protocol")
        assert real.loc["stratified", "rate"] > 0.8 and "| stratified | both | svm |" in report


def test_second_run_is_all_cache_hits_and_cheap(first_run, tmp_path):
    again = tmp_path / "again"
    run_flow("demo", demo_config(), again, show_progress=False)
    first, second = manifest(first_run), manifest(again)
    assert first["timings"]["cache_hits"] == 0
    assert all(stage["cache_hit"] for stage in second["stages"].values())
    assert second["timings"]["stage_seconds"] < 0.1 * first["timings"]["stage_seconds"]
    for table in ("push_steps", "prediction_errors"):
        assert (again / "tables" / f"{table}.parquet").read_bytes() == \
               (first_run / "tables" / f"{table}.parquet").read_bytes()


def test_a_changed_value_recomputes_its_stage_and_downstream_only(first_run, tmp_path):
    changed = tmp_path / "changed"
    run_flow("demo", demo_config("n_points=60"), changed, show_progress=False)
    hits = {name: stage["cache_hit"] for name, stage in manifest(changed)["stages"].items()}
    recomputed = sorted(name for name, hit in hits.items() if not hit)
    assert recomputed == ["evaluate"] + sorted(f"predict[{name}@4]" for name in PREDICTORS)
    assert {name for name, hit in hits.items() if hit} == \
           {"simulate[0]", "simulate[1]", "simulate[track:2]", "extract", "track[demo]", "track-summary"} | \
           {f"model[{name}]" for name in PREDICTORS} | GRASP_STAGES


def test_a_changed_push_world_recomputes_everything_but_the_grasps(first_run, tmp_path):
    changed = tmp_path / "world"
    run_flow("demo", demo_config("world.ground_friction=0.5"), changed, show_progress=False)
    hits = {name: stage["cache_hit"] for name, stage in manifest(changed)["stages"].items()}
    assert {name for name, hit in hits.items() if hit} == GRASP_STAGES


def test_reprocessing_from_recordings_skips_simulation(first_run, tmp_path):
    again = tmp_path / "from"
    run_flow("demo", demo_config(), again, from_dir=first_run, show_progress=False)
    stages = manifest(again)["stages"]
    assert not any(name.startswith("simulate") for name in stages) and "evaluate" in stages
    # Same recordings by content, so extraction is a cache hit even from another folder.
    assert stages["extract"]["cache_hit"] and stages["extract-grasps"]["cache_hit"]


def test_every_rrd_verifies(first_run):
    files = sorted((first_run / "rerun").glob("*.rrd"))
    assert files
    for path in files:
        verify_rrd(path)


def test_every_mcap_passes_rerun_check_and_the_plain_reader(first_run):
    rerun = str(rerun_executable())
    subprocess.run([rerun, "analytics", "disable"], capture_output=True)
    for path in sorted((first_run / "episodes").glob("*.mcap")):
        required = (GRASP_TOPICS if path.name.startswith(("grasps-", "planned-")) else
                    TOUCH_TOPICS if path.name.startswith("touch-") else PUSH_REQUIRED_TOPICS)
        check = subprocess.run([rerun, "mcap", "check", str(path)], capture_output=True, text=True)
        assert check.returncode == 0, check.stdout + check.stderr
        with open(path, "rb") as handle:
            reader = make_reader(handle)
            summary = reader.get_summary()
            topics = {channel.topic: summary.schemas[channel.schema_id] for channel in summary.channels.values()}
            assert required <= set(topics)
            assert all(schema.name and schema.data for schema in topics.values())
            seen = {channel.topic for _, channel, _ in reader.iter_messages()}
        assert required <= seen
