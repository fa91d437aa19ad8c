"""h-step errors restarted from the true pose, on a hand-made push whose answers are known."""

import numpy as np
import pandas as pd
import pytest

from stages.common import se3
from stages.push.baselines import StaticPredictor
from stages.push.horizons import horizon_errors, horizon_table
from stages.push.objects import load_object
from stages.push.predictor import PushPredictor
from stages.push.trials import PushTrial

BOX = load_object("box")
POINTS = np.random.default_rng(0).uniform(-0.05, 0.05, size=(50, 3))


class Slides(PushPredictor):
    """Moves the object `speed` metres along x every step, whatever the finger does."""

    def __init__(self, speed=0.001):
        self.speed = speed

    def predict_step(self, model, T_world_object, finger, finger_next, yaw):
        return se3.from_euler6(np.array([0.0, 0.0, 0.0, self.speed, 0.0, 0.0])) @ T_world_object


def sliding_push(steps=151, speed=0.001):
    truth = np.stack([se3.from_euler6(np.array([0.0, 0.0, 0.0, speed * k, 0.0, 0.05])) for k in range(steps)])
    finger = np.column_stack([np.linspace(-0.2, 0.0, steps), np.zeros(steps), np.full(steps, 0.05)])
    return PushTrial(0, BOX, truth, finger, truth)


def by_horizon(rows):
    return {row["horizon"]: row for row in rows}


def test_restarts_per_horizon_fit_inside_the_push():
    rows = by_horizon(horizon_errors(StaticPredictor(), sliding_push(), POINTS))
    # Restarts every 15 steps of a 151-step push: 0, 15, ..., 135; h = 50 only from 0 to 90; h = 150 from 0.
    assert {h: row["starts"] for h, row in rows.items()} == {1: 10, 5: 10, 15: 10, 50: 7, 150: 1}


def test_standing_still_scores_one_the_right_model_zero_and_twice_the_speed_one():
    trial = sliding_push()
    parts = []
    for name, predictor in (("static", StaticPredictor()), ("right", Slides(0.001)), ("double", Slides(0.002))):
        parts += [{"predictor": name, **row} for row in horizon_errors(predictor, trial, POINTS)]
    table = horizon_table(pd.DataFrame(parts), ["predictor"]).set_index(["predictor", "horizon"])
    assert np.allclose(table.loc["static", "E_norm"], 1.0)
    assert np.allclose(table.loc["right", "E"], 0.0, atol=1e-12)
    assert np.allclose(table.loc["double", "E_norm"], 1.0)
    assert table.loc[("double", 50), "E"] == pytest.approx(0.05)  # 1 mm a step too far, for 50 steps
