"""The self-extending learner on synthetic contexts: pushes of a box whose motion under the finger
follows a rule of the context, so what each module should learn is known exactly."""

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from schemas.errors import InputError
from stages.common import se3
from stages.push.contexts import (POOLED, Calibration, ResidualDensity, contact_evidence, fit_temperature,
                                  held_out_likelihoods, posterior_path, steps_to_identify)
from stages.push.exploration import (Spread, disagreement, divergences, expected_information, finger_travel,
                                     outcome_likelihoods, policy_comparison, run_session, shortened)
from stages.push.learner import SelfExtendingLearner, blend
from stages.push.modules import load_library, save_library, train_module, transferred_module
from stages.push.novelty import (context_thresholds, pooled_spread, predicted_score, push_score, steady_horizon,
                                 visit_thresholds, window_tumble)
from stages.push.objects import load_object
from stages.push.self_extend import separation_scores
from stages.push.self_extend_summary import creation_outcome
from stages.push.trials import PushTrial
from stages.push.windows import WINDOW_STEPS, window_contact, window_residuals, window_starts

BOX = load_object("box")  # half extents 0.1 x 0.06 x 0.05 m
STEPS = 2 * WINDOW_STEPS + 1
# Per step while the finger (moving +x at 2 mm per step) touches: the box's motion, world frame.
CONTEXTS = {
    "slides": (1.0, 0.0, 0.0),  # moves with the finger
    "turns": (0.5, 0.0, 0.02),  # half as far, turning 0.02 rad per step
    "veers": (0.5, 0.8, 0.0),  # slides off sideways
}


def synthetic_push(context: str, trial: int, rng: np.random.Generator) -> PushTrial:
    """A straight push along x at the box's side; the box's motion follows the context's rule,
    with the tracker's noise on what is observed."""
    along, sideways, turn = CONTEXTS[context]
    offset = rng.uniform(-0.02, 0.02)
    finger = np.stack([-0.112 + 0.002 * np.arange(STEPS), np.full(STEPS, offset), np.full(STEPS, 0.05)], axis=1)
    pose = np.zeros(6)
    pose[5] = 0.05
    poses = []
    for t in range(STEPS):
        poses.append(se3.from_euler6(pose))
        if t >= 3:  # touching from the fourth step on
            pose = pose + [0.0, 0.0, turn, 0.002 * along, 0.002 * sideways, 0.0]
    truth = np.stack(poses)
    noise = np.zeros((STEPS, 6))
    noise[:, 3:5] = rng.normal(scale=0.0003, size=(STEPS, 2))
    observed = truth @ se3.from_euler6(noise)
    return PushTrial(trial, BOX, observed, finger, truth)


@pytest.fixture(scope="module")
def pushes():
    rng = np.random.default_rng(0)
    return {context: [synthetic_push(context, 100 * i + k, rng) for k in range(10)]
            for i, context in enumerate(CONTEXTS)}


@pytest.fixture(scope="module")
def library(pushes):
    return [train_module(context, pushes[context][:4]) for context in ("slides", "turns")]


@pytest.fixture(scope="module")
def calibration(library, pushes):
    """Fitted on held-out pushes 4 to 7 of each known context, as the flow's `calibrate` does."""
    residuals = {m.name: [window_residuals(m.predictor, t) for t in pushes[m.name][4:8]] for m in library}
    densities = {name: ResidualDensity.fit(np.concatenate(r)) for name, r in residuals.items()}
    densities[POOLED] = ResidualDensity.fit(np.concatenate([np.concatenate(r) for r in residuals.values()]))
    scores = {m.name: [predicted_score(m.predictor, t, steady_horizon(t, window_contact(t, 0.01)))
                       for t in pushes[m.name][4:8]] for m in library}
    thresholds = {name: visit_thresholds(s, 2, 0.001) for name, s in scores.items()}
    thresholds[POOLED] = visit_thresholds(np.concatenate(list(scores.values())), 2, 0.001)
    return Calibration(densities, thresholds, temperature=1.0, spread=pooled_spread(list(scores.values())), rate=0.001)


