"""The tracker flows end to end at a small size: replay with `track --from`, and `track-exp`'s scenarios."""

import pandas as pd
import pytest

from pipeline import config as configlib
from pipeline.cli import main
from pipeline.engine import run_flow
from pipeline.flows import FLOWS
from stages.track.particle_filter import FilterParams

SMALL_CAMERA = ["camera.width=160", "camera.height=120", "camera.focal_px=131"]
FEW_PARTICLES = "filter.particles=20"  # the paper's 100 are for accuracy; 20 still see the object


def run_small(flow, out, *overrides, from_dir=None):
    config = configlib.to_dict(configlib.resolve(FLOWS[flow].config, overrides=list(overrides)))
    return run_flow(flow, config, out, from_dir=from_dir, show_progress=False)


@pytest.fixture(scope="module")
def filmed(tmp_path_factory):
    """A push-sim run of two filmed box pushes."""
    return run_small("push-sim", tmp_path_factory.mktemp("filmed") / "run", "trials=2", "batch_size=2",
                     "camera.enabled=true", *SMALL_CAMERA)


def test_track_replays_recorded_episodes_through_every_tracker(filmed, tmp_path):
    run = run_small("track", tmp_path / "run", "train_trials=6", "rerun_episodes=1", FEW_PARTICLES, from_dir=filmed)
    results = pd.read_parquet(run / "tables" / "track_results.parquet")
    assert set(results["motion_model"]) == {"static", "learned", "learned_sampling", "pure_prediction"}
    assert set(results["scenario"]) == {"replay"} and results["episode"].nunique() == 2
    poses = pd.read_parquet(run / "tables" / "track_poses.parquet")
    assert len(poses) == 2 * 4 * 301  # every frame of both episodes, per tracker
    assert poses["error"].notna().sum() == 2 * 4 * 151  # errors where the truth was recorded
    summary = pd.read_parquet(run / "tables" / "track_summary.parquet").set_index("motion_model")
    # the filters see the object: far closer than the open-loop model alone
    assert summary.loc["static", "E_mean"] < summary.loc["pure_prediction", "E_mean"]
    assert (run / "rerun" / "track-replay.rrd").is_file() and (run / "figures" / "track_accuracy.png").is_file()
    assert "track_summary" not in (run / "report.md").read_text()  # the placeholder was filled
    assert "| replay | static |" in (run / "report.md").read_text()


def test_track_exp_records_and_tracks_its_five_scenarios(tmp_path):
    # Half the frames: what is checked is that every scenario is recorded and tracked.
    run = run_small("track-exp", tmp_path / "run", "pushes=1", "hard_pushes=1", "train_trials=6",
                    "blur_subframes=2", "rerun_episodes=0", 'trackers=["static", "learned"]', FEW_PARTICLES,
                    *SMALL_CAMERA, "camera.fps=15")
    summary = pd.read_parquet(run / "tables" / "track_summary.parquet")
    assert set(summary["scenario"]) == {"accuracy", "occlusion", "occlusion_full", "blur", "occlusion_blur"}
    assert set(summary["motion_model"]) == {"static", "learned"}
    # Hidden whole from 3 s to 4.5 s: every tracker sets the image aside, and takes it up again after.
    hidden = summary[summary["scenario"] == "occlusion_full"]
    assert (hidden["visual_fraction"] < 0.9).all() and (hidden["blind_seconds"] >= 1.5).all(), hidden
    poses = pd.read_parquet(run / "tables" / "track_poses.parquet")
    poses = poses[poses["scenario"] == "occlusion_full"]
    during = poses[poses["time"].between(3.2, 4.4)]
    assert not during["visual"].any() and (during["confidence"] <= FilterParams().confidence_threshold).all()
    assert poses[poses["time"] > 5.0]["visual"].mean() > 0.9
    trials = pd.read_parquet(run / "tables" / "trials.parquet")
    assert set(trials["object"]) == {"box", "tall_box"}  # the models' training pushes, per object
    assert sorted((run / "models").glob("*.joblib")) == [run / "models" / "track_box-multi_expert.joblib",
                                                          run / "models" / "track_tall_box-multi_expert.joblib"]


def test_track_exp_runs_the_scenarios_asked_for(tmp_path):
    run = run_small("track-exp", tmp_path / "run", "scenarios=[occlusion_full]", "hard_pushes=1", "rerun_episodes=0",
                    "trackers=[static]", FEW_PARTICLES, *SMALL_CAMERA, "camera.fps=15")
    results = pd.read_parquet(run / "tables" / "track_results.parquet")
    assert set(results["scenario"]) == {"occlusion_full"} and set(results["motion_model"]) == {"static"}


def test_tracking_a_run_without_camera_names_the_missing_channel(tmp_path, capsys):
    plain = run_small("push-sim", tmp_path / "plain", "trials=1", "batch_size=1")
    status = main(["run", "track", "--from", str(plain)])
    err = capsys.readouterr().err.strip()
    assert status == 2 and len(err.splitlines()) == 1
    assert "/camera/calibration" in err and "batch-0000.mcap" in err


def test_track_bootstrap_learns_from_its_own_tracks_round_after_round(tmp_path):
    run = run_small("track-bootstrap", tmp_path / "run", "film_pushes=3", "pushes=2", 'scenarios=["accuracy"]',
                    "rounds=2", FEW_PARTICLES, *SMALL_CAMERA, "camera.fps=15")
    results = pd.read_parquet(run / "tables" / "bootstrap_results.parquet")
    keys = set(zip(results["round"], results["scenario"], results["motion_model"]))
    assert keys == {(0, "accuracy", "static"), (0, "film", "static"), (0, "accuracy", "ground_truth"),
                    (1, "accuracy", "bootstrapped"), (1, "film", "bootstrapped"),
                    (2, "accuracy", "bootstrapped"), (2, "film", "bootstrapped")}
    learned = results[results["motion_model"] != "static"]
    assert learned["predictor_E_av_norm"].between(0, 10).all() and learned["vs_static"].notna().all()
    # each round learned from different tracks, so its model predicts differently
    per_round = results[results["motion_model"] == "bootstrapped"].drop_duplicates("round")["predictor_E_av_norm"]
    assert per_round.nunique() == 2
    assert sorted(p.name for p in (run / "models").glob("*.joblib")) == [
        "bootstrap-ground_truth.joblib", "bootstrap-r1.joblib", "bootstrap-r2.joblib"]
    assert (run / "figures" / "bootstrap.png").is_file() and (run / "rerun" / "bootstrap.rrd").is_file()
    assert "| 1 | accuracy | bootstrapped |" in (run / "report.md").read_text()
