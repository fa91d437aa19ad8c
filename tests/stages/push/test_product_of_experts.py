"""Tests for stages.push.product_of_experts: the maximiser on products with known maxima."""

import numpy as np
import pytest
from scipy.special import logsumexp

from stages.push.kde_expert import ConditionalKDE
from stages.push.product_of_experts import DEFAULT_POPSIZE, _initial_population, bounds_around, maximise_product

BANDWIDTH = np.array([0.01, 0.01, 0.01, 0.001, 0.001, 0.001])  # per-step motion scales, rad and m


def gaussian(mean, sd):
    """Log density (up to a constant) of an axis-aligned Gaussian, vectorised over rows."""
    return lambda Y: -0.5 * np.sum(((Y - mean) / sd) ** 2, axis=1)


def two_gaussians(seed):
    rng = np.random.default_rng(seed)
    means = rng.normal(size=(2, 6)) * 2 * BANDWIDTH
    sds = rng.uniform(1, 3, size=(2, 6)) * BANDWIDTH
    return means, sds


@pytest.mark.parametrize("seed", range(8))
def test_product_of_two_gaussians_peaks_at_the_precision_weighted_mean(seed):
    """With the default (time-budgeted) settings every coordinate is within 0.6 product sd on
    these seeds (median 0.37 over 40 seeds)."""
    means, sds = two_gaussians(seed)
    precision = 1 / sds**2
    expected = np.sum(precision * means, axis=0) / precision.sum(axis=0)
    product_sd = 1 / np.sqrt(precision.sum(axis=0))
    bounds = bounds_around([means - 2 * sds, means + 2 * sds], BANDWIDTH)
    experts = [gaussian(m, s) for m, s in zip(means, sds)]
    best, value = maximise_product(experts, bounds, initial=means, rng=seed)
    assert np.max(np.abs(best - expected) / product_sd) < 0.6
    assert value == pytest.approx(sum(e(best[None])[0] for e in experts))


def bimodal(modes, sd, log_mix):
    """Log density of a two-component Gaussian mixture with mixing log weights ``log_mix``."""

    def log_density(Y):
        terms = [w + gaussian(m, sd)(Y) for w, m in zip(log_mix, modes)]
        return logsumexp(np.stack(terms), axis=0)

    return log_density


def test_a_veto_expert_removes_the_stronger_mode():
    """As the local expert vetoes penetration (paper Fig. 4): the weaker, allowed mode wins."""
    sd = BANDWIDTH
    down, up = np.zeros(6), np.zeros(6)
    down[5], up[5] = -0.004, 0.004  # z displacement: into the table or up
    down[3] = up[3] = 0.003
    global_expert = bimodal([down, up], sd, np.log([0.8, 0.2]))

    def no_penetration(Y):
        return np.where(Y[:, 5] < -0.001, -30.0, 0.0)

    bounds = bounds_around([down, up], sd)
    alone, _ = maximise_product([global_expert], bounds, initial=[down, up], rng=0)
    vetoed, _ = maximise_product([global_expert, no_penetration], bounds, initial=[down, up], rng=0)
    assert np.all(np.abs(alone - down) < 0.5 * sd)
    assert np.all(np.abs(vetoed - up) < 0.5 * sd)


def test_veto_works_without_initial_guesses():
    """The Latin-hypercube part of the population finds the allowed mode on its own."""
    down, up = np.zeros(6), np.zeros(6)
    down[5], up[5] = -0.004, 0.004
    global_expert = bimodal([down, up], BANDWIDTH, np.log([0.8, 0.2]))

    def no_penetration(Y):
        return np.where(Y[:, 5] < -0.001, -30.0, 0.0)

    bounds = bounds_around([down, up], BANDWIDTH)
    best, _ = maximise_product([global_expert, no_penetration], bounds, rng=1, maxiter=30)
    assert np.all(np.abs(best - up) < 0.5 * BANDWIDTH)


