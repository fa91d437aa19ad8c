import pandas as pd
import pytest

from stages.track.replay import summarise


def test_the_summary_averages_episodes_and_keeps_those_the_static_tracker_never_lost():
    rows = [("static", 0, 0.004, 0.0), ("static", 1, 0.030, 0.4), ("learned", 0, 0.002, 0.0),
            ("learned", 1, 0.010, 0.1)]
    results = pd.DataFrame([{"experiment": "e", "scenario": "accuracy", "motion_model": tracker, "episode": episode,
                             "frames": 301, "E_mean": error, "E_max": 2 * error, "lost_fraction": lost, "fps": 30.0}
                            for tracker, episode, error, lost in rows])
    table = summarise(results).set_index("motion_model")
    assert table.loc["learned", "E_mean"] == pytest.approx(0.006)
    assert table.loc["learned", "E_mean_kept"] == pytest.approx(0.002)  # episode 1 was lost by static
    assert table.loc["static", "episodes_kept"] == 1 and table.loc["static", "E_max"] == pytest.approx(0.06)
    assert table.loc["static", "lost_fraction"] == pytest.approx(0.2)
