"""Conditional kernel density estimates: the "experts" of the push forward models.

Kopicki et al. predict the one-step motion of a pushed object from a product of
conditional densities, each "a variant of Kernel Density Estimation" learned from
observed (conditioning, outcome) pairs. `ConditionalKDE` is that variant, written by
hand because no library offers a conditional KDE whose outcomes are rigid motions:
the outcome is a motion encoded as ``(roll, pitch, yaw, x, y, z)``, whose angle
differences must wrap around, and the estimator must be cheap enough to be
evaluated for a whole differential-evolution population at every step of a
150-step prediction (every expert of a step is judged in one call per generation).

The density is

    p(y | x) = [sum_i K_x(x - x_i) K_y(y - y_i) + eps N(y; mu, S)] / [sum_i K_x(x - x_i) + eps],

with axis-aligned Gaussian kernels of fixed per-dimension bandwidths (the paper
"tuned [them] once by hand and kept [them] constant"), and a prior pseudo-count ``eps``
on a broad Gaussian ``N(y; 0, S)`` with the spread of all training outcomes. The prior is ours,
not the paper's: without it the weights are normalised among the neighbours however
far they are, so an expert asked about a situation it never saw (the global expert
on a push direction absent from training: its nearest training point ~18 bandwidths
away) answers as confidently as on familiar ground and out-votes the experts that do
know (the local contact expert, whose neighbours are a fraction of a bandwidth away).
With the prior, an unsupported expert falls back to "objects move like this in
general", which is what lets the local experts generalise to new pushes and shapes
as the product of experts intends. Centred on no motion, it also pulls the product towards
rest wherever it is all that is left of an expert; a wider prior lets the object move further
per step, but its open-loop predictions drift further (`push-ablation`'s `wide_prior`). Only the ``n_neighbours``
training points nearest to ``x`` in bandwidth-scaled conditioning space carry
weight: with a hundred thousand kernels the far ones contribute little at useful
bandwidths, and dropping them makes the cost independent of the training-set size. A step conditions each
expert once (`ConditionalKDE.condition`) and then evaluates many candidate
outcomes against the few neighbours (`ConditionalKDE.log_density`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator

_TWO_PI = 2.0 * np.pi

# Placeholder bandwidths for per-step object motions: ~0.6 degrees and 1 mm.
_DEFAULT_Y_BANDWIDTH = (0.01, 0.01, 0.01, 0.001, 0.001, 0.001)


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Maps angles [rad] to ``(-pi, pi]``, so that differences across +-pi are short."""
    return angle + _TWO_PI * np.floor((np.pi - angle) / _TWO_PI)


class Conditioned(NamedTuple):
    """A conditional density p(y | x) for one fixed ``x`` (or a stack of them): a weighted set
    of kernels and the prior's share.

    It carries its expert's outcome kernel, so conditionals of different experts can be
    `concatenate`d and judged in one `log_density` call: the product of experts evaluates
    every expert of a step at once, at every optimiser generation.

    Attributes:
        outcomes: ``(..., k, d_y)`` outcomes ``y_i`` of the neighbours of ``x`` (leading axes:
            a stack of conditionals).
        log_weights: ``(..., k)`` log of their normalised weights ``w_i(x)``.
        half_precision: ``(..., d_y)`` 1 / (2 bandwidth²) of the outcome kernel.
        log_norm: ``(...)`` log normaliser of one outcome kernel.
        log_floor: ``(...)`` the floor of the log density (see ``floor_distance``).
        prior_log_weight: ``(...)`` log of the prior's share, eps / (sum_i K_x + eps).
        prior_mean, prior_half_precision: ``(..., d_y)`` the prior Gaussian.
        prior_log_norm: ``(...)`` its log normaliser.
        angle_dims: outcome dimensions that are angles.
    """

    outcomes: np.ndarray
    log_weights: np.ndarray
    half_precision: np.ndarray
    log_norm: np.ndarray
    log_floor: np.ndarray
    prior_log_weight: np.ndarray
    prior_mean: np.ndarray
    prior_half_precision: np.ndarray
    prior_log_norm: np.ndarray
    angle_dims: tuple[int, ...]

    @property
    def weights(self) -> np.ndarray:
        """``(..., k)`` neighbour weights; with the prior's share they sum to 1."""
        return np.exp(self.log_weights)


