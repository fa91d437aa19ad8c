"""Stability classifiers: scikit-learn conformance, and separating classes they should separate."""

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import minimize
from sklearn.base import clone
from sklearn.calibration import CalibratedClassifierCV
from sklearn.model_selection import cross_val_score
from sklearn.utils.estimator_checks import check_estimator

from schemas.errors import InputError
from stages.grasp.features import FEATURES, grasp_data
from stages.grasp.hmm import HMMPairClassifier, equal_error_rate, select_structure
from stages.grasp.klr import (KLR_COLUMNS, KernelLogisticRegression, newton_klr, orientation_concentration,
                              orientation_kernel)
from stages.grasp.oneshot import ONE_SHOT


# Weighted boosting is not the same as repeated samples, a check scikit-learn's own AdaBoost fails.
EXPECTED_FAILURES = {check: "sample weights are not repetitions for boosting" for check in
                     ("check_sample_weight_equivalence_on_dense_data", "check_sample_weight_equivalence_on_sparse_data")}


# The checks test the API, not the fit: ten boosting rounds are checked as 200 would be, far sooner.
CHECKED_SMALL = {"adaboost": {"rounds": 10}}


def classifier_of(pipeline):
    """The pipeline's classifier; for the SVM, the SVC its Platt calibration wraps (the calibration's
    own cross-validation cannot run on check_estimator's few-sample data)."""
    last = pipeline[-1]
    return last.estimator if isinstance(last, CalibratedClassifierCV) else last


@pytest.mark.parametrize("name", sorted(ONE_SHOT))
@pytest.mark.filterwarnings("ignore:divide by zero encountered in log")  # AdaBoost on check_estimator's zero weights
def test_one_shot_classifiers_pass_scikit_learns_checks_and_its_model_selection(name):
    # A Pipeline rebuilds its steps in fit, which check_estimator forbids: its classifier is checked
    # alone, the whole pipeline through scikit-learn's model selection and its probabilities.
    checked = classifier_of(ONE_SHOT[name](**CHECKED_SMALL.get(name, {})))
    check_estimator(checked, expected_failed_checks=EXPECTED_FAILURES)
    rng = np.random.default_rng(0)
    X = rng.normal(size=(80, 5)) * [1.0, 10.0, 100.0, 1.0, 1.0]
    y = (X[:, 0] + X[:, 1] / 10.0 > 0).astype(int)
    assert cross_val_score(ONE_SHOT[name](), X, y, cv=4).mean() > 0.8
    proba = ONE_SHOT[name]().fit(X, y).predict_proba(X)
    assert proba.shape == (80, 2) and np.allclose(proba.sum(axis=1), 1.0)


def synthetic_sequences(n=24, seed=0):
    """Stable sequences rise and settle; unstable ones rise and fall back: the same values, another order."""
    rng = np.random.default_rng(seed)
    X, y = [], []
    for i in range(n):
        t = np.linspace(0.0, 1.0, int(rng.integers(12, 20)))
        level = np.minimum(t * 2.0, 1.0) if i % 2 else np.where(t < 0.5, t * 2.0, 2.0 - 2.0 * t)
        X.append(np.column_stack([level, 0.5 * level, -level]) + rng.normal(0.0, 0.05, size=(len(t), 3)))
        y.append(i % 2)
    return X, np.array(y)


@pytest.mark.parametrize("topology", ["left_to_right", "ergodic"])
def test_the_hmm_pair_separates_two_synthetic_sequence_classes(topology):
    X, y = synthetic_sequences()
    model = HMMPairClassifier(topology=topology, n_states=3, n_mix=1, n_moments=0).fit(X, y)
    test_X, test_y = synthetic_sequences(seed=1)
    assert (model.predict(test_X) == test_y).mean() >= 0.9
    proba = model.predict_proba(test_X)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    assert np.all((proba[:, 1] > 0.5) == (model.decision_function(test_X) + model.log_prior_ratio_ > 0))