def test_posterior_follows_the_evidence_window_by_window():
    L = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, -5.0]])
    path = posterior_path(L)
    assert np.allclose(path[0], 0.5) and np.allclose(path.sum(axis=1), 1.0)
    assert path[2, 1] == pytest.approx(1.0 / (1.0 + np.exp(-2.0)))
    assert path[3].argmax() == 0  # the last window overturns it
    assert steps_to_identify(path, 0) == 3 * WINDOW_STEPS and steps_to_identify(path, 1) is None
    cooler = posterior_path(L, temperature=0.5)
    assert cooler[2, 1] == pytest.approx(1.0 / (1.0 + np.exp(-1.0)))
    prior = posterior_path(L, log_prior=np.log([0.99, 0.01]))
    assert prior[0, 0] == pytest.approx(0.99)
    assert steps_to_identify(posterior_path(np.zeros((2, 2))), 0) is None  # a tie identifies nothing


def test_windows_without_contact_are_no_evidence():
    L = np.array([[1.0, 9.0, 2.0], [3.0, -9.0, 1.0]])
    masked = contact_evidence(L, np.array([True, False, True]))
    assert np.array_equal(masked, [[1.0, 0.0, 2.0], [3.0, 0.0, 1.0]])
    path = posterior_path(masked)
    assert np.allclose(path[1], path[2])  # the posterior stays through the window without contact


def test_temperature_is_chosen_by_held_out_calibration():
    # Each window says the truth by one nat, but a tenth of the pushes mislead by 3 nats per window:
    # full confidence is punished on those, so a temperature below 1 is chosen.
    truths = [0] * 10
    honest = np.array([[1.0] * 10, [0.0] * 10])
    pushes = [honest] * 9 + [honest[::-1] * 3]
    chosen, scores = fit_temperature(pushes, truths)
    assert chosen < 1.0 and scores.max() == pytest.approx(scores[np.argmin(np.abs(np.geomspace(0.02, 1, 21) - chosen))])
    assert fit_temperature([honest] * 5, [0] * 5)[0] == 1.0  # when evidence never misleads, take it whole


def test_visit_thresholds_tighten_with_longer_visits():
    scores = np.random.default_rng(1).normal(2.0, 0.5, size=20)
    thresholds = visit_thresholds(np.append(scores, np.nan), 4, 0.05)  # an unscored push is left out
    bound = 1.7291 * np.std(scores, ddof=1) * np.sqrt(1 + 1 / 20)  # t quantile with 19 degrees of freedom
    assert thresholds[0] == pytest.approx(np.mean(scores) - bound, abs=1e-3)
    assert thresholds[0] < thresholds[-1] < 2.0  # a mean over more pushes strays less
    assert np.all(np.diff(thresholds) > 0)
    few = np.array([1.5, 2.0, 2.5])
    assert visit_thresholds(few, 1, 0.05)[0] < visit_thresholds(np.tile(few, 7), 1, 0.05)[0] - 0.5  # 3 pushes vs 21
    with pytest.raises(ValueError, match="2 scored"):
        visit_thresholds(np.array([1.0, np.nan]), 2, 0.05)


def test_a_few_pushes_borrow_the_pooled_spread_of_the_known_contexts():
    groups = [np.array([1.0, 2.0, 3.0]), np.array([5.0, 7.0, np.nan])]
    spread, dof = pooled_spread(groups)
    assert dof == 2 + 1 and spread == pytest.approx(np.sqrt((2.0 + 2.0) / 3))  # squares about each own mean
    two = np.array([1.9, 2.1])
    own, pooled = visit_thresholds(two, 1, 0.02)[0], visit_thresholds(two, 1, 0.02, (0.5, 40))[0]
    assert own < 2.0 - 1.5 and pooled == pytest.approx(2.0 - 2.12 * 0.5 * np.sqrt(1.5), abs=0.01)
    assert visit_thresholds(np.array([2.0]), 1, 0.02, (0.5, 40))[0] < 2.0  # one push is enough with a spread
    with pytest.raises(ValueError, match="at least 2 scored"):
        pooled_spread([np.array([1.0]), np.array([np.nan, 2.0])])


