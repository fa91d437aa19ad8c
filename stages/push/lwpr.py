"""Locally Weighted Projection Regression (LWPR) as a scikit-learn estimator.

LWPR (Vijayakumar, D'Souza & Schaal, "Incremental Online Learning in High Dimensions", Neural
Computation 17, 2005; Vijayakumar & Schaal, ICML 2000) approximates a nonlinear function by a
normalised, activation-weighted blend of local linear models. Each receptive field (RF) k has a
centre c_k and a distance metric D_k = M_kᵀM_k, and is active with the Gaussian kernel

    w_k(x) = exp(-½ (x − c_k)ᵀ D_k (x − c_k)).

Its local model ψ_k(x) = β0 + Σ_r β_r s_r is an incremental, locally weighted partial least squares
(PLS) regression on the mean-zero input x − x̄_k: s_r = u_rᵀ x_r and x_{r+1} = x_r − p_r s_r, with
PLS directions u_r, input loadings p_r and slopes β_r computed from exponentially discounted
sufficient statistics (the paper's incremental PLS table). The forgetting factor λ starts at
`init_lambda` and is annealed towards `final_lambda` by λ ← τλ + (1 − τ)λ_final. A projection is
added once the leave-one-out error of the last one falls below `add_threshold` times that of the
one before. Each D_k follows stochastic gradient descent on the penalised leave-one-out cost

    J = 1/W Σ_i w_i (y_i − ŷ_i)² / (1 − w_i s_iᵀ P s_i)² + γ/n Σ_ij D_ij²,

through its upper-triangular Cholesky factor M, so D stays positive semi-definite. A new RF is
centred on any sample that no RF activates above `w_gen`, and of two RFs both activated above
`w_prune` the one with the larger error is dropped. The prediction is Σ_k w_k ψ_k / Σ_k w_k.
As in the LWPR library, every output dimension has its own, independent set of RFs.

No maintained Python LWPR exists (the reference C/MATLAB library of Klanke, Vijayakumar and Schaal
has only dated bindings), so this is written by hand, following that library's update rules and
numerical safety heuristics. Updates are sequential over samples, but each sample updates the
active RFs of all outputs at once, as rows of stacked NumPy arrays, and `predict` evaluates all
samples against all RFs of an output in a few matrix products.

Simplifications against the paper and the library:

* No meta learning: the metric learning rates `alpha` are fixed per element, except that a
  step larger than a tenth of max|M| is skipped and its rate halved (the library's heuristic).
* ∂J/∂M is the library's stochastic approximation: ∂J1/∂w · ∂w/∂M + (w/W) ∂J2/∂M, where the
  leave-one-out term ∂J1/∂w is tracked by the memory traces H and r instead of the exact sums.
* Pruning drops the RF with the larger leave-one-out error (an RF that is not yet trustworthy
  counts as worst); the library compares the traces of D instead.
* No confidence bounds; inputs and outputs are normalised by mean and standard deviation.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted, validate_data

_W_UPDATE = 0.001  # RFs less active than this are not updated by a sample (the library's cutoff)
_INIT_S2 = 1e-10  # initial Σ w s² of a projection: keeps β = Σ w y s / Σ w s² finite
_PREDICT_BLOCK = 1 << 21  # samples × RFs evaluated at once in `predict`

_PROJ_VECTORS = ("U", "P", "SXresYres", "SSXres")  # (projection, input) per RF
_PROJ_SCALARS = ("beta", "SSs2", "SSYres", "H", "r", "sum_w", "sum_e_cv2", "n_data", "lam")


class _ReceptiveFields:
    """The RFs of all output dimensions, stacked in arrays of shape (n_outputs · capacity, ...).

    Row o · capacity + k holds RF k of output o, for k < count[o]; the flat layout makes gathering
    the active RFs of all outputs one `take` per array. Every RF has the same number of projection
    slots; those beyond its `n_reg` are unused, kept finite, and reset when a projection is added.
    One slot more than any RF uses is kept, so that adding a projection needs no reallocation.
    """

    def __init__(self, n_outputs: int, n_in: int, n_proj: int, diag: bool, init_lambda: float):
        self.n_in = n_in
        self.diag = diag
        self.init_lambda = init_lambda
        self.count = np.zeros(n_outputs, dtype=int)
        self.capacity = 16
        metric = (n_in,) if diag else (n_in, n_in)
        self.tails = {"c": (n_in,), "mean_x": (n_in,), "M": metric, "D": metric, "alpha": metric}
        self.tails |= {name: () for name in ("beta0", "sum_e2", "n_reg", "trust")}
        if diag:
            self.tails |= {"Dc": (n_in,), "cDc": ()}
        self.tails |= {name: (n_proj, n_in) for name in _PROJ_VECTORS}
        self.tails |= {name: (n_proj,) for name in _PROJ_SCALARS}
        self.arrays = {name: self._zeros(name, n_outputs * self.capacity) for name in self.tails}

    @property
    def n_proj(self) -> int:
        return self.tails["beta"][0]

    def _zeros(self, name: str, n_rows: int) -> np.ndarray:
        dtype = {"n_reg": int, "trust": bool}.get(name, float)
        return np.zeros((n_rows,) + self.tails[name], dtype=dtype)

    def row(self, o, k):
        """Row of RF k of output o."""
        return o * self.capacity + k

    def valid(self) -> np.ndarray:
        """(n_outputs, capacity) mask of the slots in use."""
        return np.arange(self.capacity) < self.count[:, None]

    def activations(self, x: np.ndarray) -> np.ndarray:
        """(n_outputs, capacity) kernel activations of every RF for one normalised input."""
        if self.diag:
            # (x − c)ᵀD(x − c) expanded into matrix-vector products, with D·c and cᵀDc kept per RF
            a = self.arrays
            q = np.maximum(a["D"] @ (x * x) - 2.0 * (a["Dc"] @ x) + a["cDc"], 0.0)
        else:
            q = np.sum(np.einsum("kij,kj->ki", self.arrays["M"], x - self.arrays["c"]) ** 2, axis=-1)
        return np.exp(-0.5 * q).reshape(self.count.size, self.capacity) * self.valid()

    def take(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """Copies of the RFs in `rows`, stacked along a new leading axis."""
        return {name: array.take(rows, axis=0) for name, array in self.arrays.items()}

    def put(self, rows: np.ndarray, rf: dict[str, np.ndarray]) -> None:
        for name, array in self.arrays.items():
            array[rows] = rf[name]

    def of_output(self, o: int) -> dict[str, np.ndarray]:
        """Views of the RFs of output o."""
        first = self.row(o, 0)
        return {name: array[first : first + self.count[o]] for name, array in self.arrays.items()}

    def add(self, o: int, rf: dict[str, np.ndarray]) -> None:
        """Append one RF (a stack of one) to output o."""
        if self.count[o] == self.capacity:
            self._double_capacity()
        self.put(np.array([self.row(o, self.count[o])]), rf)
        self.count[o] += 1

    def _double_capacity(self) -> None:
        n_outputs = self.count.size
        for name, array in self.arrays.items():
            per_output = array.reshape((n_outputs, self.capacity) + array.shape[1:])
            grown = np.concatenate([per_output, np.zeros_like(per_output)], axis=1)
            self.arrays[name] = grown.reshape((-1,) + array.shape[1:])
        self.capacity *= 2

    def remove(self, o: int, k: int) -> None:
        """Drop RF k of output o; the last RF of that output moves into its slot."""
        last = self.count[o] - 1
        for array in self.arrays.values():
            array[self.row(o, k)] = array[self.row(o, last)]
        self.count[o] = last

    def keep_spare_projection(self, n_reg: np.ndarray) -> None:
        """Grow the projection slots when an RF (of n_reg, the RFs just updated) uses all of them."""
        if self.n_proj == self.n_in or n_reg.max() < self.n_proj:
            return
        added = self.n_proj
        for name in _PROJ_VECTORS + _PROJ_SCALARS:
            array = self.arrays[name]
            self.arrays[name] = np.concatenate([array, np.zeros_like(array[:, :1])], axis=1)
            self.tails[name] = (added + 1,) + self.tails[name][1:]
        rows = np.arange(self.arrays["c"].shape[0])
        _reset_projections(self.arrays, (rows,), np.full(rows.size, added), self.init_lambda)

    def new(self, x: np.ndarray, n_reg: int, M: np.ndarray, alpha: np.ndarray, beta0: float) -> dict:
        """A fresh RF centred on x, as a stack of one."""
        rf = {name: self._zeros(name, 1) for name in self.tails}
        slots = np.arange(self.n_proj)
        _reset_projections(rf, (np.zeros_like(slots),), slots, self.init_lambda)
        rf["c"][0], rf["alpha"][0] = x, alpha
        rf["n_reg"][0], rf["beta0"][0] = n_reg, beta0
        _set_metric(rf, np.asarray(M)[None], self.diag)
        return rf


def _reset_projections(rf: dict, index: tuple, slots: np.ndarray, init_lambda: float) -> None:
    """Reinitialise projection `slots` of the RFs at `index`: u_r = p_r = e_r, empty statistics."""
    at = (*index, slots)
    for name in ("U", "P"):
        rf[name][at] = 0.0
        rf[name][(*at, slots)] = 1.0
    for name in ("SXresYres", "SSXres", "beta", "SSYres", "H", "r", "sum_e_cv2"):
        rf[name][at] = 0.0
    rf["SSs2"][at] = _INIT_S2
    rf["sum_w"][at] = 1e-10
    rf["n_data"][at] = 1e-10
    rf["lam"][at] = init_lambda


def _set_metric(rf: dict, M: np.ndarray, diag: bool) -> None:
    """Set the stacked Cholesky factors M, diagonal (A, n) or upper-triangular (A, n, n), and D = MᵀM."""
    rf["M"] = M
    if diag:
        rf["D"] = M * M
        rf["Dc"] = rf["D"] * rf["c"]
        rf["cDc"] = np.sum(rf["Dc"] * rf["c"], axis=1)
    else:
        rf["D"] = np.einsum("aki,akj->aij", M, M)


def _per_rf(values: np.ndarray, like: np.ndarray) -> np.ndarray:
    """Reshape one value per RF so that it broadcasts against a per-RF metric array."""
    return values.reshape(values.shape + (1,) * (like.ndim - 1))


def _used(rf: dict) -> np.ndarray:
    """(A, n_proj) mask of the projections each RF uses."""
    return np.arange(rf["beta"].shape[1]) < rf["n_reg"][:, None]


def _n_trusted(rf: dict, n_in: int) -> np.ndarray:
    """Projections that enter predictions: the newest one only after 2·n_in samples (library)."""
    last = rf["n_reg"] - 1
    return rf["n_reg"] - (rf["n_data"][np.arange(last.size), last] <= 2 * n_in)


def _project(x: np.ndarray, U: np.ndarray, P: np.ndarray, used: np.ndarray):
    """PLS projections s (A, R) of mean-zero inputs x (A, n), and the residual input x_r per step."""
    s = np.zeros(U.shape[:2])
    residuals = np.empty(U.shape)
    for r in range(U.shape[1]):
        residuals[:, r] = x
        s[:, r] = np.where(used[:, r], np.einsum("an,an->a", U[:, r], x), 0.0)
        x = x - P[:, r] * s[:, r, None]
    return s, residuals


def _update_means(rf: dict, x: np.ndarray, y: np.ndarray, w: np.ndarray):
    """Discounted weighted means of input and output; β0 is the output mean. Returns x − x̄, y − β0."""
    old = rf["sum_w"][:, 0] * rf["lam"][:, 0]
    total = old + w
    rf["mean_x"] = (old[:, None] * rf["mean_x"] + w[:, None] * x) / total[:, None]
    rf["beta0"] = (old * rf["beta0"] + w * y) / total
    return x - rf["mean_x"], y - rf["beta0"]


def _update_regression(rf: dict, x: np.ndarray, y: np.ndarray, w: np.ndarray, n_in: int):
    """One step of incremental locally weighted PLS on mean-zero (x, y).

    Returns the projections after the update, the leave-one-out residual (the residual before the
    update, of the trusted projections), the residual after the update, and the trusted count.
    """
    lam, used = rf["lam"], _used(rf)
    rows = np.arange(y.size)
    s, residuals = _project(x, rf["U"], rf["P"], used)
    e_cv = y[:, None] - np.cumsum(rf["beta"] * s, axis=1)
    rf["sum_w"] = rf["sum_w"] * lam + w[:, None]
    target = np.concatenate([y[:, None], e_cv[:, :-1]], axis=1)
    # u_r follows Σ w x_r y_r with the slower forgetting 0.9 + 0.1 λ (library)
    sxy = rf["SXresYres"] * (0.9 + 0.1 * lam)[..., None] + (w[:, None] * target)[..., None] * residuals
    rf["SXresYres"] = sxy
    norm = np.sqrt(np.einsum("arn,arn->ar", sxy, sxy))[..., None]
    rf["U"] = np.divide(sxy, norm, out=rf["U"].copy(), where=norm > 1e-12)
    ws = w[:, None] * s
    rf["SSs2"] = np.where(used, lam * rf["SSs2"] + ws * s, rf["SSs2"])
    rf["SSYres"] = lam * rf["SSYres"] + ws * target
    rf["SSXres"] = lam[..., None] * rf["SSXres"] + ws[..., None] * residuals
    rf["beta"] = rf["SSYres"] / rf["SSs2"]
    rf["P"] = rf["SSXres"] / rf["SSs2"][..., None]
    s, _ = _project(x, rf["U"], rf["P"], used)
    n_trusted = _n_trusted(rf, n_in)
    fit = np.concatenate([np.zeros((y.size, 1)), np.cumsum(rf["beta"] * s, axis=1)], axis=1)
    e = y - fit[rows, n_trusted]
    loo = np.concatenate([y[:, None], e_cv], axis=1)[rows, n_trusted]
    ready = rf["n_data"][:, 0] * (1.0 - lam[:, 0]) > 0.1
    last_lam = lam[rows, rf["n_reg"] - 1]
    rf["sum_e2"] = np.where(ready, rf["sum_e2"] * last_lam + w * e**2, rf["sum_e2"])
    rf["sum_e_cv2"] = np.where(ready[:, None], rf["sum_e_cv2"] * lam + w[:, None] * e_cv**2, rf["sum_e_cv2"])
    rf["trust"] |= rf["n_data"][:, 0] > 2 * n_in
    return s, loo, e, n_trusted


def _metric_gradients(M, D, dx, w, penalty, diag):
    """∂w/∂M and ∂J2/∂M (J2 = γ/n Σ D_ij², `penalty` = γ/n) for the Cholesky factor M."""
    if diag:
        return -w[:, None] * M * dx**2, 4.0 * penalty * D * M
    Mdx = np.einsum("aij,aj->ai", M, dx)
    dwdM = np.triu(-w[:, None, None] * Mdx[:, :, None] * dx[:, None, :])
    return dwdM, np.triu(4.0 * penalty * M @ D)


def _update_metric(rf, s, e_cv, e, n_trusted, w, dx, penalty, diag):
    """Gradient step on M against the penalised leave-one-out cost J (the paper's ∂J/∂M)."""
    lam = rf["lam"]
    rows = np.arange(w.size)
    supported = (rf["n_data"] * (1.0 - lam[:, :1]) > 0.1) & _used(rf)
    Ps = np.where(supported, s / rf["SSs2"], 0.0)
    h = w * np.sum(Ps * s, axis=1)
    W = rf["sum_w"][:, 0]
    E = rf["sum_e_cv2"][rows, np.maximum(n_trusted - 1, 0)]
    # transient multiplier (library): damps steps while the cross-validated error still dominates
    transient = np.where(supported[:, 0], np.minimum(1.0, (rf["sum_e2"] / (E + 1e-10)) ** 4), 0.0)
    dJ1dw = (e_cv**2 - E / W - 2.0 * np.sum(Ps * (e[:, None] * rf["H"] + Ps * rf["r"]), axis=1)) / W
    dwdM, dJ2dM = _metric_gradients(rf["M"], rf["D"], dx, w, penalty, diag)
    M = rf["M"]
    step = rf["alpha"] * _per_rf(transient, M) * (_per_rf(w / W, M) * dJ2dM + _per_rf(dJ1dw, M) * dwdM)
    too_big = step > 0.1 * _per_rf(np.abs(M).reshape(w.size, -1).max(axis=1), M)
    rf["alpha"] = np.where(too_big, 0.5 * rf["alpha"], rf["alpha"])
    _set_metric(rf, M - np.where(too_big, 0.0, step), diag)
    gain = (transient / (1.0 - h))[:, None]
    rf["H"] = np.where(supported, lam * rf["H"] + gain * w[:, None] * s * e_cv[:, None], rf["H"])
    rf["r"] = np.where(supported, lam * rf["r"] + gain * ((w * e_cv) ** 2)[:, None] * s**2, rf["r"])


def _add_projections(rf: dict, add_threshold: float, n_in: int, init_lambda: float) -> None:
    """Add a PLS projection where the last one cut the leave-one-out MSE enough, on enough data."""
    n_reg = rf["n_reg"]
    rows = np.arange(n_reg.size)
    last, before = n_reg - 1, np.maximum(n_reg - 2, 0)

    def mse(j):
        return rf["sum_e_cv2"][rows, j] / rf["sum_w"][rows, j] + 1e-10

    n_last = rf["n_data"][rows, last]
    grow = (n_reg >= 2) & (n_reg < n_in) & (mse(last) < add_threshold * mse(before))
    grow &= (n_last > 0.99 * rf["n_data"][:, 0]) & (n_last * (1.0 - rf["lam"][rows, last]) > 0.5)
    idx = np.flatnonzero(grow)
    if idx.size:
        _reset_projections(rf, (idx,), n_reg[idx], init_lambda)
        rf["n_reg"][idx] += 1


def _loo_mse(rf: dict, n_in: int) -> np.ndarray:
    """Weighted leave-one-out MSE of each RF's trusted projections; ∞ while not trustworthy."""
    j = np.maximum(_n_trusted(rf, n_in) - 1, 0)
    rows = np.arange(j.size)
    mse = rf["sum_e_cv2"][rows, j] / rf["sum_w"][rows, j]
    return np.where(rf["trust"], mse, np.inf)


def _slopes(rf: dict, n_in: int) -> np.ndarray:
    """(K, n) gradient of each RF's local model: the PLS recursion applied to the unit vectors."""
    n_trusted = _n_trusted(rf, n_in)
    basis = np.broadcast_to(np.eye(n_in), (n_trusted.size, n_in, n_in)).copy()
    slope = np.zeros((n_trusted.size, n_in))
    for r in range(rf["beta"].shape[1]):
        s = np.einsum("kn,kbn->kb", rf["U"][:, r], basis) * (r < n_trusted)[:, None]
        slope += rf["beta"][:, r, None] * s
        basis -= s[:, :, None] * rf["P"][:, r, None, :]
    return slope


def _sq_distances(X: np.ndarray, rf: dict, diag: bool) -> np.ndarray:
    """(N, K) squared Mahalanobis distances (x − c)ᵀD(x − c)."""
    if diag:
        return np.maximum((X * X) @ rf["D"].T - 2.0 * X @ rf["Dc"].T + rf["cDc"], 0.0)
    Mx = np.einsum("kij,nj->nki", rf["M"], X) - np.einsum("kij,kj->ki", rf["M"], rf["c"])
    return np.sum(Mx**2, axis=-1)


class LWPRRegressor(RegressorMixin, BaseEstimator):  # mixin first, as sklearn's tags require
    """Locally Weighted Projection Regression: incremental, local, PLS-based nonlinear regression.

    Receptive fields are placed where the data are, each learning its own local linear PLS model
    and its own size and shape from the samples that activate it, so the model grows with the
    region the data cover and new data elsewhere do not disturb what was learnt. `fit` makes
    `n_epochs` shuffled passes, because the metrics and projections need many presentations;
    `partial_fit` makes one pass in the given order, for online learning.

    Args:
        init_D: initial distance metric of new RFs in normalised input units (see `norm_in`): a
            scalar times the identity, a vector (diagonal), or a symmetric positive definite
            matrix (full metrics only). Larger means smaller RFs. The library's 25 suits a few
            inputs; with many, start wider (its rule of thumb: fix D with `update_D=False`,
            raise it from small values until the fit is good, then let D adapt).
        init_alpha: learning rate of the distance-metric gradient descent, scalar or per element.
        w_gen: a new RF is centred on a sample that no RF activates above this.
        w_prune: of two RFs both activated above this by a sample, the one with the larger error
            is removed; 1.0 (the library default) disables pruning.
        penalty: γ of the smoothness penalty γ/n Σ D_ij², which favours wider RFs.
        init_lambda, final_lambda, tau_lambda: forgetting factor λ of the sufficient statistics,
            annealed as λ ← τλ + (1 − τ)λ_final from λ_init.
        add_threshold: a PLS projection is added when the leave-one-out MSE ratio of the last two
            projections falls below this.
        n_reg_init: PLS projections a new RF starts with (at most the input dimension); growth
            compares the last two, so an RF that starts with one keeps one.
        diag_only: learn diagonal distance metrics (fast) instead of full ones.
        update_D: learn the distance metrics; if False they stay at `init_D`.
        cutoff: RFs activated at most this much are left out of a prediction.
        n_epochs: passes over the shuffled training data in `fit`.
        max_rfs: cap on the number of RFs per output dimension; None for no cap.
        norm_in: input scales, scalar or per feature (the library's norm_in); None for the
            standard deviations of the first training batch. Set it where a feature barely
            varies in training but matters on its physical scale, since distances are measured
            after the division.
        norm_out: output scales likewise; None for the standard deviations.
        random_state: seed or generator for the shuffling in `fit`.

    Attributes:
        n_receptive_fields_: number of RFs per output dimension.
        n_outputs_: number of output dimensions.
        x_mean_, x_scale_, y_mean_, y_scale_: the input and output normalisation.
        receptive_fields_: the learnt RFs, stacked per output.
    """

    def __init__(
        self,
        init_D=25.0,
        init_alpha=250.0,
        w_gen: float = 0.1,
        w_prune: float = 1.0,
        penalty: float = 1e-6,
        init_lambda: float = 0.999,
        final_lambda: float = 0.99999,
        tau_lambda: float = 0.9999,
        add_threshold: float = 0.5,
        n_reg_init: int = 2,
        diag_only: bool = True,
        update_D: bool = True,
        cutoff: float = 0.001,
        n_epochs: int = 10,
        max_rfs: int | None = None,
        norm_in=None,
        norm_out=None,
        random_state=None,
    ):
        self.init_D = init_D
        self.init_alpha = init_alpha
        self.w_gen = w_gen
        self.w_prune = w_prune
        self.penalty = penalty
        self.init_lambda = init_lambda
        self.final_lambda = final_lambda
        self.tau_lambda = tau_lambda
        self.add_threshold = add_threshold
        self.n_reg_init = n_reg_init
        self.diag_only = diag_only
        self.update_D = update_D
        self.cutoff = cutoff
        self.n_epochs = n_epochs
        self.max_rfs = max_rfs
        self.norm_in = norm_in
        self.norm_out = norm_out
        self.random_state = random_state

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        return tags

    def fit(self, X, y) -> LWPRRegressor:
        """Learn from scratch with `n_epochs` shuffled passes over (X, y).

        Args:
            X: (n_samples, n_features) inputs.
            y: (n_samples,) or (n_samples, n_outputs) targets.
        """
        X, Y = self._validate(X, y, reset=True)
        self._start(X, Y)
        rng = check_random_state(self.random_state)
        Xn, Yn = self._normalise(X, Y)
        for _ in range(self.n_epochs):
            self._learn(Xn, Yn, rng.permutation(len(X)))
        return self

    def partial_fit(self, X, y) -> LWPRRegressor:
        """One pass over (X, y) in the given order; the first call also fixes the normalisation."""
        first = not hasattr(self, "receptive_fields_")
        X, Y = self._validate(X, y, reset=first)
        if first:
            self._start(X, Y)
        elif Y.shape[1] != self.n_outputs_:
            raise ValueError(f"y has {Y.shape[1]} outputs, but this model learns {self.n_outputs_}")
        self._learn(*self._normalise(X, Y), np.arange(len(X)))
        return self

    def predict(self, X) -> np.ndarray:
        """Activation-weighted mean of the local predictions; the nearest RF where none is active.

        Returns:
            (n_samples,) if the model was fitted on 1-D targets, else (n_samples, n_outputs).
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        Xn = (X - self.x_mean_) / self.x_scale_
        Yn = np.column_stack([self._predict_output(Xn, o) for o in range(self.n_outputs_)])
        Y = Yn * self.y_scale_ + self.y_mean_
        return Y[:, 0] if self._y_1d else Y

    def _validate(self, X, y, reset: bool):
        X, y = validate_data(self, X, y, reset=reset, multi_output=True, y_numeric=True, dtype=np.float64)
        if reset:
            self._check_params()
            self._y_1d = y.ndim == 1
        return X, y.reshape(len(y), -1)

    def _check_params(self) -> None:
        checks = {
            "w_gen": 0 <= self.w_gen < 1,
            "w_prune": 0 < self.w_prune,
            "penalty": self.penalty >= 0,
            "init_lambda": 0 < self.init_lambda <= 1,
            "final_lambda": 0 < self.final_lambda <= 1,
            "tau_lambda": 0 <= self.tau_lambda <= 1,
            "add_threshold": self.add_threshold > 0,
            "n_reg_init": int(self.n_reg_init) == self.n_reg_init >= 1,
            "cutoff": self.cutoff >= 0,
            "n_epochs": int(self.n_epochs) == self.n_epochs >= 1,
            "max_rfs": self.max_rfs is None or int(self.max_rfs) == self.max_rfs >= 1,
            "init_alpha": np.all(np.asarray(self.init_alpha) > 0),
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"invalid {name}={getattr(self, name)!r}")

    def _initial_metric(self, n_in: int) -> tuple[np.ndarray, np.ndarray]:
        """Cholesky factor M0 (D0 = M0ᵀM0) and learning rates, in the stored metric layout."""
        D = np.asarray(self.init_D, dtype=float)
        if D.ndim == 0 or D.shape == (n_in,):
            D = np.diag(np.broadcast_to(D, (n_in,)))
        square = D.shape == (n_in, n_in)
        if not square or not np.allclose(D, D.T) or (self.diag_only and np.any(D != np.diag(np.diag(D)))):
            kinds = "a scalar or a vector" if self.diag_only else "a scalar, a vector or a symmetric matrix"
            raise ValueError(f"init_D must be {kinds} for {n_in} inputs")
        try:
            M = np.linalg.cholesky(D).T
        except np.linalg.LinAlgError:
            raise ValueError("init_D must be positive definite") from None
        if self.diag_only:
            M = np.diag(M).copy()
        alpha = np.asarray(self.init_alpha, dtype=float)
        if alpha.ndim and alpha.shape != M.shape:
            raise ValueError(f"init_alpha must be a scalar or of shape {M.shape}")
        return M, np.broadcast_to(alpha, M.shape).copy()

    def _start(self, X: np.ndarray, Y: np.ndarray) -> None:
        self.n_outputs_ = Y.shape[1]
        self.x_mean_, self.x_scale_ = X.mean(axis=0), _scale(X, self.norm_in, "norm_in")
        self.y_mean_, self.y_scale_ = Y.mean(axis=0), _scale(Y, self.norm_out, "norm_out")
        self._M0, self._alpha0 = self._initial_metric(X.shape[1])
        n_proj = min(self.n_reg_init + 1, X.shape[1])
        self.receptive_fields_ = _ReceptiveFields(
            self.n_outputs_, X.shape[1], n_proj, self.diag_only, self.init_lambda
        )
        self.n_receptive_fields_ = [0] * self.n_outputs_

    def _normalise(self, X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return (X - self.x_mean_) / self.x_scale_, (Y - self.y_mean_) / self.y_scale_

    def _learn(self, Xn: np.ndarray, Yn: np.ndarray, order: np.ndarray) -> None:
        for i in order:
            self._update(Xn[i], Yn[i])
        self.n_receptive_fields_ = self.receptive_fields_.count.tolist()
        self._local_models = {}  # the RFs changed: their linear models are recomputed on demand

    def _local_model(self, o: int) -> tuple[np.ndarray, np.ndarray]:
        """(slopes (K, n), offsets (K,)) of output o's RFs. Fixed between fits, so computed once:
        a rollout predicts one sample at a time, and the PLS recursion would dominate each call."""
        if o not in self._local_models:
            rf = self.receptive_fields_.of_output(o)
            slope = _slopes(rf, self.n_features_in_)
            self._local_models[o] = slope, rf["beta0"] - np.einsum("kn,kn->k", slope, rf["mean_x"])
        return self._local_models[o]

    def _update(self, x: np.ndarray, y: np.ndarray) -> None:
        """Learn one normalised sample in every output's RFs, then add or prune RFs."""
        fields = self.receptive_fields_
        w = fields.activations(x)
        rows = np.flatnonzero(w > _W_UPDATE)
        if rows.size:
            rf = fields.take(rows)
            self._update_active(rf, x, y[rows // fields.capacity], w.ravel()[rows])
            fields.put(rows, rf)
            fields.keep_spare_projection(rf["n_reg"])
        self._add_or_prune(w, x, y)

    def _update_active(self, rf: dict, x: np.ndarray, y: np.ndarray, w: np.ndarray) -> None:
        n_in = self.n_features_in_
        xmz, ymz = _update_means(rf, x, y, w)
        s, e_cv, e, n_trusted = _update_regression(rf, xmz, ymz, w, n_in)
        if self.update_D:
            _update_metric(rf, s, e_cv, e, n_trusted, w, x - rf["c"], self.penalty / n_in, self.diag_only)
        _add_projections(rf, self.add_threshold, n_in, self.init_lambda)
        rf["n_data"] = rf["n_data"] * rf["lam"] + 1.0
        rf["lam"] = self.tau_lambda * rf["lam"] + self.final_lambda * (1.0 - self.tau_lambda)

    def _add_or_prune(self, w: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
        """Centre a new RF on x where no RF is active enough, else prune one of two overlapping RFs.

        Activations are those before this sample's update, as in the library. A new RF copies the
        metric of the most active RF if that one is trustworthy and activated above w_gen / 10.
        """
        fields = self.receptive_fields_
        outputs = np.arange(w.shape[0])
        first = np.argmax(w, axis=1)
        w_first = w[outputs, first]
        cap = np.inf if self.max_rfs is None else self.max_rfs
        for o in np.flatnonzero((w_first <= self.w_gen) & (fields.count < cap)):
            fields.add(o, self._new_rf(o, first[o], w_first[o], x, y[o]))
        for o in np.flatnonzero(w_first > max(self.w_gen, self.w_prune)):
            rest = w[o].copy()
            rest[first[o]] = -1.0
            if rest.max() > self.w_prune:
                pair = np.array([first[o], np.argmax(rest)])
                errors = _loo_mse(fields.take(fields.row(o, pair)), self.n_features_in_)
                fields.remove(o, pair[np.argmax(errors)])

    def _new_rf(self, o: int, nearest: int, w_nearest: float, x: np.ndarray, y: float) -> dict:
        fields = self.receptive_fields_
        row = fields.row(o, nearest)
        if w_nearest > 0.1 * self.w_gen and fields.arrays["trust"][row]:
            return fields.new(x, *(fields.arrays[name][row] for name in ("n_reg", "M", "alpha", "beta0")))
        return fields.new(x, min(self.n_reg_init, self.n_features_in_), self._M0, self._alpha0, y)

    def _predict_output(self, X: np.ndarray, o: int) -> np.ndarray:
        """Normalised predictions of output o, in blocks that bound the (samples × RFs) arrays."""
        rf = self.receptive_fields_.of_output(o)
        n_rfs = rf["c"].shape[0]
        slope, offset = self._local_model(o)
        candidates = rf["trust"] if rf["trust"].any() else np.ones(n_rfs, dtype=bool)
        width = n_rfs if self.diag_only else n_rfs * self.n_features_in_
        block = max(1, _PREDICT_BLOCK // width)
        out = np.empty(len(X))
        for start in range(0, len(X), block):
            Xb = X[start : start + block]
            q = _sq_distances(Xb, rf, self.diag_only)
            local = offset + Xb @ slope.T
            w = np.exp(-0.5 * q)
            w = np.where(candidates & (w > self.cutoff), w, 0.0)
            sum_w = w.sum(axis=1)
            nearest = np.argmin(np.where(candidates, q, np.inf), axis=1)
            blended = np.sum(w * local, axis=1) / np.where(sum_w > 0, sum_w, 1.0)
            out[start : start + block] = np.where(sum_w > 0, blended, local[np.arange(len(Xb)), nearest])
        return out


def _scale(A: np.ndarray, given, name: str) -> np.ndarray:
    """Per-column scale: `given` (scalar or per column), else the standard deviation (1 if constant)."""
    if given is None:
        std = A.std(axis=0)
        return np.where(std > 1e-12, std, 1.0)
    scale = np.asarray(given, dtype=float)
    if scale.ndim > 1 or scale.size not in (1, A.shape[1]) or np.any(scale <= 0):
        raise ValueError(f"{name} must be positive, a scalar or one value per column ({A.shape[1]})")
    return np.broadcast_to(scale, A.shape[1:]).copy()
