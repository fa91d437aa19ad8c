"""Tests for stages.push.kde_expert: conditional KDE vs slow explicit sums and known cases."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, KFold

from stages.push.kde_expert import ConditionalKDE, concatenate, log_density, wrap_angle

Y_BANDWIDTH = np.array([0.2, 0.3, 0.25, 0.01, 0.02, 0.015])
X_BANDWIDTH = np.array([0.5, 0.2])


def tiny_set(n=7, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, 2))
    Y = np.concatenate([rng.uniform(-np.pi, np.pi, (n, 3)), rng.normal(0, 0.02, (n, 3))], axis=1)
    return X, Y


def slow_log_density(X, Y, x, y, x_bw, y_bw, k, angle_dims=(0, 1, 2)):
    """log p(y | x) by explicit loops: brute-force neighbours, then one kernel at a time."""
    scaled = [math.fsum(((a - b) / s) ** 2 for a, b, s in zip(xi, x, x_bw)) for xi in X]
    neighbours = sorted(range(len(X)), key=lambda i: scaled[i])[:k]
    weights = [math.exp(-0.5 * scaled[i]) for i in neighbours]
    total = 0.0
    for w, i in zip(weights, neighbours):
        kernel = 1.0
        for j, (a, b, s) in enumerate(zip(y, Y[i], y_bw)):
            diff = math.remainder(a - b, 2 * math.pi) if j in angle_dims else a - b
            kernel *= math.exp(-0.5 * (diff / s) ** 2) / (s * math.sqrt(2 * math.pi))
        total += w * kernel
    return math.log(total / sum(weights))


def fitted(X, Y, **params):
    """A KDE on the tiny set; no floor and no prior unless asked, so that it can be compared with
    exact sums."""
    params = dict(x_bandwidth=X_BANDWIDTH, y_bandwidth=Y_BANDWIDTH, floor_distance=np.inf,
                  prior_distance=np.inf) | params
    return ConditionalKDE(**params).fit(X, Y)


# --- against slow explicit sums ----------------------------------------------


@pytest.mark.parametrize("k", [1, 3, 7, 50])
def test_log_density_matches_double_loop(k):
    X, Y = tiny_set()
    kde = fitted(X, Y, n_neighbours=k)
    rng = np.random.default_rng(1)
    x = rng.normal(size=2)
    # Candidates near the training outcomes (some across +-pi) and some far away.
    candidates = Y[rng.integers(len(Y), size=9)] + rng.normal(size=(9, 6)) * Y_BANDWIDTH
    candidates[:, :3] = wrap_angle(candidates[:, :3])
    expected = [slow_log_density(X, Y, x, y, X_BANDWIDTH, Y_BANDWIDTH, k) for y in candidates]
    actual = kde.log_density(kde.condition(x), candidates)
    np.testing.assert_allclose(actual, expected, rtol=1e-10, atol=1e-10)


def test_all_neighbours_is_the_full_kde():
    X, Y = tiny_set(n=20, seed=3)
    rng = np.random.default_rng(4)
    x, candidates = rng.normal(size=2), tiny_set(n=5, seed=5)[1]
    full = [slow_log_density(X, Y, x, y, X_BANDWIDTH, Y_BANDWIDTH, k=len(X)) for y in candidates]
    for k in (20, 21, 1000):
        kde = fitted(X, Y, n_neighbours=k)
        np.testing.assert_allclose(kde.log_density(kde.condition(x), candidates), full, rtol=1e-10)


def test_fewer_neighbours_changes_the_density():
    X, Y = tiny_set(n=20, seed=3)
    few, all_ = fitted(X, Y, n_neighbours=2), fitted(X, Y, n_neighbours=20)
    x, candidates = np.zeros(2), Y[:5]
    few_values = few.log_density(few.condition(x), candidates)
    assert not np.allclose(few_values, all_.log_density(all_.condition(x), candidates))


# --- known densities ---------------------------------------------------------


def bimodal_kde(**params):
    """The yaw of the outcome is +0.3 rad for x > 0 and -0.3 rad for x < 0."""
    rng = np.random.default_rng(7)
    X = rng.uniform(-1, 1, size=(2000, 1))
    Y = np.zeros((2000, 6))
    Y[:, 2] = np.where(X[:, 0] > 0, 0.3, -0.3) + rng.normal(0, 0.02, 2000)
    Y[:, 3] = 0.01 * X[:, 0] + rng.normal(0, 0.001, 2000)
    bandwidth = [0.02, 0.02, 0.02, 0.001, 0.001, 0.001]
    return ConditionalKDE(x_bandwidth=0.05, y_bandwidth=bandwidth, n_neighbours=32, **params).fit(X, Y)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_bimodal_conditional_has_the_right_mode_on_each_side(side):
    kde = bimodal_kde()
    conditioned = kde.condition(np.array([0.7 * side]))
    mode = kde.mode(conditioned)
    assert mode[2] == pytest.approx(0.3 * side, abs=0.03)
    assert mode[3] == pytest.approx(0.007 * side, abs=0.002)
    here, there = np.zeros((1, 6)), np.zeros((1, 6))
    here[0, 2:4], there[0, 2:4] = (0.3 * side, 0.007 * side), (-0.3 * side, 0.007 * side)
    # The other side's mode is left only the prior's small share.
    assert kde.log_density(conditioned, here)[0] > kde.log_density(conditioned, there)[0] + 10
    assert np.exp(conditioned.prior_log_weight) < 1e-3


@pytest.mark.parametrize("width", [1.0, 4.0])
def test_a_query_far_from_every_training_point_gets_the_prior(width):
    """An expert asked about a situation it never saw falls back to `prior_width` times the
    spread of all outcomes."""
    kde = bimodal_kde(prior_width=width)
    far = kde.condition(np.array([40.0]))  # the training data span [-1, 1]: ~800 bandwidths away
    assert np.exp(far.prior_log_weight) == pytest.approx(1.0)
    candidates = np.zeros((3, 6))
    candidates[:, 2] = [-0.3, 0.0, 0.3]
    Y = kde.Y_
    sd = np.maximum(width * np.sqrt(np.mean(Y**2, axis=0)), kde.y_bandwidth_)
    expected = [np.sum(-0.5 * (c / sd) ** 2 - np.log(sd * np.sqrt(2 * np.pi))) for c in candidates]
    np.testing.assert_allclose(kde.log_density(far, candidates), expected, rtol=1e-9)
    # Both modes alike: the prior does not know about the side.
    assert kde.log_density(far, candidates)[0] == pytest.approx(kde.log_density(far, candidates)[2])


def test_prior_width_must_be_positive():
    with pytest.raises(ValueError, match="prior_width"):
        bimodal_kde(prior_width=0.0)


def test_mode_is_the_densest_outcome_not_the_nearest_neighbour():
    X = np.concatenate([[[0.0]], np.linspace(0.05, 0.1, 20)[:, None]])
    Y = np.zeros((21, 6))
    Y[0, 2], Y[1:, 2] = 0.5, -0.2 + np.linspace(-0.01, 0.01, 20)
    kde = ConditionalKDE(x_bandwidth=0.2, y_bandwidth=0.02, n_neighbours=21).fit(X, Y)
    conditioned = kde.condition(np.zeros(1))
    assert np.argmax(conditioned.weights) == 0
    assert kde.mode(conditioned)[2] == pytest.approx(-0.2, abs=0.011)


def test_angle_differences_wrap_around_pi():
    eps = 0.01
    Y = np.zeros((1, 6))
    Y[0, 2] = -np.pi + eps
    kde = ConditionalKDE(x_bandwidth=1.0, prior_distance=np.inf, y_bandwidth=[0.05] * 3 + [0.01] * 3)
    kde.fit(np.zeros((1, 1)), Y)
    conditioned = kde.condition(np.zeros(1))
    yaws = np.array([np.pi - eps, -np.pi + 3 * eps, 0.0])
    candidates = np.zeros((3, 6))
    candidates[:, 2] = yaws
    near_across, near_same_side, far = kde.log_density(conditioned, candidates)
    assert near_across == pytest.approx(near_same_side, abs=1e-9)  # both 2 eps from the kernel
    assert near_across > kde.log_density(conditioned, Y)[0] - 0.5 * (2 * eps / 0.05) ** 2 - 1e-9
    assert far == kde.log_floor_
    assert near_across > far + 30


def test_density_integrates_to_one_on_a_2d_reduced_case():
    """One angle and one displacement, kernels straddling +-pi: integral over circle x R is 1."""
    rng = np.random.default_rng(11)
    X = rng.normal(size=(40, 1))
    Y = np.stack([wrap_angle(np.pi + rng.normal(0, 0.4, 40)), rng.normal(0, 0.01, 40)], axis=1)
    kde = ConditionalKDE(x_bandwidth=0.5, y_bandwidth=[0.3, 0.004], n_neighbours=10, angle_dims=(0,))
    conditioned = kde.fit(X, Y).condition(np.array([0.2]))
    angle = np.linspace(-np.pi, np.pi, 721)[:-1]  # one period, endpoint excluded
    shift = np.linspace(-0.06, 0.06, 601)
    grid = np.stack(np.meshgrid(angle, shift, indexing="ij"), axis=-1).reshape(-1, 2)
    density = np.exp(kde.log_density(conditioned, grid))
    cell = (angle[1] - angle[0]) * (shift[1] - shift[0])
    assert density.sum() * cell == pytest.approx(1.0, abs=1e-3)


def test_density_integrates_to_one_on_a_1d_slice():
    """One kernel: the density along yaw (others at the centre) integrates to the other factors."""
    Y = np.array([[0.0, 0.0, 3.0, 0.0, 0.0, 0.0]])
    kde = ConditionalKDE(x_bandwidth=1.0, prior_distance=np.inf, y_bandwidth=Y_BANDWIDTH).fit(np.zeros((1, 1)), Y)
    conditioned = kde.condition(np.zeros(1))
    candidates = np.zeros((2000, 6))
    candidates[:, 2] = np.linspace(-np.pi, np.pi, 2001)[:-1]
    slice_integral = np.exp(kde.log_density(conditioned, candidates)).sum() * (2 * np.pi / 2000)
    other_factors = np.prod(1 / (np.sqrt(2 * np.pi) * np.delete(Y_BANDWIDTH, 2)))
    assert slice_integral / other_factors == pytest.approx(1.0, abs=1e-6)


# --- robustness --------------------------------------------------------------


def test_far_candidates_and_far_queries_stay_finite():
    X, Y = tiny_set()
    kde = fitted(X, Y, n_neighbours=4, floor_distance=8.0)
    conditioned = kde.condition(np.array([1e4, -1e4]))  # far from every training point
    assert np.all(np.isfinite(conditioned.log_weights))
    assert conditioned.weights.sum() == pytest.approx(1.0)
    far = np.full((2, 6), 1e6)
    values = kde.log_density(conditioned, far)
    np.testing.assert_array_equal(values, kde.log_floor_)
    assert kde.log_density(conditioned, Y[:1])[0] >= kde.log_floor_


def test_floor_is_one_kernel_at_floor_distance():
    kde = ConditionalKDE(x_bandwidth=1.0, y_bandwidth=Y_BANDWIDTH, floor_distance=3.0)
    conditioned = kde.fit(np.zeros((1, 1)), np.zeros((1, 6))).condition(np.zeros(1))
    centre, inside, outside = np.zeros((1, 6)), np.zeros((1, 6)), np.zeros((1, 6))
    inside[0, 4], outside[0, 4] = 2.9 * Y_BANDWIDTH[4], 3.1 * Y_BANDWIDTH[4]
    peak = kde.log_density(conditioned, centre)[0]
    assert kde.log_density(conditioned, inside)[0] == pytest.approx(peak - 0.5 * 2.9**2)
    assert kde.log_density(conditioned, outside)[0] == pytest.approx(peak - 0.5 * 3.0**2)


# --- sampling ----------------------------------------------------------------


def test_samples_follow_the_weighted_neighbours():
    X, Y = tiny_set(n=30, seed=2)
    kde = ConditionalKDE(x_bandwidth=X_BANDWIDTH, y_bandwidth=1e-6, n_neighbours=6).fit(X, Y)
    conditioned = kde.condition(np.array([0.1, -0.2]))
    draws = kde.sample(conditioned, 20_000, rng=3)
    nearest = np.argmin(np.abs(draws[:, None, :] - conditioned.outcomes[None]).sum(axis=-1), axis=1)
    frequencies = np.bincount(nearest, minlength=6) / len(draws)
    np.testing.assert_allclose(frequencies, conditioned.weights, atol=0.012)  # ~3.5 binomial sd


def test_sample_noise_has_the_kernel_bandwidth_and_wraps_angles():
    Y = np.array([[0.0, 0.0, np.pi - 0.01, 0.0, 0.0, 0.0]])
    kde = ConditionalKDE(x_bandwidth=1.0, prior_distance=np.inf, y_bandwidth=Y_BANDWIDTH).fit(np.zeros((1, 1)), Y)
    draws = kde.sample(kde.condition(np.zeros(1)), 20_000, rng=np.random.default_rng(5))
    assert np.all((draws[:, :3] > -np.pi) & (draws[:, :3] <= np.pi))
    assert np.mean(draws[:, 2] < 0) > 0.4  # about half the yaw draws wrapped past pi
    offsets = draws - Y
    offsets[:, :3] = wrap_angle(offsets[:, :3])
    np.testing.assert_allclose(np.std(offsets, axis=0), Y_BANDWIDTH, rtol=0.03)


def test_sample_is_deterministic_with_a_seed():
    X, Y = tiny_set()
    kde = fitted(X, Y, n_neighbours=4)
    conditioned = kde.condition(np.zeros(2))
    first, again = kde.sample(conditioned, 10, rng=9), kde.sample(conditioned, 10, rng=9)
    np.testing.assert_array_equal(first, again)


# --- API ---------------------------------------------------------------------


def test_sklearn_parameters_are_stored_unchanged():
    params = dict(
        x_bandwidth=[0.1, 0.2], y_bandwidth=0.5, n_neighbours=5, angle_dims=(2,), floor_distance=4.0,
        prior_distance=2.0, prior_width=3.0,
    )
    kde = ConditionalKDE(**params)
    assert kde.get_params() == params
    assert clone(kde).get_params() == params
    kde.fit(*tiny_set())
    assert kde.get_params() == params
    np.testing.assert_array_equal(kde.y_bandwidth_, np.full(6, 0.5))


@pytest.mark.parametrize(
    "params",
    [
        dict(y_bandwidth=[0.1, 0.2]),
        dict(x_bandwidth=-1.0),
        dict(y_bandwidth=0.0),
        dict(angle_dims=(6,)),
    ],
)
def test_bad_parameters_are_rejected_at_fit(params):
    with pytest.raises(ValueError):
        ConditionalKDE(**params).fit(*tiny_set())


def test_condition_rejects_a_wrong_shape():
    kde = fitted(*tiny_set())
    with pytest.raises(ValueError):
        kde.condition(np.zeros(3))


@settings(max_examples=100, deadline=None)
@given(st.floats(-50.0, 50.0))
def test_wrap_angle_lands_in_half_open_interval(angle):
    wrapped = wrap_angle(np.array(angle))
    assert -np.pi < wrapped <= np.pi
    assert np.cos(wrapped) == pytest.approx(np.cos(angle), abs=1e-9)
    assert np.sin(wrapped) == pytest.approx(np.sin(angle), abs=1e-9)


# --- stacks and held-out likelihood -------------------------------------------


def test_a_stack_of_two_experts_matches_each_alone():
    """Conditionals of experts with different kernels, concatenated, judge as each would alone."""
    X, Y = tiny_set(n=20)
    narrow, wide = fitted(X, Y, n_neighbours=5), fitted(X, Y, n_neighbours=5, y_bandwidth=2 * Y_BANDWIDTH)
    first, second = narrow.condition(X[0]), wide.condition(X[:2])
    candidates = np.random.default_rng(1).normal(0, 0.5, size=(3, 4, 6))
    stacked = log_density(concatenate([first, second]), candidates)
    np.testing.assert_allclose(stacked[0], narrow.log_density(first, candidates[0]))
    np.testing.assert_allclose(stacked[1:], wide.log_density(second, candidates[1:]))


def test_score_is_the_mean_log_density_of_the_pairs():
    X, Y = tiny_set(n=30)
    kde = fitted(X[:20], Y[:20], n_neighbours=4)
    each = [kde.log_density(kde.condition(x), y[None])[0] for x, y in zip(X[20:], Y[20:])]
    assert kde.score(X[20:], Y[20:]) == pytest.approx(np.mean(each))


def test_grid_search_by_held_out_likelihood_prefers_a_bandwidth_near_the_noise():
    """y = sin(x) + N(0, 0.1²): of 0.01, 0.07 and 0.5 the middle one fits held-out data best."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-3, 3, size=(2000, 1))
    Y = np.sin(X) + rng.normal(0, 0.1, size=X.shape)
    search = GridSearchCV(ConditionalKDE(x_bandwidth=0.05, angle_dims=()),
                          {"y_bandwidth": [0.01, 0.07, 0.5]}, cv=KFold(4, shuffle=True, random_state=0)).fit(X, Y)
    assert search.best_params_["y_bandwidth"] == 0.07