def test_every_known_module_is_bounded_with_the_spread_pooled_over_the_known_contexts():
    rng = np.random.default_rng(3)
    own = {"box": rng.normal(2.0, 0.5, 15), "cylinder": np.append([1.87, 1.90, 1.95], np.full(12, np.nan)),
           "never_scored": np.full(15, np.nan)}
    thresholds, spread = context_thresholds(own, 3, 0.02)
    assert spread == pooled_spread(list(own.values())) and set(thresholds) == {"box", "cylinder"}
    assert thresholds["cylinder"] == visit_thresholds(own["cylinder"], 3, 0.02, spread)
    assert thresholds["cylinder"][0] < 1.9 - 2 * spread[0]  # 3 close scores are not taken for a tight context
    assert thresholds["box"] == visit_thresholds(own["box"], 3, 0.02, spread)


def test_held_out_likelihoods_leave_each_push_out():
    rng = np.random.default_rng(2)
    residuals = [rng.normal(scale=0.01, size=(5, 6)) for _ in range(3)]
    residuals[2] = residuals[2] * 5.0  # one push far worse than the others
    held_out = held_out_likelihoods(residuals)
    in_sample = ResidualDensity.fit(np.concatenate(residuals)).log_likelihood(residuals[2])
    assert held_out[2].mean() < in_sample.mean()  # judged by the others, it looks as bad as it is
    assert np.allclose(held_out[0], ResidualDensity.fit(np.concatenate(residuals[1:])).log_likelihood(residuals[0]))
    with pytest.raises(ValueError, match="at least 2"):
        held_out_likelihoods(residuals[:1])


def test_calibration_round_trips_through_json(calibration):
    again = Calibration.from_json(calibration.to_json())
    assert again == calibration
    assert again.density("new-7") == calibration.densities[POOLED]  # created modules use the pooled one
    assert again.threshold("slides", 9) == calibration.thresholds["slides"][-1]
    assert json.loads(calibration.to_json())["temperature"] == 1.0


def test_two_different_synthetic_contexts_are_told_apart(library, calibration, pushes):
    for truth, context in enumerate(("slides", "turns")):
        for trial in pushes[context][8:10]:
            L = np.stack([calibration.density(m.name).log_likelihood(window_residuals(m.predictor, trial))
                          for m in library])
            path = posterior_path(contact_evidence(L, window_contact(trial, 0.01)), temperature=calibration.temperature)
            assert path[-1].argmax() == truth and path[-1][truth] > 0.9
            assert steps_to_identify(path, truth) is not None


def test_an_out_of_library_context_creates_one_module_an_in_library_one_none(library, calibration, pushes):
    learner = SelfExtendingLearner(library, calibration)
    decisions = [learner.observe(trial) for trial in pushes["veers"][:4]]
    assert not decisions[0].created and decisions[0].explained_by == "turns"  # no module ruled out by one push
    assert decisions[1].created and decisions[1].novelty < decisions[1].threshold  # by two, every plausible one rejects
    nearest = decisions[1].modules[int(np.argmax(decisions[1].posterior[-1]))]
    assert learner.modules[-1].sources == (nearest,) and decisions[1].created_from == nearest
    assert not any(d.created for d in decisions[2:])
    assert all(d.identified == "new-1" == d.refined for d in decisions[2:])
    assert learner.names == ("slides", "turns", "new-1") and len(learner.modules[-1].trials) == 4
    assert "new-1" not in learner.calibration.densities  # judged by the pooled calibration until the visit ends
    learner.new_visit()
    assert "new-1" in learner.calibration.densities  # each of its 4 pushes judged by it refitted without the push
    assert len(learner.calibration.thresholds["new-1"]) == 2  # and scored so, with the known contexts' spread
    for trial in pushes["turns"][8:10]:
        decision = learner.observe(trial)
        assert not decision.created and decision.identified == "turns" and decision.refined is None
    assert len(learner.modules[1].trials) == 4  # a known module waits for the visit's end
    learner.new_visit()  # which the next visit's start is
    assert len(learner.modules) == 3 and len(learner.modules[1].trials) == 6  # refined, not duplicated
    density = learner.calibration.densities["new-1"]
    again = learner.observe(pushes["veers"][4])  # the new context, met again, is known now
    assert not again.created and again.identified == "new-1" and again.refined is None
    assert learner.end_visit() == "new-1" and len(learner.modules[2].trials) == 5
    assert learner.calibration.densities["new-1"] != density  # judged on its 5 pushes now
    assert learner.end_visit() is None  # the visit has ended already