def concatenate(conditioned: list[Conditioned]) -> Conditioned:
    """One stack of conditionals (each a single one or a stack) with the same neighbour count
    and angle dimensions, possibly of different experts."""
    if len({c.outcomes.shape[-2:] for c in conditioned}) > 1 or len({c.angle_dims for c in conditioned}) > 1:
        raise ValueError("conditionals to concatenate need the same neighbour count, outcome size and angles")

    def join(field: str, tail: int) -> np.ndarray:
        parts = [getattr(c, field) for c in conditioned]
        return np.concatenate([part.reshape(-1, *part.shape[part.ndim - tail:]) for part in parts])

    # Built dimension-major, so that log_density's dimension-major view of it is contiguous.
    outcomes = np.moveaxis(np.ascontiguousarray(np.moveaxis(join("outcomes", 2), -1, 0)), 0, -1)
    return Conditioned(outcomes, join("log_weights", 1), join("half_precision", 1), join("log_norm", 0),
                       join("log_floor", 0), join("prior_log_weight", 0), join("prior_mean", 1),
                       join("prior_half_precision", 1), join("prior_log_norm", 0), conditioned[0].angle_dims)


def log_density(conditioned: Conditioned, Y_candidates: ArrayLike) -> np.ndarray:
    """Log conditional densities of many candidate outcomes at once, floored.

    Args:
        conditioned: one conditional, or a stack of K.
        Y_candidates: ``(P, d_y)`` candidate outcomes; ``(K, P, d_y)`` for a stack, row k
            judged by conditional k.

    Returns:
        ``(P,)`` (or ``(K, P)``) log densities.
    """
    Y_candidates = np.asarray(Y_candidates, dtype=np.float64)
    batch, d_y = conditioned.log_weights.shape[:-1], conditioned.outcomes.shape[-1]
    if Y_candidates.shape[:-2] != batch or Y_candidates.shape[-1] != d_y or Y_candidates.ndim < 2:
        raise ValueError(f"Y_candidates must have shape {(*batch, 'P', d_y)}, got {Y_candidates.shape}")
    # Dimension-major (d_y, ..., P, k) blocks: numpy reduces and broadcasts over a long
    # contiguous trailing axis far faster than over a trailing axis of length 6.
    candidates_t = np.ascontiguousarray(_last_first(Y_candidates))
    outcomes_t = _last_first(conditioned.outcomes)
    diff = candidates_t[..., :, None] - outcomes_t[..., None, :]
    angles = list(conditioned.angle_dims)
    prior_mean_t = _last_first(conditioned.prior_mean)[..., None]
    prior_diff = candidates_t - prior_mean_t
    # Differences of angles within ±pi/2 (every per-step motion) need no wrapping.
    if np.abs(candidates_t[angles]).max(initial=0.0) >= np.pi / 2 or \
            np.abs(outcomes_t[angles]).max(initial=0.0) >= np.pi / 2:
        diff[angles] = wrap_angle(diff[angles])
        prior_diff[angles] = wrap_angle(prior_diff[angles])
    diff *= diff
    diff *= _last_first(conditioned.half_precision)[..., None, None]
    log_terms = conditioned.log_weights[..., None, :] - diff.sum(axis=0)
    log_kernels = _logsumexp_last(log_terms) + conditioned.log_norm[..., None]
    prior_diff *= prior_diff
    prior_diff *= _last_first(conditioned.prior_half_precision)[..., None]
    log_prior = (conditioned.prior_log_weight + conditioned.prior_log_norm)[..., None] - prior_diff.sum(axis=0)
    return np.maximum(np.logaddexp(log_kernels, log_prior), conditioned.log_floor[..., None])


