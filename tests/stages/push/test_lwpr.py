"""LWPR regressor: accuracy on the papers' benchmarks, growth of receptive fields, sklearn contract."""

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import check_estimator

from stages.push import lwpr
from stages.push.lwpr import LWPRRegressor


def cross(X):
    """The 2-D "cross" test function of the LWPR papers."""
    x1, x2 = X[:, 0], X[:, 1]
    return np.maximum.reduce([np.exp(-10 * x1**2), np.exp(-50 * x2**2), 1.25 * np.exp(-5 * (x1**2 + x2**2))])


def grid(n=41):
    g = np.linspace(-1, 1, n)
    return np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)


def rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


@pytest.fixture(scope="module")
def sine():
    rng = np.random.default_rng(0)
    x = rng.uniform(-np.pi, np.pi, (500, 1))
    y = np.sin(2 * x[:, 0]) + 0.05 * rng.standard_normal(500)
    return x, y, LWPRRegressor(random_state=0).fit(x, y)


def test_sine_is_learnt_to_the_noise_level(sine):
    x, y, model = sine
    xt = np.linspace(-np.pi, np.pi, 1000)[:, None]
    assert rmse(model.predict(xt), np.sin(2 * xt[:, 0])) < 0.1  # measured 0.051 (0.039–0.060 over six seeds)
    assert model.n_receptive_fields_[0] < 50


def test_far_inputs_fall_back_to_the_nearest_receptive_field(sine):
    _, _, model = sine
    far = model.predict(np.array([[40.0], [-40.0]]))
    assert np.all(np.isfinite(far))


def test_prediction_is_the_weighted_mean_of_local_pls_models(sine):
    """The vectorised slope form of `predict` equals ψ_k = β0 + Σ β_r s_r blended by activation."""
    x, _, model = sine
    xq = x[:20]
    xn = (xq - model.x_mean_) / model.x_scale_
    rf = model.receptive_fields_.of_output(0)
    n_trusted = lwpr._n_trusted(rf, 1)
    expected = []
    for point in xn:
        w = np.exp(-0.5 * np.sum(rf["D"] * (point - rf["c"]) ** 2, axis=1))
        keep = rf["trust"] & (w > model.cutoff)
        used = np.arange(rf["beta"].shape[1]) < n_trusted[:, None]
        s, _ = lwpr._project(point - rf["mean_x"], rf["U"], rf["P"], used)
        psi = rf["beta0"] + np.sum(rf["beta"] * s, axis=1)
        expected.append(np.sum(w[keep] * psi[keep]) / np.sum(w[keep]))
    np.testing.assert_allclose(model.predict(xq), np.array(expected) * model.y_scale_ + model.y_mean_, rtol=1e-9)


def test_cross_function_normalised_mse():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (500, 2))
    y = cross(X) + 0.1 * rng.standard_normal(500)
    model = LWPRRegressor(n_epochs=20, random_state=0).fit(X, y)
    G = grid()
    nmse = np.mean((model.predict(G) - cross(G)) ** 2) / np.var(cross(G))
    assert nmse < 0.1  # measured 0.035 (0.023–0.036 over six seeds)
    assert model.n_receptive_fields_[0] < 200


def test_linear_function_is_fit_almost_exactly_by_few_receptive_fields():
    rng = np.random.default_rng(1)
    weights = np.array([2.0, -1.0, 0.5])
    X, Xt = rng.uniform(-1, 1, (400, 3)), rng.uniform(-1, 1, (500, 3))
    model = LWPRRegressor(init_D=0.25, random_state=0).fit(X, X @ weights + 1.0)
    assert rmse(model.predict(Xt), Xt @ weights + 1.0) < 0.01  # measured 0.0044, target std 1.3
    assert model.n_receptive_fields_[0] <= 3


def test_multi_output_shapes_and_independent_outputs():
    rng = np.random.default_rng(2)
    X = rng.uniform(-1, 1, (300, 2))
    Y = np.column_stack([np.sin(3 * X[:, 0]), X[:, 0] * X[:, 1], np.cos(2 * X[:, 1])])
    Xt = rng.uniform(-1, 1, (50, 2))
    both = LWPRRegressor(n_epochs=3, random_state=0).fit(X, Y)
    assert both.predict(Xt).shape == (50, 3)
    assert len(both.n_receptive_fields_) == 3
    alone = LWPRRegressor(n_epochs=3, random_state=0).fit(X, Y[:, 2])
    assert alone.predict(Xt).shape == (50,)
    np.testing.assert_allclose(both.predict(Xt)[:, 2], alone.predict(Xt), rtol=1e-9, atol=1e-12)
    column = LWPRRegressor(n_epochs=1).fit(X, Y[:, :1])
    assert column.predict(Xt).shape == (50, 1)


def test_partial_fit_on_more_data_lowers_the_error():
    rng = np.random.default_rng(3)
    x = rng.uniform(-np.pi, np.pi, (3000, 1))
    y = np.sin(2 * x[:, 0]) + 0.05 * rng.standard_normal(3000)
    xt = np.linspace(-np.pi, np.pi, 500)[:, None]
    model = LWPRRegressor().partial_fit(x[:300], y[:300])
    early = rmse(model.predict(xt), np.sin(2 * xt[:, 0]))
    for start in range(300, 3000, 300):
        model.partial_fit(x[start : start + 300], y[start : start + 300])
    late = rmse(model.predict(xt), np.sin(2 * xt[:, 0]))
    assert late < 0.7 * early  # measured 0.122 -> 0.054