def test_a_visit_another_plausible_module_explains_is_neither_new_nor_refines_the_module_rejecting_it(
        library, calibration, pushes):
    # "slides" leads the posterior but rejects every visit; "turns", still plausible, accepts any.
    judged = replace(calibration, thresholds={**calibration.thresholds, "slides": (1e9, 1e9), "turns": (-1e9, -1e9)},
                     temperature=1e-4)
    learner = SelfExtendingLearner(library, judged)
    learner.log_prior = np.log([0.95, 0.05])  # confident of "slides" before the push, nearly unmoved by it
    decision = learner.observe(pushes["slides"][8])
    assert not decision.created and decision.explained_by == "turns" and decision.threshold == -1e9
    assert decision.identified == "slides" and learner.end_visit() is None and len(learner.modules[0].trials) == 4
    learner = SelfExtendingLearner(library, judged)
    learner.log_prior = np.log([1 - 1e-5, 1e-5])  # "turns" all but ruled out
    first = learner.observe(pushes["slides"][8])  # one push rules no module out: "turns" explains it
    assert not first.created and first.explained_by == "turns"
    decision = learner.observe(pushes["slides"][9])  # from the second on, nothing plausible explains the visit
    assert decision.created and decision.explained_by == "slides" and learner.names[-1] == "new-1"
    assert decision.created_from == "slides" and learner.modules[-1].sources == ("slides",)  # the most probable


def test_a_push_that_misses_the_object_is_no_evidence(library, calibration, pushes):
    learner = SelfExtendingLearner(library, calibration)
    touching = [learner.observe(trial) for trial in pushes["veers"][:2]]
    assert [d.contact_windows for d in touching] == [2, 2] and touching[1].created
    learner.new_visit()
    missed = pushes["veers"][1]
    finger = missed.finger + [0.0, 0.3, 0.0]  # passes the box by, 0.3 m to its side
    resting = np.repeat(missed.T_world_object[:1], STEPS, axis=0)
    decision = learner.observe(PushTrial(missed.trial, BOX, resting, finger, resting))
    assert decision.contact_windows == 0 and not decision.created and decision.refined is None
    assert np.isnan(decision.novelty) and np.allclose(decision.posterior, decision.posterior[0])


def tumbling_push(trial: PushTrial, from_step: int, degrees_per_step: float) -> PushTrial:
    """The push with the box also tipping about the horizontal y axis from `from_step` on."""
    tilt = np.radians(degrees_per_step) * np.clip(np.arange(STEPS) - from_step, 0, None)
    turn = np.repeat(np.eye(4)[None], STEPS, axis=0)
    turn[:, :3, :3] = Rotation.from_rotvec(tilt[:, None] * [0.0, 1.0, 0.0]).as_matrix()
    return PushTrial(trial.trial, trial.model, trial.T_world_object @ turn, trial.finger, trial.T_world_object_true)


def test_a_push_is_scored_up_to_the_first_window_in_which_the_object_tumbles(pushes):
    trial = pushes["turns"][0]  # turning about the vertical 0.02 rad (1.1°) a step: 17° a window
    contact = window_contact(trial, 0.01)
    assert np.allclose(window_tumble(trial), 0.0, atol=0.5) and steady_horizon(trial, contact) == STEPS - 1
    tipped = tumbling_push(trial, WINDOW_STEPS, 0.5)  # 7.5° a window about y, in the second window
    assert np.allclose(window_tumble(tipped), [0.0, 7.5], atol=0.5)
    assert steady_horizon(tipped, contact) == WINDOW_STEPS
    assert steady_horizon(tipped, np.zeros(2, dtype=bool)) == STEPS - 1  # tumbling without contact is not counted
    exact, wrong = trial.T_world_object, pushes["slides"][0].T_world_object
    assert push_score(exact, trial, WINDOW_STEPS) > 10.0 > 1.0 > push_score(wrong, trial, STEPS - 1)
    assert push_score(wrong, trial, WINDOW_STEPS) != push_score(wrong, trial, STEPS - 1)  # only the horizon counts
    assert np.isnan(push_score(wrong, trial, 4))  # the box has moved 2 mm, too little to judge a prediction by