class ConditionalKDE(BaseEstimator):
    """Conditional density p(y | x) ∝ Σ_i K_x(x, x_i) K_y(y, y_i) + eps N(y; 0, S) with Gaussian
    product kernels and a prior pseudo-count (see the module docstring).

    Args:
        x_bandwidth: standard deviation of the conditioning kernel, a scalar or one
            per conditioning dimension (rad for angles, m for displacements). The
            default is a placeholder: each expert's conditioning space needs its own.
        y_bandwidth: standard deviation of the outcome kernel, a scalar or one per
            outcome dimension; the default is a placeholder for per-step motions
            ``(roll, pitch, yaw, x, y, z)``. An infinite bandwidth leaves the density
            flat along that dimension: it is the marginal density of the others, for an
            expert that has nothing to say about that part of the outcome.
        n_neighbours: how many training points nearest to ``x`` (in conditioning
            space scaled by ``x_bandwidth``) form the conditional density; their
            weights are normalised among themselves and the prior. Every conditional
            has exactly this many (padded with weightless copies when the training
            set is smaller), so those of different experts stack.
        angle_dims: outcome dimensions that are angles; their differences wrap to
            ``(-pi, pi]``. The kernel is then a Gaussian on the wrapped difference,
            which is normalised on the circle to within the (negligible) Gaussian
            mass beyond ``pi`` as long as the bandwidth is well below ``pi``.
        floor_distance: the log density never falls below that of one kernel at this
            many bandwidths (Mahalanobis distance) from its centre. Beyond that an
            expert has no opinion rather than an ever stronger veto, so that one
            expert whose neighbours are all far from a candidate cannot swamp the
            product, and no candidate ever gets -inf or NaN. ``np.inf`` disables it.
        prior_distance: the prior's pseudo-count ``eps`` is the conditioning weight of one
            training point this many bandwidths from the query, ``exp(-d²/2)``: a query
            with support like that gets half its density from the prior, one with a
            neighbour within a bandwidth almost none. ``np.inf`` disables the prior.
        prior_width: the prior's standard deviation as a multiple of the training outcomes'
            root-mean-square spread.
    """

    def __init__(
        self,
        x_bandwidth: float | ArrayLike = 0.01,
        y_bandwidth: float | ArrayLike = _DEFAULT_Y_BANDWIDTH,
        n_neighbours: int = 32,
        angle_dims: tuple[int, ...] = (0, 1, 2),
        floor_distance: float = 8.0,
        prior_distance: float = 3.0,
        prior_width: float = 1.0,
    ):
        self.x_bandwidth = x_bandwidth
        self.y_bandwidth = y_bandwidth
        self.n_neighbours = n_neighbours
        self.angle_dims = angle_dims
        self.floor_distance = floor_distance
        self.prior_distance = prior_distance
        self.prior_width = prior_width

    def fit(self, X_cond: ArrayLike, Y: ArrayLike) -> ConditionalKDE:
        """Stores the training pairs and indexes their scaled conditioning vectors.

        Args:
            X_cond: ``(N, d)`` conditioning vectors ``x_i``.
            Y: ``(N, d_y)`` outcomes ``y_i``, e.g. ``(roll, pitch, yaw, x, y, z)``.

        Returns:
            self.
        """
        X_cond, Y = _as_2d(X_cond, "X_cond"), _as_2d(Y, "Y")
        if len(X_cond) != len(Y) or len(Y) == 0:
            raise ValueError(f"need N >= 1 matching rows, got {len(X_cond)} and {len(Y)}")
        self.n_features_in_ = X_cond.shape[1]
        self.x_bandwidth_ = _bandwidths(self.x_bandwidth, self.n_features_in_, "x_bandwidth")
        self.y_bandwidth_ = _bandwidths(self.y_bandwidth, Y.shape[1], "y_bandwidth")
        self.angle_dims_ = _angle_dims(self.angle_dims, Y.shape[1])
        self.tree_ = cKDTree(X_cond / self.x_bandwidth_)
        self.Y_ = Y.copy()
        self.half_precision_ = 0.5 / self.y_bandwidth_**2
        judged = np.isfinite(self.y_bandwidth_)
        self.log_norm_ = -np.sum(np.log(self.y_bandwidth_[judged])) - 0.5 * judged.sum() * np.log(_TWO_PI)
        self.log_floor_ = self.log_norm_ - 0.5 * self.floor_distance**2
        # The prior: no motion, with `prior_width` times the root-mean-square spread of all
        # outcomes (never narrower than one kernel). Not their mean, which carries the training
        # pushes' direction.
        if not self.prior_width > 0:
            raise ValueError(f"prior_width must be positive, got {self.prior_width}")
        self.prior_mean_ = np.zeros(Y.shape[1])
        prior_sd = np.maximum(self.prior_width * np.sqrt(np.mean(Y**2, axis=0)), self.y_bandwidth_)
        self.prior_half_precision_ = 0.5 / prior_sd**2
        self.prior_log_norm_ = -np.sum(np.log(prior_sd[judged])) - 0.5 * judged.sum() * np.log(_TWO_PI)
        self.log_prior_count_ = -0.5 * self.prior_distance**2
        return self

    def condition(self, x: ArrayLike) -> Conditioned:
        """Fixes the conditioning vector: finds its neighbours and their normalised weights.

        Weights are normalised in log space together with the prior's pseudo-count, so a
        query far from every training point gets its density from the prior (or, with the
        prior disabled, from its nearest neighbours) instead of 0/0.

        Args:
            x: ``(d,)`` conditioning vector, or ``(M, d)`` for a stack of M conditionals.
        """
        x = np.asarray(x, dtype=np.float64)
        if x.shape[-1:] != (self.n_features_in_,) or x.ndim > 2:
            raise ValueError(f"x must have shape ({self.n_features_in_},) or (M, {self.n_features_in_}), "
                             f"got {x.shape}")
        k = min(self.n_neighbours, len(self.Y_))
        distance, index = self.tree_.query(x / self.x_bandwidth_, k=[*range(1, k + 1)])
        log_kx = -0.5 * distance**2
        if k < self.n_neighbours:  # pad with weightless copies of the nearest
            pad = [(0, 0)] * (x.ndim - 1) + [(0, self.n_neighbours - k)]
            index = np.pad(index, pad, mode="edge")
            log_kx = np.pad(log_kx, pad, constant_values=-np.inf)
        log_total = np.logaddexp(_logsumexp_last(log_kx), self.log_prior_count_)
        log_weights = log_kx - log_total[..., None]
        # Built dimension-major, so that log_density's dimension-major view of it is contiguous.
        outcomes = np.moveaxis(np.ascontiguousarray(np.moveaxis(self.Y_[index], -1, 0)), 0, -1)
        batch, d_y = x.shape[:-1], len(self.y_bandwidth_)
        return Conditioned(outcomes, log_weights, np.broadcast_to(self.half_precision_, (*batch, d_y)),
                           np.full(batch, self.log_norm_), np.full(batch, self.log_floor_),
                           self.log_prior_count_ - log_total, np.broadcast_to(self.prior_mean_, (*batch, d_y)),
                           np.broadcast_to(self.prior_half_precision_, (*batch, d_y)),
                           np.full(batch, self.prior_log_norm_), tuple(int(d) for d in self.angle_dims_))

    def score(self, X_cond: ArrayLike, Y: ArrayLike) -> float:
        """Mean log conditional density of held-out pairs, log p(y_j | x_j).

        What scikit-learn's model selection maximises, so `GridSearchCV` can choose bandwidths
        by held-out likelihood (grouped by trial, since the steps of one push are not
        independent).
        """
        X_cond, Y = _as_2d(X_cond, "X_cond"), _as_2d(Y, "Y")
        if len(Y) == 0 or len(X_cond) != len(Y):
            raise ValueError(f"need N >= 1 matching rows, got {len(X_cond)} and {len(Y)}")
        total = 0.0
        for start in range(0, len(Y), 4096):  # bounded memory: (4096, k, d_y) neighbour outcomes
            chunk = slice(start, start + 4096)
            total += self.log_density(self.condition(X_cond[chunk]), Y[chunk, None, :]).sum()
        return total / len(Y)

    def log_density(self, conditioned: Conditioned, Y_candidates: ArrayLike) -> np.ndarray:
        """Log conditional densities of many candidate outcomes at once (see `log_density`)."""
        return log_density(conditioned, Y_candidates)

    def mode(self, conditioned: Conditioned) -> np.ndarray:
        """The neighbour outcome of highest conditional density: a cheap initial guess.

        Evaluating the density only at the kernel centres costs ``k x k`` kernel
        evaluations and usually lands in the basin of the highest mode, which the
        optimiser then refines.
        """
        outcomes = conditioned.outcomes
        return outcomes[np.argmax(self.log_density(conditioned, outcomes))].copy()

    def sample(
        self, conditioned: Conditioned, n: int, rng: np.random.Generator | int | None = None
    ) -> np.ndarray:
        """Draws ``(..., n, d_y)`` outcomes, ``n`` per conditional of a stack: a neighbour by weight
        plus Gaussian kernel noise, or, with the prior's share, a draw from the prior. Angle
        dimensions are wrapped to ``(-pi, pi]``.

        Raises:
            ValueError: the density is flat along some dimension (an infinite bandwidth), so
                there is nothing to draw there.
        """
        if not np.all(np.isfinite(self.y_bandwidth_)):
            raise ValueError(f"cannot sample outcomes along dimensions of infinite bandwidth {self.y_bandwidth_}")
        rng = np.random.default_rng(rng)
        batch, (k, d_y) = conditioned.log_weights.shape[:-1], conditioned.outcomes.shape[-2:]
        shares = np.concatenate([conditioned.weights, np.exp(conditioned.prior_log_weight)[..., None]], axis=-1)
        cumulative = np.cumsum(shares / shares.sum(axis=-1, keepdims=True), axis=-1)
        index = np.minimum((cumulative[..., None, :] < rng.random((*batch, n))[..., None]).sum(axis=-1), k)
        from_prior = (index == k)[..., None]
        neighbours = np.take_along_axis(conditioned.outcomes, np.minimum(index, k - 1)[..., None], axis=-2)
        centres = np.where(from_prior, self.prior_mean_, neighbours)
        spread = np.where(from_prior, np.sqrt(0.5 / self.prior_half_precision_), self.y_bandwidth_)
        draws = centres + rng.normal(size=(*batch, n, d_y)) * spread
        draws[..., self.angle_dims_] = wrap_angle(draws[..., self.angle_dims_])
        return draws