def test_receptive_fields_are_created_only_where_new_data_are():
    """With fixed metrics, revisiting covered inputs adds no RF; a new region adds about as many."""
    rng = np.random.default_rng(4)
    left, right = rng.uniform(-1, 0, (300, 1)), rng.uniform(0, 1, (300, 1))
    model = LWPRRegressor(update_D=False)
    model.partial_fit(left, np.sin(3 * left[:, 0]))
    n_left = model.n_receptive_fields_[0]
    for _ in range(3):
        model.partial_fit(left, np.sin(3 * left[:, 0]))
    assert model.n_receptive_fields_[0] == n_left
    model.partial_fit(right, np.sin(3 * right[:, 0]))
    added = model.n_receptive_fields_[0] - n_left
    assert 2 <= n_left <= 20
    assert n_left / 2 <= added <= 2 * n_left


def test_max_rfs_caps_every_output():
    rng = np.random.default_rng(5)
    X = rng.uniform(-1, 1, (300, 2))
    model = LWPRRegressor(max_rfs=4, n_epochs=2).fit(X, np.column_stack([cross(X), X[:, 0]]))
    assert all(1 <= n <= 4 for n in model.n_receptive_fields_)
    assert np.all(np.isfinite(model.predict(grid(11))))


def test_fixed_random_state_is_deterministic():
    rng = np.random.default_rng(6)
    X = rng.uniform(-1, 1, (200, 2))
    y = cross(X)
    first = LWPRRegressor(n_epochs=3, random_state=7).fit(X, y)
    again = LWPRRegressor(n_epochs=3, random_state=7).fit(X, y)
    other = LWPRRegressor(n_epochs=3, random_state=8).fit(X, y)
    G = grid(11)
    np.testing.assert_array_equal(first.predict(G), again.predict(G))
    assert first.n_receptive_fields_ == again.n_receptive_fields_
    assert not np.array_equal(first.predict(G), other.predict(G))


def test_full_distance_metrics_learn_the_cross_function():
    rng = np.random.default_rng(7)
    X = rng.uniform(-1, 1, (500, 2))
    model = LWPRRegressor(diag_only=False, n_epochs=10, random_state=0).fit(X, cross(X))
    G = grid(21)
    assert np.mean((model.predict(G) - cross(G)) ** 2) / np.var(cross(G)) < 0.1  # measured 0.014


def test_given_scales_replace_the_fitted_ones():
    X = np.random.default_rng(10).uniform(-1, 1, (50, 2))
    model = LWPRRegressor(norm_in=[2.0, 0.5], norm_out=3.0, n_epochs=1).fit(X, X[:, 0])
    np.testing.assert_array_equal(model.x_scale_, [2.0, 0.5])
    np.testing.assert_array_equal(model.y_scale_, [3.0])


def test_clone_and_get_params():
    model = LWPRRegressor(init_D=5.0, w_gen=0.2, max_rfs=7, random_state=3)
    params = model.get_params()
    assert params["init_D"] == 5.0 and params["max_rfs"] == 7 and params["random_state"] == 3
    X = np.random.default_rng(8).uniform(-1, 1, (50, 2))
    copy = clone(model.fit(X, X[:, 0]))
    assert copy.get_params() == params
    assert not hasattr(copy, "receptive_fields_")
    with pytest.raises(NotFittedError):
        copy.predict(X)
    assert copy.set_params(w_gen=0.3).w_gen == 0.3


@pytest.mark.parametrize(
    "call",
    [
        lambda m, X, y: m.fit(X[:, 0], y),
        lambda m, X, y: m.fit(X, y[:-1]),
        lambda m, X, y: m.fit(X, y).predict(X[:, :1]),
        lambda m, X, y: m.partial_fit(X, y).partial_fit(X[:, :1], y),
        lambda m, X, y: m.partial_fit(X, y).partial_fit(X, np.column_stack([y, y])),
        lambda m, X, y: m.set_params(init_D=np.ones(3)).fit(X, y),
        lambda m, X, y: m.set_params(init_D=-1.0).fit(X, y),
        lambda m, X, y: m.set_params(w_gen=-0.1).fit(X, y),
        lambda m, X, y: m.set_params(n_epochs=0).fit(X, y),
        lambda m, X, y: m.set_params(init_alpha=np.ones(3)).fit(X, y),
        lambda m, X, y: m.set_params(norm_in=np.ones(3)).fit(X, y),
        lambda m, X, y: m.set_params(norm_out=0.0).fit(X, y),
    ],
)
def test_wrong_shapes_and_parameters_raise_value_error(call):
    X = np.random.default_rng(9).uniform(-1, 1, (20, 2))
    with pytest.raises(ValueError):
        call(LWPRRegressor(n_epochs=1), X, X[:, 0])


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.SkipTestWarning")
def test_sklearn_estimator_checks():
    # Two passes rather than ten: the checks test the contract, and fit's repeated passes are still made.
    check_estimator(LWPRRegressor(n_epochs=2))
