"""Most probable one-step object motion under a product of experts, by differential evolution.

Kopicki et al. predict the motion ``T^{B_t,B_{t+1}}`` of a pushed object, encoded as
``(roll, pitch, yaw, x, y, z)``, as the argmax of
``P_global(.) * P_local(.) * prod_k P_shape,k(.)`` and maximise that product with
differential evolution. The product is multimodal (one expert may "veto" one mode
of another, e.g. the local expert ruling out motions into the table), so a global,
derivative-free optimiser is used. This module is written by hand on top of
`scipy.optimize.differential_evolution` because no library offers products of
conditional KDEs over rigid motions.

It is deliberately generic: each expert is a callable mapping a ``(P, 6)`` batch of
candidate motions to ``(P,)`` log densities. The experts' conditioning and the
frame algebra (similarity transforms) that re-expresses a candidate object motion
in each expert's frame live in the callables, written elsewhere.

Speed: the whole population is evaluated in one vectorised call per generation, and the budget
is small, since a 150-step prediction has about a second. The default (``popsize=2``, i.e. 12
members, ``maxiter=10``, fixed mutation 0.5) is the knee of `dexter bench push-poe`'s curve of the
forward models' open-loop error against the budget: larger populations find the maximum of a
product of two 6-D Gaussians more exactly (to a median 0.25 of the product's standard deviation
per coordinate at ``popsize=4``, against 0.37 here) but do not predict pushes better.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import differential_evolution

LogDensity = Callable[[np.ndarray], np.ndarray]

DEFAULT_POPSIZE = 2
DEFAULT_MAXITER = 10
DEFAULT_MUTATION = 0.5
DEFAULT_TOL = 0.0
DEFAULT_ATOL = 1e-3


def maximise_product(
    log_densities: Sequence[LogDensity],
    bounds: ArrayLike,
    initial: ArrayLike | None = None,
    rng: np.random.Generator | int | None = None,
    popsize: int = DEFAULT_POPSIZE,
    maxiter: int = DEFAULT_MAXITER,
    mutation: float | tuple[float, float] = DEFAULT_MUTATION,
    tol: float = DEFAULT_TOL,
    atol: float = DEFAULT_ATOL,
) -> tuple[np.ndarray, float]:
    """Maximises the sum of the experts' log densities (the log of their product).

    Args:
        log_densities: one callable per expert, ``(P, n) -> (P,)`` log densities.
        bounds: ``(n, 2)`` lower and upper bound per dimension, e.g. from
            `bounds_around`.
        initial: ``(m, n)`` guesses placed in the initial population (e.g. the
            experts' modes), most important first; the rest of the population is
            Latin-hypercube points so that modes no guess is near are still found.
            At most half the population is guesses; they are clipped to the bounds.
        rng: seed or generator; the same seed gives the same answer.
        popsize: population size per dimension (``popsize * n`` members).
        maxiter: maximum number of generations; in the few that a step affords this,
            not the tolerance, usually ends the search.
        mutation: differential weight, or a ``(min, max)`` range to dither over.
            A fixed, smallish weight converges fastest in the few generations the
            time budget allows; scipy's dithered default ``(0.5, 1)`` explores more
            but needed ~1.7x the generations for the same accuracy on products of
            Gaussians.
        tol: relative tolerance on the spread of the population's log products.
        atol: absolute tolerance [nats] on that spread. The relative one alone is
            ill-suited here because log densities have an arbitrary offset.

    Returns:
        The best ``(n,)`` vector found and its summed log density. Differential
        evolution only ever replaces a member by a better one, so the result is
        never worse than the best initial guess.
    """
    bounds = np.asarray(bounds, dtype=np.float64)
    rng = np.random.default_rng(rng)
    population = _initial_population(bounds, initial, popsize, rng)

    def negative_log_product(candidates: np.ndarray) -> np.ndarray:
        # scipy's vectorised convention: candidates arrive as (n, P), one per column.
        batch = candidates.T
        return -sum(log_density(batch) for log_density in log_densities)

    result = differential_evolution(
        negative_log_product,
        bounds,
        maxiter=maxiter,
        mutation=mutation,
        tol=tol,
        atol=atol,
        init=population,
        rng=rng,
        polish=False,
        vectorized=True,
        updating="deferred",
    )
    return result.x, -float(result.fun)


def bounds_around(
    outcomes: Sequence[ArrayLike],
    bandwidth: ArrayLike,
    widen: float = 3.0,
    angle_dims: Sequence[int] = (0, 1, 2),
) -> np.ndarray:
    """Search bounds: the box of all experts' neighbour outcomes, widened by a few bandwidths.

    The product can only be large where every expert has kernels nearby, and each
    expert's density is negligible beyond a few bandwidths of its kernels, so the
    box around the neighbours' outcomes of all experts, widened by ``widen``
    bandwidths, contains the maximum while keeping the search space small. Angle
    dimensions are clipped to ``[-pi, pi]``: the densities wrap, so nothing lies
    beyond.

    Args:
        outcomes: per expert, ``(k_i, n)`` neighbour outcomes, already expressed as
            candidate object motions (i.e. mapped out of the expert's own frame).
        bandwidth: ``(n,)`` or scalar outcome bandwidth.
        widen: margin, in bandwidths.
        angle_dims: dimensions that are angles [rad].

    Returns:
        ``(n, 2)`` lower and upper bounds.
    """
    stacked = np.concatenate([np.atleast_2d(np.asarray(o, dtype=np.float64)) for o in outcomes])
    margin = widen * np.broadcast_to(np.asarray(bandwidth, dtype=np.float64), stacked.shape[1:])
    bounds = np.stack([stacked.min(axis=0) - margin, stacked.max(axis=0) + margin], axis=1)
    angles = list(angle_dims)
    bounds[angles] = np.clip(bounds[angles], -np.pi, np.pi)
    return bounds


def _initial_population(
    bounds: np.ndarray, initial: ArrayLike | None, popsize: int, rng: np.random.Generator
) -> np.ndarray:
    """The guesses (up to half the population), then Latin-hypercube points filling the box."""
    n_dims = len(bounds)
    size = max(5, popsize * n_dims)  # scipy needs at least 5 members
    guesses = np.empty((0, n_dims)) if initial is None else np.atleast_2d(initial)
    guesses = np.clip(guesses[: size // 2], bounds[:, 0], bounds[:, 1])
    unit = _latin_hypercube(size - len(guesses), n_dims, rng)
    return np.concatenate([guesses, bounds[:, 0] + unit * (bounds[:, 1] - bounds[:, 0])])


def _latin_hypercube(n: int, n_dims: int, rng: np.random.Generator) -> np.ndarray:
    """``(n, n_dims)`` points in the unit cube, each dimension's n equal strata hit once.

    By hand: building scipy's `qmc.LatinHypercube` costs more than ten times this draw, at every step.
    """
    strata = rng.permuted(np.tile(np.arange(n), (n_dims, 1)), axis=1).T
    return (strata + rng.random((n, n_dims))) / n
