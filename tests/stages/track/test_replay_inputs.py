from dataclasses import asdict

import numpy as np
import pytest

from schemas.errors import InputError
from stages.common import se3
from stages.push.camera import CameraParams
from stages.push.experts import ExpertPredictor
from stages.push.noise import NoiseParams
from stages.push.objects import load_object
from stages.push.simulate import simulate_batch
from stages.push.trials import PushTrial
from stages.push.world import WorldParams
from stages.track.appearance import appearance_of
from stages.track.episodes import camera_episodes
from stages.track.motion_models import LearnedMotion, motion_model
from stages.track.tracking import step_errors, track_episode

SMALL_CAMERA = CameraParams(enabled=True, width=160, height=120, focal_px=130.0)


def record(out, camera):
    simulate_batch(out, {}, batch=0, trials=[0], object="box", family="random", seed=0,
                   world=asdict(WorldParams()), noise=asdict(NoiseParams()),
                   camera=asdict(camera) if camera else None)
    return out / "episodes" / "batch-0000.mcap"


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    (found,) = camera_episodes(record(tmp_path_factory.mktemp("camera"), SMALL_CAMERA))
    return found


def test_an_episode_has_every_frame_and_its_steps(episode):
    assert len(episode.frame_times_ns) == 301 and len(episode.step_frames) == 151
    assert episode.frames_per_step == 2
    np.testing.assert_array_equal(episode.step_frames, np.arange(0, 301, 2))
    midway = 0.5 * (episode.finger[10] + episode.finger[12])
    np.testing.assert_allclose(episode.finger[11], midway, atol=1e-12)  # between steps: interpolated
    assert episode.camera.width == 160 and episode.camera.K[0, 2] == pytest.approx(79.5)
    assert sum(1 for _ in episode.images()) == 301


def test_a_recording_without_camera_is_a_one_line_error_naming_the_channel(tmp_path):
    path = record(tmp_path, None)
    with pytest.raises(InputError, match="/camera/calibration") as error:
        camera_episodes(path)
    assert str(path) in str(error.value) and "\n" not in str(error.value)


def trial_of(episode) -> PushTrial:
    steps = episode.step_frames
    return PushTrial(episode.trial, load_object("box"), episode.T_world_object_observed, episode.finger[steps],
                     episode.T_world_object_true)


def test_learned_motion_spreads_a_predicted_step_over_its_frames(episode):
    trial = trial_of(episode)
    predictor, twin = (ExpertPredictor(experts=("global",)).fit([trial]) for _ in range(2))
    moves = LearnedMotion(predictor, trial.model, episode.finger, frames_per_step=2)
    T = episode.T_world_object_observed[40]
    frame = 2 * 40 + 1  # the first frame of step 40
    step = se3.relative(T, twin.predict_step(trial.model, T, episode.finger[80], episode.finger[82], moves.yaw))
    half = moves.motion(T, None, frame, np.random.default_rng(0))
    np.testing.assert_allclose(half @ half, step, atol=1e-9)
    np.testing.assert_array_equal(moves.motion(T @ half, None, frame + 1, None), half)  # the step's second frame
    sampled = LearnedMotion(predictor, trial.model, episode.finger, 2, sampling=True).motion(
        T, np.repeat(T[None], 50, axis=0), frame, np.random.default_rng(0))
    assert sampled.shape == (50, 4, 4)
    assert np.ptp(sampled[:, :3, 3], axis=0).max() > 1e-5  # draws, not one motion


def test_sampled_steps_gather_around_the_predicted_one(episode):
    trial = trial_of(episode)
    predictor = ExpertPredictor().fit([trial])
    T, finger, after = trial.T_world_object[30], trial.finger[30], trial.finger[31]
    mode = predictor.predict_step(trial.model, T, finger, after, 0.0)
    draws = predictor.sample_steps(trial.model, np.repeat(T[None], 200, axis=0), finger, after, 0.0, rng=1)
    spread = np.linalg.norm(draws[:, :3, 3] - draws[:, :3, 3].mean(axis=0), axis=1).mean()
    assert np.linalg.norm(draws[:, :3, 3].mean(axis=0) - mode[:3, 3]) < 2 * spread + 1e-4


def test_motion_models_by_name(episode):
    model = load_object("box")
    assert np.array_equal(motion_model("static", None, model, episode.finger, 2).motion(np.eye(4), None, 1, None),
                          np.eye(4))
    with pytest.raises(ValueError, match="needs a fitted predictor"):
        motion_model("learned", None, model, episode.finger, 2)
    with pytest.raises(ValueError, match="unknown motion model"):
        motion_model("kalman", None, model, episode.finger, 2)


def test_trackers_replay_an_episode(episode):
    model = load_object("box")
    appearance = appearance_of(model)
    predictor = ExpertPredictor(experts=("global",)).fit([trial_of(episode)])
    for tracker in ("static", "pure_prediction"):
        track = track_episode(episode, model, appearance, tracker, predictor)
        assert track.poses.shape == (301, 4, 4)
        errors = step_errors(episode, track, appearance.surface_points)
        assert errors.shape == (151,) and np.all(np.isfinite(errors))
    assert track_episode(episode, model, appearance, "static", None).visual[1:].any()
