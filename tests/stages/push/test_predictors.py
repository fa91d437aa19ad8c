"""Push predictors on small simulated data sets: what each must do, and what the paper's argument needs."""

from dataclasses import asdict

import numpy as np
import pandas as pd
import pytest

from stages.common import metrics, se3
from stages.push.baselines import ConstantVelocityPredictor, StaticPredictor
from stages.push.experts import MOTION_BANDWIDTH, SHAPE_HEADINGS, ExpertPredictor, training_samples, turned_about
from stages.push.extract import extract_push
from stages.push.noise import NoiseParams
from stages.push import frames, physics
from stages.push.physics import PhysicsPredictor
from stages.push.frames import contact_frames
from stages.push.gaussian_process import GaussianProcessPredictor
from stages.push.regression import RegressionPredictor
from stages.push.simulate import simulate_batch
from stages.push.trials import load_trials
from stages.push.world import WorldParams

POOR_START = 0.05  # a factor of the start outcome bandwidths that leaves them far too narrow
NOMINAL = WorldParams(ground_friction=0.45, ground_friction_variation=0.0, com_offset=(0.0, 0.0, 0.0))


def pushes(folder, object, trials, world=NOMINAL, family="random"):
    simulate_batch(folder, {}, batch=0, trials=list(trials), object=object, family=family, seed=3,
                   world=asdict(world), noise=asdict(NoiseParams()))
    extract_push(folder, {"episodes": [folder / "episodes" / "batch-0000.mcap"]})
    return load_trials(pd.read_parquet(folder / "tables" / "push_steps.parquet"),
                       pd.read_parquet(folder / "tables" / "trials.parquet"))


@pytest.fixture(scope="module")
def boxes(tmp_path_factory):
    return pushes(tmp_path_factory.mktemp("boxes"), "box", range(16))


def error(trial, predicted):
    return metrics.trajectory_errors(predicted, trial.T_world_object_true,
                                     trial.model.sample_points(100, np.random.default_rng(0)))


def test_static_and_constant_velocity_by_their_definitions(boxes):
    trial = boxes[0]
    static = StaticPredictor().fit(boxes).predict_trajectory(trial.model, trial.T_world_object[0], trial.finger)
    assert np.allclose(static, trial.T_world_object[0])
    moving = ConstantVelocityPredictor().fit(boxes).predict_trajectory(trial.model, trial.T_world_object[0],
                                                                        trial.finger)
    travel = np.linalg.norm(moving[-1, :2, 3] - moving[0, :2, 3])
    finger_travel = np.linalg.norm(trial.finger[-1, :2] - trial.finger[0, :2])
    assert 0.0 < travel < finger_travel  # it moves only once the finger has reached the box
    assert np.allclose(moving[:, 2, 3], moving[0, 2, 3])  # along the table, never up or down


def test_physics_baseline_tuned_on_its_own_nominal_world_replays_it(boxes):
    predictor = PhysicsPredictor(ground_friction=(0.3, 0.45), finger_friction=(0.3,), com_shift=(0.0,),
                                 tuning_trials=6).fit(boxes[:6])
    assert predictor.ground_friction_ == 0.45 and predictor.com_offset_ == (0.0, 0.0, 0.0)
    assert len(predictor.tuning_scores_) == 2
    trial = boxes[7]
    replay = predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.planned_finger)
    # Only the tracker noise of the start pose and the world's spinning friction separate it from the truth.
    assert error(trial, replay)["E_av"] < 0.01


HIDDEN = WorldParams(ground_friction=0.52, ground_friction_variation=0.23, finger_friction=0.27,
                     spinning_friction=0.0037, rolling_friction=0.0011, restitution=0.21, mass_scale=1.37,
                     com_offset=(0.013, -0.011, 0.002))