def test_a_known_module_learns_a_visit_only_if_it_explains_it_all(library, calibration, pushes):
    learner = SelfExtendingLearner(library, calibration)
    for trial in pushes["slides"][8:10]:
        decision = learner.observe(trial)
        assert decision.identified == "slides" and decision.refined is None
    assert learner.end_visit() == "slides" and len(learner.modules[0].trials) == 6
    judged = replace(calibration, thresholds={**calibration.thresholds, "slides": (1e9, 1e9)}, temperature=1e-4)
    learner = SelfExtendingLearner(library, judged)
    learner.log_prior = np.log([0.95, 0.05])  # sure of "slides", which rejects the visit; "turns" explains it
    assert not learner.observe(pushes["slides"][8]).created
    assert learner.end_visit() is None and [len(m.trials) for m in learner.modules] == [4, 4]


def test_the_mixture_predicts_with_the_posterior(library, calibration, pushes):
    learner = SelfExtendingLearner(library, calibration)
    trial = pushes["turns"][8]
    first = learner.predict(trial)  # uniform: a blend of both modules
    learner.observe(trial)
    assert learner.weights()[1] > 0.99
    second = learner.predict(trial)  # "turns" alone, as trained: the visit has not ended
    both = [m.predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.finger) for m in library]
    assert np.allclose(second, both[1])
    assert np.allclose(first, blend(both, [0.5, 0.5]))
    assert learner.end_visit() == "turns" and len(learner.modules[1].trials) == 5


def test_a_push_is_predicted_once_per_module_for_the_mixture_and_the_novelty_scores(
        library, calibration, pushes, monkeypatch):
    learner = SelfExtendingLearner(library, calibration)
    calls = []
    for module in library:
        original = module.predictor.predict_trajectory
        monkeypatch.setattr(module.predictor, "predict_trajectory",
                            lambda *args, name=module.name, made=original: calls.append(name) or made(*args))
    trial = pushes["turns"][8]
    learner.predict(trial)  # both modules are plausible before the first push
    decision = learner.observe(trial)  # and both score it, from the same predictions
    assert calls == ["slides", "turns"]
    horizon = steady_horizon(trial, window_contact(trial, learner.finger_radius))
    assert np.allclose(decision.scores, [predicted_score(m.predictor, trial, horizon) for m in library])
    calls.clear()
    learner.observe(pushes["turns"][9])  # not predicted for the mixture: each module predicts it to score it
    assert calls == ["slides", "turns"]


def test_transferred_module_learns_local_experts_from_the_library(library, pushes):
    new = transferred_module("new", pushes["veers"][:1], library)
    scratch = train_module("scratch", pushes["veers"][:1])
    assert len(new.transfer) == 8 and new.origin == "created" and new.sources == ("slides", "turns")
    assert transferred_module("new", pushes["veers"][:1], library[1:]).sources == ("turns",)
    with pytest.raises(ValueError, match="transfer from"):
        transferred_module("new", pushes["veers"][:1], [])
    assert len(new.predictor.experts_["local"].Y_) > len(scratch.predictor.experts_["local"].Y_)
    assert len(new.predictor.experts_["global"].Y_) == len(scratch.predictor.experts_["global"].Y_)


def test_a_module_of_pushes_that_never_touch_leaves_the_shape_expert_out(pushes):
    untouched = pushes["slides"][0]
    finger = untouched.finger + [0.0, 0.5, 0.0]  # passing half a metre beside the box
    still = np.repeat(untouched.T_world_object[:1], len(finger), axis=0)
    module = train_module("scratch", [PushTrial(1, BOX, still, finger, still)])
    assert set(module.predictor.experts_) == {"global", "local"}
    predicted = module.predictor.predict_trajectory(BOX, still[0], finger)
    assert np.allclose(predicted[:, :3, 3], still[:, :3, 3], atol=0.01)  # learned: untouched, it rests