def test_kde_experts_combine_through_the_maximiser():
    """Two ConditionalKDE experts that agree on yaw but each pin different displacements."""
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, size=(500, 1))
    first, second = np.zeros((500, 6)), np.zeros((500, 6))
    first[:, 2] = second[:, 2] = 0.05 + rng.normal(0, 0.01, 500)
    first[:, 3], second[:, 3] = 0.002, 0.004
    first[:, 3:] += rng.normal(0, 0.001, (500, 3))
    second[:, 3:] += rng.normal(0, 0.001, (500, 3))
    experts = [ConditionalKDE(0.1, BANDWIDTH).fit(X, Y) for Y in (first, second)]
    conditioned = [e.condition(np.zeros(1)) for e in experts]
    log_densities = [lambda Y, e=e, c=c: e.log_density(c, Y) for e, c in zip(experts, conditioned)]
    modes = [e.mode(c) for e, c in zip(experts, conditioned)]
    bounds = bounds_around([c.outcomes for c in conditioned], BANDWIDTH)
    best, _ = maximise_product(log_densities, bounds, initial=modes, rng=0)
    assert best[2] == pytest.approx(0.05, abs=0.01)
    assert best[3] == pytest.approx(0.003, abs=0.001)  # between the experts' 2 mm and 4 mm


def test_same_seed_same_answer():
    means, sds = two_gaussians(0)
    experts = [gaussian(m, s) for m, s in zip(means, sds)]
    bounds = bounds_around([means - 2 * sds, means + 2 * sds], BANDWIDTH)
    first = maximise_product(experts, bounds, initial=means, rng=42)
    again = maximise_product(experts, bounds, initial=means, rng=42)
    np.testing.assert_array_equal(first[0], again[0])
    assert first[1] == again[1]


def test_never_worse_than_the_best_initial_guess():
    """A needle the random population cannot find: the guess placed on it must survive."""
    needle = np.array([0.01, -0.02, 0.03, 0.001, 0.002, -0.001])
    experts = [gaussian(needle, 1e-6), gaussian(np.zeros(6), 1.0)]
    guesses = np.stack([np.zeros(6), needle])
    best, value = maximise_product(experts, np.tile([-1.0, 1.0], (6, 1)), guesses, rng=0, maxiter=2)
    assert value >= np.max(sum(e(guesses) for e in experts)) - 1e-12
    np.testing.assert_allclose(best, needle, atol=1e-5)


def test_experts_get_whole_populations_as_rows():
    """scipy's vectorised convention is (6, P) columns; the experts must see (P, 6) rows."""
    shapes = []

    def recording_expert(Y):
        shapes.append(Y.shape)
        return -np.sum(Y**2, axis=1)

    maximise_product([recording_expert], np.tile([-1.0, 1.0], (6, 1)), rng=0, maxiter=3)
    assert set(shapes) == {(DEFAULT_POPSIZE * 6, 6)}
    assert len(shapes) == 4  # the initial population and three generations


def test_bounds_cover_every_expert_widened_and_angles_clipped():
    outcomes = [[[0.1, 0.0, 3.13, 0.01, 0.0, 0.0]], [[-0.1, 0.2, 3.0, -0.02, 0.0, 0.0]]]
    bounds = bounds_around(outcomes, BANDWIDTH, widen=3.0)
    np.testing.assert_allclose(bounds[:, 0], [-0.13, -0.03, 2.97, -0.023, -0.003, -0.003])
    np.testing.assert_allclose(bounds[:, 1], [0.13, 0.23, np.pi, 0.013, 0.003, 0.003])


def test_initial_population_keeps_guesses_and_fills_each_stratum_once():
    """Up to half the members are the guesses (clipped to the box); the rest form a Latin
    hypercube: along every dimension, each of the n equal slices of the box holds one member."""
    bounds = np.array([[-1.0, 1.0], [0.0, 2.0], [-0.5, 0.5], [0.0, 1.0], [-3.0, -1.0], [0.0, 10.0]])
    guesses = np.array([[0.5, 1.0, 0.0, 0.5, -2.0, 5.0], [9.0, 1.0, 0.0, 0.5, -2.0, 5.0]])
    population = _initial_population(bounds, guesses, 4, np.random.default_rng(3))
    assert population.shape == (24, 6)
    np.testing.assert_array_equal(population[0], guesses[0])
    assert population[1, 0] == 1.0  # clipped
    rest = (population[2:] - bounds[:, 0]) / (bounds[:, 1] - bounds[:, 0])
    for dim in range(6):
        assert sorted(np.floor(rest[:, dim] * 22).astype(int)) == list(range(22))