def test_left_to_right_models_never_go_back():
    X, y = synthetic_sequences()
    for hmm in HMMPairClassifier(n_states=3, n_mix=1, n_moments=0).fit(X, y).models_:
        assert np.all(np.tril(hmm.transmat_, k=-1) == 0.0) and hmm.startprob_[0] == pytest.approx(1.0)


# check_estimator feeds arbitrary (n, d) arrays. The HMM pair takes a list of sequences and KLR's
# product kernel the 44 columns of the IROS percept, so both are checked on the subset that applies:
# clone and get_params round trips, fit/predict/decision_function, and scikit-learn's model
# selection (cross_val_score here; GridSearchCV in test_evaluate).
def test_the_hmm_pair_follows_the_estimator_api():
    model = HMMPairClassifier(n_states=2)
    assert clone(model).get_params() == model.get_params()
    X, y = synthetic_sequences()
    with pytest.raises(ValueError, match="fewer than the 30 states × 30 mixtures"):
        HMMPairClassifier(n_states=30, n_mix=30, n_moments=0).fit(X, y)
    short = [s[:2] if i % 3 == 0 else s for i, s in enumerate(X)]  # grasps that settle within two samples
    for topology in ("left_to_right", "ergodic"):
        fitted = HMMPairClassifier(topology=topology, n_states=4, n_mix=1, n_moments=0).fit(short, y)
        assert np.isfinite(fitted.decision_function(short)).all()
    with pytest.raises(ValueError, match="two classes"):
        HMMPairClassifier(n_moments=0).fit(X, np.zeros(len(X)))


def tables(n=4, samples=3):
    columns = FEATURES["tactile+joints"]
    sequences = pd.DataFrame([{"grasp": f"g{i}", "sample": k, **{c: float(i + k) for c in columns}}
                              for i in range(n) for k in range(samples)])
    grasps = pd.DataFrame({"grasp": [f"g{i}" for i in range(n)], "object": "box", "strategy": "box",
                           "stable": [i % 2 == 0 for i in range(n)]})
    return sequences, grasps


def test_grasp_data_gives_the_static_state_and_the_sequences_in_order():
    sequences, grasps = tables()
    data = grasp_data(sequences.sample(frac=1.0, random_state=0), grasps)
    assert data.final("tactile").shape == (4, 36) and data.final().shape == (4, 43)
    assert data.final()[2, 0] == 2.0 + 2.0  # grasp 2's last sample
    assert [len(s) for s in data.series()] == [3] * 4 and np.all(np.diff(data.series()[1][:, 0]) > 0)
    np.testing.assert_array_equal(data.labels, [1, 0, 1, 0])


@pytest.mark.parametrize("drop, field", [("stable", "stable"), ("finger2_distal_m11", "finger2_distal_m11")])
def test_a_table_without_a_label_or_a_pad_is_a_one_line_error(drop, field):
    sequences, grasps = tables()
    with pytest.raises(InputError, match=f"field '{field}'"):
        grasp_data(sequences.drop(columns=[drop], errors="ignore"), grasps.drop(columns=[drop], errors="ignore"))


def test_a_grasp_without_samples_is_a_one_line_error():
    sequences, grasps = tables()
    with pytest.raises(InputError, match="'g3' has no samples"):
        grasp_data(sequences[sequences["grasp"] != "g3"], grasps)


def test_klrs_newton_solver_reaches_the_optimum_scipy_finds():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(25, 2))
    y = (points[:, 0] + 0.5 * rng.normal(size=25) > 0).astype(float)
    K = np.exp(-((points[:, None] - points[None]) ** 2).sum(-1) / 2.0)
    c = 0.05

    def objective(v):
        f = K @ v
        return np.sum(np.logaddexp(0.0, f) - y * f) + c * v @ f

    v, iterations = newton_klr(K, y, c)
    reference = minimize(objective, np.zeros(25), method="BFGS", options={"gtol": 1e-10})
    assert objective(v) <= reference.fun + 1e-9 and iterations < 30
    np.testing.assert_allclose(K @ v, K @ reference.x, atol=1e-4)  # the same fitted log-odds


