"""The bootstrap learner sees only tracks, and its table pairs every model with static."""

import numpy as np
import pandas as pd
import pytest

from schemas.errors import InputError
from stages.common import se3
from stages.push.objects import load_object
from stages.push.trials import PushTrial
from stages.track.bootstrap import bootstrap_table, smooth_poses, tracked_trials
from stages.track.tracking import Track


class Episode:
    def __init__(self, trial, step_frames):
        self.trial, self.step_frames = trial, step_frames


def test_the_learner_gets_the_tracked_poses_in_place_of_the_observed_and_the_true_ones():
    steps, frames = 4, 8
    truth = se3.from_euler6(np.column_stack([np.zeros((steps, 5)), np.linspace(0, 0.03, steps)]))
    trial = PushTrial(7, load_object("box"), truth + 0.0, np.zeros((steps, 3)), truth)
    tracked = se3.from_euler6(np.column_stack([np.zeros((frames, 3)), np.full(frames, 0.01), np.zeros((frames, 2))]))
    track = Track(tracked, np.ones(frames), np.ones(frames, bool), [], 1.0)
    (learned,) = tracked_trials([(Episode(7, np.array([0, 2, 4, 6])), track)], [trial])
    np.testing.assert_array_equal(learned.T_world_object, tracked[[0, 2, 4, 6]])
    np.testing.assert_array_equal(learned.T_world_object_true, tracked[[0, 2, 4, 6]])
    with pytest.raises(InputError, match="3 recorded steps in the recording, 4 in push_steps"):
        tracked_trials([(Episode(7, np.array([0, 2, 4])), track)], [trial])
    with pytest.raises(InputError, match="episode 8 has no row"):
        tracked_trials([(Episode(8, np.array([0, 2, 4, 6])), track)], [trial])


def test_the_table_pairs_each_model_with_static_on_the_same_episodes():
    rows = [{"round": r, "scenario": "accuracy", "motion_model": m, "episode": e, "E_mean": value, "lost_fraction": 0.0}
            for r, m, offset in ((0, "static", 0.0), (1, "bootstrapped", -0.002), (0, "ground_truth", -0.004))
            for e, value in zip(range(5), 0.01 + offset + 0.001 * np.arange(5))]
    table = bootstrap_table(pd.DataFrame(rows), {"r1": 0.5, "ground_truth": 0.4}).set_index("motion_model")
    assert table.loc["bootstrapped", "vs_static"] == pytest.approx(-0.002)
    assert table.loc["ground_truth", "vs_static"] == pytest.approx(-0.004)
    assert table.loc["bootstrapped", "predictor_E_av_norm"] == 0.5
    assert table.loc["ground_truth", "predictor_E_av_norm"] == 0.4
    assert np.isnan(table.loc["static", "predictor_E_av_norm"]) and np.isnan(table.loc["static", "vs_static"])


def test_smoothing_takes_the_jitter_out_of_a_track_and_keeps_its_motion():
    steps = 61
    rng = np.random.default_rng(0)
    truth = se3.from_euler6(np.column_stack([np.zeros((steps, 2)), np.linspace(0, 0.5, steps),
                                             np.linspace(0, 0.1, steps), np.zeros((steps, 2))]))
    jitter = se3.from_euler6(rng.normal(size=(steps, 6)) * [0.005, 0.005, 0.01, 0.002, 0.002, 0.002])
    tracked = truth @ jitter
    smoothed = smooth_poses(tracked, 15)
    error = lambda T: np.linalg.norm(T[:, :3, 3] - truth[:, :3, 3], axis=1).mean()
    assert error(smoothed) < 0.5 * error(tracked)
    assert se3.rotation_angle(se3.relative(smoothed, truth)).mean() < 0.5 * se3.rotation_angle(jitter).mean()
    np.testing.assert_array_equal(smooth_poses(tracked, 2), tracked)  # too short a window: as tracked