def test_library_saves_and_loads(tmp_path, library, pushes):
    save_library(library, tmp_path / "library")
    loaded = load_library(tmp_path / "library")
    assert [m.name for m in loaded] == ["slides", "turns"]
    trial = pushes["slides"][9]
    assert np.allclose(loaded[0].predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.finger),
                       library[0].predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.finger))
    (tmp_path / "library" / "turns.joblib").unlink()
    with pytest.raises(InputError, match="turns") as error:
        load_library(tmp_path / "library")
    assert error.value.field == "modules"
    with pytest.raises(InputError, match="index"):
        load_library(tmp_path)


def test_blend_of_poses():
    a, b = se3.from_euler6([[0, 0, 0.0, 0, 0, 0]] * 2), se3.from_euler6([[0, 0, 0.4, 0.2, 0, 0]] * 2)
    assert np.allclose(blend([a, b], [1.0, 0.0]), a)
    half = blend([a, b], [0.5, 0.5])
    assert np.allclose(half[:, 0, 3], 0.1) and np.allclose(se3.to_euler6(half)[:, 2], 0.2)


def test_disagreement_is_the_log_likelihood_lost_on_each_others_predictions():
    density = ResidualDensity((0.01, 0.01, 0.01, 0.1, 0.1, 0.1))
    still = np.repeat(np.eye(4)[None, None], 2, axis=0).repeat(16, axis=1)  # (M, T, 4, 4): one window, agreed
    apart = still.copy()
    apart[1, :, 0, 3] = np.linspace(0.0, 0.02, 16)  # module 1 predicts the object pushed 2 cm along x
    assert np.array_equal(divergences(still, [density, density]), np.zeros((2, 2)))
    loss = density.log_likelihood(np.zeros(6)) - density.log_likelihood(np.array([0.02, 0, 0, 0, 0, 0]))
    assert np.allclose(divergences(apart, [density, density]), [[0.0, loss], [loss, 0.0]])
    assert disagreement(divergences(apart, [density, density]), np.array([0.5, 0.5])) == pytest.approx(loss / 2)
    assert disagreement(divergences(apart, [density, density]), np.array([1.0, 0.0])) == 0.0  # sure already
    turned = still.copy()
    turned[1, 15, :3, :3] = Rotation.from_rotvec([0.0, 0.0, 0.2]).as_matrix()  # a turn, not a slide
    loose = ResidualDensity((0.01, 0.01, 0.01, 1.0, 1.0, 1.0))
    tight = divergences(turned, [density, density])[0, 1]
    assert tight > divergences(turned, [density, loose])[0, 1] > 0.0  # judged in the judging module's units


PUSHED = np.array([0.03])  # the finger's travel into the object over the one window of `_slide`


def _slide(metres: float) -> np.ndarray:
    """(T, 4, 4) a prediction of one window: the object slid `metres` along x."""
    poses = np.repeat(np.eye(4)[None], WINDOW_STEPS + 1, axis=0)
    poses[:, 0, 3] = np.linspace(0.0, metres, WINDOW_STEPS + 1)
    return poses


def test_expected_information_is_the_entropy_a_telling_push_removes():
    density = ResidualDensity((0.002, 0.002, 0.002, 0.02, 0.02, 0.02))
    spread = [Spread(np.zeros(1), np.zeros((1, 6)))] * 2  # modules that never err on their own context
    touched = np.ones((2, 1), dtype=bool)
    rng = np.random.default_rng(0)
    uniform = np.log([0.5, 0.5])
    apart = outcome_likelihoods(np.stack([_slide(0.0), _slide(0.03)]), touched, PUSHED, [density] * 2, spread, rng)
    agreed = outcome_likelihoods(np.stack([_slide(0.03), _slide(0.03)]), touched, PUSHED, [density] * 2, spread, rng)
    assert expected_information(apart, uniform, 1.0) == pytest.approx(np.log(2.0), abs=1e-4)  # settles it
    assert expected_information(agreed, uniform, 1.0) == pytest.approx(0.0, abs=1e-9)
    assert expected_information(apart, np.log([1.0 - 1e-9, 1e-9]), 1.0) < 1e-6  # nothing left to learn
    untouched = outcome_likelihoods(np.stack([_slide(0.0), _slide(0.03)]), np.zeros((2, 1), dtype=bool), PUSHED,
                                    [density] * 2, spread, rng)
    assert expected_information(untouched, uniform, 1.0) == pytest.approx(0.0, abs=1e-9)  # no contact, no evidence


