import numpy as np
import pandas as pd
import pytest

from stages.track.replay import blind_seconds, summarise


def test_the_summary_averages_episodes_and_keeps_those_the_static_tracker_never_lost():
    rows = [("static", 0, 0.004, 0.0), ("static", 1, 0.030, 0.4), ("learned", 0, 0.002, 0.0),
            ("learned", 1, 0.010, 0.1)]
    results = pd.DataFrame([{"experiment": "e", "scenario": "accuracy", "motion_model": tracker, "episode": episode,
                             "frames": 301, "E_mean": error, "E_max": 2 * error, "lost_fraction": lost, "fps": 30.0,
                             "visual_fraction": 1.0 - lost, "blind_seconds": 10 * lost}
                            for tracker, episode, error, lost in rows])
    table = summarise(results).set_index("motion_model")
    assert table.loc["learned", "E_mean"] == pytest.approx(0.006)
    assert table.loc["learned", "E_mean_kept"] == pytest.approx(0.002)  # episode 1 was lost by static
    assert table.loc["static", "episodes_kept"] == 1 and table.loc["static", "E_max"] == pytest.approx(0.06)
    assert table.loc["static", "lost_fraction"] == pytest.approx(0.2)
    assert table.loc["static", "visual_fraction"] == pytest.approx(0.8)
    assert table.loc["static", "blind_seconds"] == pytest.approx(4.0)  # the longest of any episode


def test_blind_seconds_run_from_the_last_frame_seen_to_the_next():
    times = np.arange(8) * 100_000_000  # ns: 10 frames a second
    assert blind_seconds(np.array([1, 1, 0, 0, 0, 1, 0, 1], bool), times) == pytest.approx(0.4)
    assert blind_seconds(np.array([1, 1, 1, 1, 1, 1, 0, 0], bool), times) == pytest.approx(0.2)  # to the end
    assert blind_seconds(np.ones(8, bool), times) == 0.0