def test_physics_baseline_receives_no_hidden_world_parameter(tmp_path, monkeypatch):
    trials = pushes(tmp_path, "box", range(3), world=HIDDEN)
    built, world = [], physics.PushWorld
    monkeypatch.setattr(physics, "PushWorld", lambda model, params, *a, **k: built.append(params) or
                        world(model, params, *a, **k))
    predictor = PhysicsPredictor(ground_friction=(0.45,), finger_friction=(0.3,), com_shift=(0.0, 0.01),
                                 tuning_trials=2).fit(trials[:2])
    predictor.predict_trajectory(trials[2].model, trials[2].T_world_object[0], trials[2].planned_finger)
    assert len(built) == 2 * 3 + 1  # the friction point, then one more per centre-of-mass axis; the replay
    known = {"finger_radius", "finger_max_force", "solver_iterations"}  # the robot's and the simulator's own
    for params in built:
        for name, value in asdict(params).items():
            assert name in known or value != getattr(HIDDEN, name), name
            assert name in known or value != getattr(WorldParams(), name) or name in (
                "ground_friction", "finger_friction", "mass_scale", "rolling_friction", "restitution"), name
        assert params.ground_friction_variation == 0.0 and params.com_offset[2] == 0.0


def test_single_expert_recalls_a_push_it_learned_from(boxes):
    predictor = ExpertPredictor(experts=("global",), bandwidth_search="none").fit(boxes[:8])
    trial = boxes[2]
    predicted = predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.finger)
    static = np.repeat(trial.T_world_object[:1], len(predicted), axis=0)
    assert error(trial, predicted)["E_av"] < 0.5 * error(trial, static)["E_av"]


def test_multi_expert_beats_static_on_held_out_pushes(boxes):
    predictor = ExpertPredictor(bandwidth_search="none").fit(boxes[:12])
    learned, static = [], []
    for trial in boxes[12:]:
        predicted = predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.finger)
        rotations = predicted[:, :3, :3]
        assert np.allclose(rotations.swapaxes(1, 2) @ rotations, np.eye(3), atol=1e-9)  # rigid all along
        assert np.allclose(predicted[0], trial.T_world_object[0])
        learned.append(error(trial, predicted)["E_av"])
        static.append(error(trial, np.repeat(trial.T_world_object[:1], len(predicted), axis=0))["E_av"])
    assert np.mean(learned) < np.mean(static)


def test_sampled_steps_are_conditioned_each_on_its_own_pose(boxes):
    """A tracker's cloud: particles where the finger pushes the box move on with it, on average;
    particles of the same cloud 3 cm further along the push, out of the finger's reach, stay put
    (each draw carries the training pushes' observation noise, so only their mean is still)."""
    predictor = ExpertPredictor(bandwidth_search="none").fit(boxes[:12])
    for trial in boxes[12:]:
        touching = np.flatnonzero(contact_frames(trial.model, trial.T_world_object_true, trial.finger, 0.01)[1] < 0.002)
        step = touching[len(touching) // 2]
        T, finger, after = trial.T_world_object_true[step], trial.finger[step], trial.finger[step + 1]
        along = (after - finger) / np.linalg.norm(after - finger)
        ahead = T.copy()
        ahead[:3, 3] += 0.03 * along
        particles = np.stack([T] * 400 + [ahead] * 400)
        moved = predictor.sample_steps(trial.model, particles, finger, after, frames.push_yaw(trial.finger), rng=2)
        travel = (moved[:, :3, 3] - particles[:, :3, 3]) @ along
        pushed, unreached = travel[:400].mean(), travel[400:].mean()
        assert pushed > 0.3e-3 and abs(unreached) < 0.3 * pushed, (trial.trial, pushed, unreached)
        assert np.ptp(moved[:400, :3, 3], axis=0).max() > 1e-3  # each its own draw


def test_shape_experts_do_not_hold_a_pushed_box_back(boxes):
    """The table says nothing of how far a part slides. Shape experts that judged sliding too
    held the predicted box to a quarter of what the global and local experts alone predict,
    while the finger sank into it."""
    def travels(experts):
        predictor = ExpertPredictor(experts=experts, bandwidth_search="none").fit(boxes[:12])
        predicted = [predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.finger)
                     for trial in boxes[12:]]
        return [np.linalg.norm(p[-1, :2, 3] - p[0, :2, 3]) for p in predicted]

    with_shape, without = travels(("global", "local", "shape")), travels(("global", "local"))
    assert np.mean(with_shape) > 0.8 * np.mean(without) > 0.02