def test_a_module_that_errs_widely_on_its_own_context_expects_less_from_disagreeing():
    density = ResidualDensity((0.002, 0.002, 0.002, 0.02, 0.02, 0.02))
    touched = np.ones((2, 1), dtype=bool)
    predictions = np.stack([_slide(0.0), _slide(0.01)])
    exact = Spread(np.zeros(1), np.zeros((1, 6)))
    erring = Spread(np.zeros(200), np.random.default_rng(1).normal(0.0, 0.02, size=(200, 6)))  # often far off
    informative = expected_information(outcome_likelihoods(predictions, touched, PUSHED, [density] * 2, [exact] * 2,
                                                           np.random.default_rng(0)), np.log([0.5, 0.5]), 1.0)
    doubtful = expected_information(outcome_likelihoods(predictions, touched, PUSHED, [density] * 2, [exact, erring],
                                                        np.random.default_rng(0)), np.log([0.5, 0.5]), 1.0)
    assert informative > doubtful  # (its outcomes may even mislead: the evidence is judged by narrower densities)


def test_a_module_is_expected_to_err_as_on_its_windows_pushed_as_far():
    travel = np.array([0.0, 0.01, 0.02, 0.03, 0.04])
    spread = Spread(travel, np.repeat(travel[:, None], 6, axis=1))  # each residual tells its window's travel
    draws = spread.draw(np.array([0.021, 0.0]), 50, np.random.default_rng(0))
    assert draws.shape == (50, 2, 6)
    assert np.all(draws[:, 0] == 0.02) and np.all(draws[:, 1] == 0.0)  # the nearest fifth: one window of five


def test_finger_travel_counts_the_reach_into_the_object_where_it_rests():
    at_rest = np.repeat(se3.from_euler6(np.array([[0, 0, 0.05, 0, 0, 0]])), STEPS, axis=0)
    finger = np.stack([-0.16 + 0.002 * np.arange(STEPS), np.zeros(STEPS), np.full(STEPS, 0.05)], axis=1)
    trial = PushTrial(0, BOX, at_rest, finger, at_rest)
    # The finger's surface reaches the box's face (x = -0.1) within the contact gap at step 24 (x = -0.112).
    assert np.allclose(finger_travel(trial, 0.01), [0.0, 6 * 0.002])
    away = PushTrial(0, BOX, at_rest, finger - [0.0, 0.5, 0.0], at_rest)
    assert np.array_equal(finger_travel(away, 0.01), [0.0, 0.0])


def test_exploration_prefers_the_push_expected_to_tell_the_contexts_apart():
    density = ResidualDensity((0.002, 0.002, 0.002, 0.02, 0.02, 0.02))
    spread, touched = [Spread(np.zeros(1), np.zeros((1, 6)))] * 2, np.ones((2, 1), dtype=bool)

    def candidate(predictions: np.ndarray) -> dict:
        return {"divergence": divergences(predictions, [density] * 2),
                "outcomes": outcome_likelihoods(predictions, touched, PUSHED, [density] * 2, spread,
                                                np.random.default_rng(0))}

    agreed, apart = candidate(np.stack([_slide(0.02)] * 2)), candidate(np.stack([_slide(0.0), _slide(0.02)]))
    uninformative, telling = np.zeros((2, 3)), np.array([[2.0] * 3, [-2.0] * 3])
    candidates = [agreed] * 5 + [apart]
    likelihoods = [uninformative] * 5 + [telling]
    for policy in ("information", "disagreement"):
        chosen = run_session(candidates, likelihoods, 0, 1.0, policy, np.random.default_rng(0))
        assert len(chosen) == 1 and chosen[0]["identified"] and chosen[0]["candidate"] == 5
    random_lengths = [len(run_session(candidates, likelihoods, 0, 1.0, "random", np.random.default_rng(s)))
                      for s in range(20)]
    assert np.mean(random_lengths) > 2.0
    with pytest.raises(ValueError, match="policy"):
        run_session(candidates, likelihoods, 0, 1.0, "greedy", np.random.default_rng(0))