def test_a_small_training_set_pads_to_the_neighbour_count_and_still_stacks():
    X, Y = tiny_set(n=3)
    small = fitted(X, Y, n_neighbours=5)
    conditioned = small.condition(X[0])
    assert conditioned.outcomes.shape == (5, 6) and np.isneginf(conditioned.log_weights).sum() == 2
    y = Y[:1] + 0.01
    expected = slow_log_density(X, Y, X[0], y[0], X_BANDWIDTH, Y_BANDWIDTH, k=3)
    assert small.log_density(conditioned, y)[0] == pytest.approx(expected)
    big = fitted(*tiny_set(n=10), n_neighbours=5)
    stacked = concatenate([conditioned, big.condition(X[0])])
    assert log_density(stacked, np.stack([y, y]))[0, 0] == pytest.approx(expected)


def test_an_infinite_bandwidth_leaves_the_marginal_density_of_the_other_dimensions():
    """What the shape experts rely on: flat along the outcomes they have nothing to say about."""
    rng = np.random.default_rng(4)
    X, Y = rng.normal(size=(30, 2)), rng.normal(0.0, 0.02, size=(30, 2))
    both = ConditionalKDE(x_bandwidth=X_BANDWIDTH, y_bandwidth=[0.01, np.inf], angle_dims=()).fit(X, Y)
    first = ConditionalKDE(x_bandwidth=X_BANDWIDTH, y_bandwidth=[0.01], angle_dims=()).fit(X, Y[:, :1])
    candidates = np.column_stack([rng.normal(0.0, 0.03, 8), rng.normal(0.0, 5.0, 8)])
    for x in X[:3] + 0.1:
        np.testing.assert_allclose(both.log_density(both.condition(x), candidates),
                                   first.log_density(first.condition(x), candidates[:, :1]))
    with pytest.raises(ValueError, match="infinite bandwidth"):
        both.sample(both.condition(X[0]), 3, rng=0)