def test_the_antipodal_orientation_kernel_treats_q_and_minus_q_alike():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(6, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    kappa = orientation_concentration(20.0)
    K = orientation_kernel(q, q, kappa)
    np.testing.assert_allclose(K, orientation_kernel(q, -q, kappa))
    np.testing.assert_allclose(K, K.T)
    np.testing.assert_allclose(np.diag(K), 1.0)
    turned = np.array([[0.0, 0.0, np.sin(np.radians(10.0)), np.cos(np.radians(10.0))]])  # 20° about z
    assert orientation_kernel(np.array([[0.0, 0.0, 0.0, 1.0]]), turned, kappa)[0, 0] == pytest.approx(np.exp(-0.5))


def percepts(n=60, seed=0):
    """Grasps whose stability depends on the gripper's height on the object, seen by the pose and,
    through a pad's pressure, by touch."""
    rng = np.random.default_rng(seed)
    X = np.zeros((n, len(KLR_COLUMNS)))
    height = rng.uniform(-0.06, 0.06, size=n)
    y = (np.abs(height) < 0.03).astype(int)
    X[:, :36] = rng.normal(size=(n, 36))
    X[:, :12] += 2.0 * y[:, None]  # stable grasps press two fingers harder
    X[:, 36:39] = np.column_stack([np.full(n, 0.1), np.zeros(n), height])
    X[:, 39:43] = [0.0, 0.0, 0.0, 1.0]
    X[:, 43] = np.pi / 2
    return X, y


@pytest.mark.parametrize("features", ["tactile", "pose", "both"])
def test_klr_learns_stability_from_touch_from_pose_and_from_both(features):
    X, y = percepts()
    test_X, test_y = percepts(seed=1)
    model = KernelLogisticRegression(features=features).fit(X, y)
    assert (model.predict(test_X) == test_y).mean() >= 0.85
    assert cross_val_score(KernelLogisticRegression(features=features), X, y, cv=3).mean() >= 0.8
    assert clone(model).get_params() == model.get_params()


def test_a_pose_says_nothing_about_a_grasp_of_another_object():
    X, y = percepts()
    other = X.copy()
    other[:, 44] = 1.0  # the same grasps, but of another object
    for features in ("pose", "both"):
        model = KernelLogisticRegression(features=features).fit(X, y)
        assert np.all(model.decision_function(other) == 0.0)  # no support: undecided
        assert np.abs(model.decision_function(X)).min() > 0.0
    touch = KernelLogisticRegression(features="tactile").fit(X, y)
    np.testing.assert_allclose(touch.decision_function(other), touch.decision_function(X))


def test_the_equal_error_rate_balances_false_positives_and_negatives():
    assert equal_error_rate(np.array([0, 0, 1, 1]), np.array([0.1, 0.2, 0.8, 0.9])) == 0.0
    assert equal_error_rate(np.array([0, 0, 1, 1]), np.array([0.9, 0.8, 0.2, 0.1])) == 1.0
    labels = np.array([0] * 4 + [1] * 4)
    scores = np.array([0.1, 0.2, 0.3, 0.6, 0.4, 0.7, 0.8, 0.9])  # one of each class on the wrong side
    assert equal_error_rate(labels, scores) == pytest.approx(0.25)


def test_structure_selection_tries_every_pair_and_picks_the_lowest_equal_error_rate():
    X, y = synthetic_sequences(n=30)
    states, mixtures, rows = select_structure(X, y, states=(2, 3), mixtures=(1, 2), n_moments=0)
    assert [(r["states"], r["mixtures"]) for r in rows] == [(2, 1), (2, 2), (3, 1), (3, 2)]
    best = min(r["eer"] for r in rows)
    assert {"states": states, "mixtures": mixtures, "eer": best} in rows and best <= 0.2