def test_expert_predictions_repeat_exactly(boxes):
    predictor = ExpertPredictor(bandwidth_search="none").fit(boxes[:8])
    trial = boxes[9]
    first = predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.finger)
    predictor.predict_trajectory(trial.model, boxes[8].T_world_object[0], boxes[8].finger)
    assert np.array_equal(first, predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.finger))


def test_regression_learns_the_pushes_it_was_given(boxes):
    predictor = RegressionPredictor(lwpr={"n_epochs": 2}, grid=None).fit(boxes[:8])
    learned, static = [], []
    for trial in boxes[:3]:
        predicted = predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.finger)
        learned.append(error(trial, predicted)["E_av"])
        static.append(error(trial, np.repeat(trial.T_world_object[:1], len(predicted), axis=0))["E_av"])
    assert np.mean(learned) < 0.8 * np.mean(static)


@pytest.fixture(scope="module")
def regression(boxes):
    return RegressionPredictor(lwpr={"n_epochs": 2}, grid={"init_D": (0.01, 0.1)}, tuning_samples=1500).fit(boxes[:12])


def test_regression_chooses_its_settings_on_the_training_pushes_and_beats_standing_still(regression, boxes):
    scores = {row["init_D"]: row["error"] for row in regression.tuning_scores_}
    assert set(scores) == {0.01, 0.1} and regression.settings_["init_D"] == min(scores, key=scores.get)
    assert regression.chosen_settings() == {"init_D": regression.settings_["init_D"]}
    learned, static = [], []
    for trial in boxes[12:]:
        predicted = regression.predict_trajectory(trial.model, trial.T_world_object[0], trial.planned_finger)
        learned.append(error(trial, predicted)["E_av"])
        static.append(error(trial, np.repeat(trial.T_world_object[:1], len(predicted), axis=0))["E_av"])
    assert np.mean(learned) < np.mean(static)


@pytest.mark.parametrize("name", ["regression", "gp"])
def test_one_step_regressions_leave_the_object_still_until_the_finger_arrives(name, regression, boxes):
    predictor = regression if name == "regression" else GaussianProcessPredictor(max_samples=150).fit(boxes[:12])
    trial = boxes[13]
    predicted = predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.planned_finger)
    _, gap = contact_frames(trial.model, np.repeat(trial.T_world_object[:1], len(predicted), axis=0),
                            trial.planned_finger, 0.01)
    arrival = int(np.argmax(gap <= 0.005))
    assert arrival > 5 and np.array_equal(predicted[:arrival + 1], np.repeat(predicted[:1], arrival + 1, axis=0))
    assert not np.allclose(predicted[-1], predicted[0])  # and moves it once it is pushed


def test_turning_a_level_slide_about_up_turns_its_direction_only():
    slide = se3.from_euler6([0.0, 0.0, 0.1, 0.003, 0.0, 0.0])
    turned = turned_about(slide[None], np.array([[0.0, 0.0, 1.0]]), np.pi / 2)[0]
    np.testing.assert_allclose(se3.to_euler6(turned), [0.0, 0.0, 0.1, 0.0, 0.003, 0.0], atol=1e-12)


def test_shape_samples_with_heading_copies_slide_every_way_alike(boxes):
    """With heading copies, whichever way the training pushes went, the shape experts see
    horizontal slides of every heading, so on average they point nowhere."""
    x, y = training_samples(boxes[0], 0.01, headings=8)["shape"]
    assert len(x) == 8 * len(training_samples(boxes[0], 0.01)["shape"][0]) and len(x) > 0
    assert np.abs(y[:, 3:5].mean(axis=0)).max() < 1e-3 * np.abs(y[:, 3:5]).mean()