def test_policy_comparison_counts_sessions_paired():
    rows = []
    for session, (chosen, random) in enumerate([(1, 3), (1, 2), (2, 2), (2, 1)]):
        for length, policy, pushes in (("whole", "information", chosen), ("whole", "random", random),
                                       ("short", "information", random), ("short", "random", chosen)):
            rows += [{"length": length, "object": "box", "session": session, "policy": policy, "push": k + 1}
                     for k in range(pushes)]
    table = policy_comparison(pd.DataFrame(rows))
    assert table["policy"].eq("information").all()  # a policy the sessions did not use gets no rows
    whole, short = (table[table["length"] == length].set_index("object") for length in ("whole", "short"))
    assert whole.loc["box", ["fewer", "same", "more"]].tolist() == [2, 1, 1]
    assert short.loc["box", ["fewer", "same", "more"]].tolist() == [1, 1, 2]  # each length compared apart
    assert whole.loc["box", "pushes_policy"] == 1.5 and whole.loc["box", "pushes_random"] == 2.0
    assert whole.loc["all", "sessions"] == 4 and 0.0 < whole.loc["all", "p_value"] <= 1.0


def test_a_short_push_stops_after_its_first_window_reaching_the_object(pushes):
    trial = pushes["slides"][0]  # the finger starts 2 mm from the box, so it reaches it in the first window
    windows = len(window_starts(STEPS))
    push = {"trial": trial.trial, "residuals": np.zeros((2, windows, 6)), "contact": np.ones(windows, dtype=bool),
            "predictions": np.repeat(trial.T_world_object[None], 2, axis=0)}
    short, cut = shortened(trial, push, 0.01)
    assert len(short.finger) == len(short.T_world_object) == WINDOW_STEPS + 1 and len(window_starts(WINDOW_STEPS + 1)) == 1
    assert cut["residuals"].shape == (2, 1, 6) and cut["contact"].shape == (1,) and cut["predictions"].shape[1] == 16
    assert np.array_equal(short.T_world_object, trial.T_world_object[:WINDOW_STEPS + 1])
    away = PushTrial(trial.trial, BOX, trial.T_world_object, trial.finger - [0.0, 0.5, 0.0], trial.T_world_object_true)
    kept, entry = shortened(away, push, 0.01)
    assert kept is away and entry is push  # a push that never reaches the object stays whole

def test_a_new_context_its_own_module_predicts_better_than_the_library_is_separable(library, calibration, pushes):
    oracle = train_module("veers", pushes["veers"][:4])
    scores = separation_scores("veers", oracle, library, pushes["veers"][6:9], 0.01)
    assert sorted(set(scores["module"])) == ["oracle", "slides", "turns"] and len(scores) == 9
    outcome = creation_outcome(scores, known=False, created=0, spread=calibration.spread[0])
    assert outcome["oracle_score"] > outcome["best_known_score"] + calibration.spread[0]
    assert outcome["separable"] and outcome["miss"] and outcome["false_creations"] == 0


def test_creations_count_as_false_for_known_or_inseparable_objects_and_beyond_the_first():
    scores = pd.DataFrame({"module": ["oracle", "box", "oracle", "box"], "score": [2.0, 1.0, 2.2, 1.2]})
    gap = 1.0  # the oracle's mean 2.1 against the box module's 1.1
    assert creation_outcome(scores, known=False, created=1, spread=gap - 0.1) == {
        "oracle_score": 2.1, "best_known": "box", "best_known_score": 1.1, "known_spread": gap - 0.1,
        "separable": True, "miss": False, "false_creations": 0}
    assert creation_outcome(scores, known=False, created=3, spread=gap - 0.1)["false_creations"] == 2
    inseparable = creation_outcome(scores, known=False, created=1, spread=gap + 0.1)
    assert not inseparable["separable"] and not inseparable["miss"] and inseparable["false_creations"] == 1
    known = creation_outcome(scores.iloc[:0], known=True, created=2, spread=0.5)
    assert not known["separable"] and known["false_creations"] == 2 and np.isnan(known["oracle_score"])
    unscored = scores.assign(score=np.nan)  # an object too little moved to score is not shown separable
    assert not creation_outcome(unscored, known=False, created=0, spread=0.5)["miss"]