def _last_first(a: np.ndarray) -> np.ndarray:
    """View with the last axis moved to the front; `np.moveaxis` costs more than the small
    arithmetic it precedes at every optimiser generation."""
    return a.transpose(a.ndim - 1, *range(a.ndim - 1))


def _logsumexp_last(a: np.ndarray) -> np.ndarray:
    """``log(sum(exp(a), axis=-1))`` for finite ``a``, shifted by the maxima for stability.

    Hand-rolled because `scipy.special.logsumexp` costs several times more per
    call on the small arrays evaluated at every optimiser generation.
    """
    top = a.max(axis=-1)
    return np.log(np.exp(a - top[..., None]).sum(axis=-1)) + top


def _as_2d(a: ArrayLike, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 2:
        raise ValueError(f"{name} must be 2-D, got shape {a.shape}")
    return a


def _bandwidths(value: float | ArrayLike, dims: int, name: str) -> np.ndarray:
    """Broadcasts a scalar or per-dimension bandwidth to ``(dims,)``; all must be > 0."""
    value = np.asarray(value, dtype=np.float64)
    if value.ndim > 1 or value.size not in (1, dims):
        raise ValueError(f"{name} must be a scalar or have {dims} entries, got shape {value.shape}")
    bandwidth = np.broadcast_to(value, (dims,)).copy()
    if not np.all(bandwidth > 0):
        raise ValueError(f"{name} must be positive, got {bandwidth}")
    return bandwidth


def _angle_dims(dims: tuple[int, ...], n_dims: int) -> np.ndarray:
    index = np.asarray(dims, dtype=np.intp).reshape(-1)
    if np.any((index < 0) | (index >= n_dims)):
        raise ValueError(f"angle_dims {dims} out of range for {n_dims} outcome dimensions")
    return index