def test_a_likelihood_search_scores_every_pair_on_held_out_pushes_and_keeps_the_best(boxes):
    predictor = ExpertPredictor(experts=("global",), bandwidth_search="likelihood", bandwidth_scales=(0.5, 2.0),
                                tuning_samples=800).fit(boxes[:6])
    scores = [row for row in predictor.bandwidth_scores_ if row["expert"] == "global"]
    assert len(scores) == 4 and all(np.isfinite(row["log_likelihood"]) for row in scores)
    best = max(scores, key=lambda row: row["log_likelihood"])
    assert predictor.bandwidth_scales_["global"] == (best["outcome_scale"], best["conditioning_scale"])
    np.testing.assert_allclose(predictor.experts_["global"].y_bandwidth_,
                               np.multiply(MOTION_BANDWIDTH, best["outcome_scale"]))
    unsearched = ExpertPredictor(experts=("global",), bandwidth_search="none", bandwidth_factors=(2.0, 0.5))
    assert unsearched.fit(boxes[:6]).chosen_settings() == {"outcome_scale": 2.0, "conditioning_scale": 0.5}
    np.testing.assert_allclose(unsearched.experts_["global"].y_bandwidth_, np.multiply(MOTION_BANDWIDTH, 2.0))


def test_the_open_loop_search_holds_out_training_pushes_and_leaves_a_poor_start(boxes):
    """Started at outcome bandwidths far too narrow, the search scores candidates by their open-loop
    error on held-out training pushes and moves to a better one; the factors it reports are used."""
    predictor = ExpertPredictor(experts=("global",), bandwidth_factors=(POOR_START, 1.0), bandwidth_scales=(8.0,),
                                tuning_pushes=4, popsize=2, maxiter=4).fit(boxes[:12])
    scores = {(row["outcome_scale"], row["conditioning_scale"]): row for row in predictor.bandwidth_scores_}
    assert all(row["held_out_pushes"] == 3 for row in scores.values())  # a quarter of 12
    start, wider = scores[(POOR_START, 1.0)], scores[(POOR_START * 8.0, 1.0)]
    assert wider["E_av_norm"] < start["E_av_norm"]
    assert predictor.bandwidth_factors_[0] == POOR_START * 8.0 and wider["chosen"] and not start["chosen"]
    np.testing.assert_allclose(predictor.experts_["global"].y_bandwidth_,
                               np.multiply(MOTION_BANDWIDTH, predictor.bandwidth_factors_[0]))
    few = ExpertPredictor(experts=("global",), popsize=2, maxiter=4).fit(boxes[:7])  # too few to hold two out
    assert few.bandwidth_factors_ == (1.0, 1.0) and few.bandwidth_scores_ == []


def test_the_ablation_switches_reach_the_experts(boxes):
    plain = ExpertPredictor(prior_distance=np.inf, floor_distance=np.inf, shape_judges="all").fit(boxes[:4])
    copied = ExpertPredictor(shape_headings=8).fit(boxes[:4])
    shape, full_shape = plain.experts_["shape"], copied.experts_["shape"]
    assert SHAPE_HEADINGS == 1 and len(full_shape.Y_) == 8 * len(shape.Y_)
    assert np.isinf(full_shape.y_bandwidth_).sum() == 3 and np.isfinite(shape.y_bandwidth_).all()
    assert all(np.isneginf(e.log_floor_) and np.isneginf(e.log_prior_count_) for e in plain.experts_.values())
    with pytest.raises(ValueError, match="shape_judges"):
        ExpertPredictor(shape_judges="slides").fit(boxes[:2])
    contact_only = ExpertPredictor(local_judges="translation", popsize=2, maxiter=3).fit(boxes[:4])
    assert np.isinf(contact_only.experts_["local"].y_bandwidth_[:3]).all()
    assert np.isfinite(contact_only.experts_["local"].y_bandwidth_[3:]).all()
    assert np.isfinite(plain.experts_["local"].y_bandwidth_).all()
    trial = boxes[5]
    predicted = contact_only.predict_trajectory(trial.model, trial.T_world_object[0], trial.planned_finger)
    assert np.isfinite(predicted).all()
    with pytest.raises(ValueError, match="local_judges"):
        ExpertPredictor(local_judges="turns").fit(boxes[:2])
