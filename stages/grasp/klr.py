"""Kernel logistic regression on touch and pose (IROS paper, Eqs. 3–9), written by hand because no
library offers its product kernel.

p(stable | x) = σ(Σ_i v_i K(x_i, x)) with K = K_t · K_g · K_a:
* K_t, an isotropic Gaussian on the z-normalised tactile moments (bandwidth σ_t);
* K_g, a Gaussian on the gripper's position in the object frame (20 mm) times a pair of antipodal
  von Mises–Fisher kernels on its orientation quaternion, cosh(κ o₁·o₂), so that o and −o (the
  same rotation) agree; κ makes a 20° turn cost what one standard deviation does, and the kernel
  is scaled to 1 at equal orientations;
* K_a, a Gaussian on the angle between approach and gravity (σ_a);
K_g and K_a are zero between grasps of different objects: a gripper pose means something only in
its own object's frame (the IROS paper: pose cannot be shared across objects).
The weights minimise −Σ log p(y_i | x_i) + c vᵀKv (Eq. 4) by Newton's method. `features` picks
the kernel: `tactile` (K_t), `pose` (K_g K_a) or `both`.

Inputs are rows of `KLR_COLUMNS` (`GraspData.touch_and_pose`): the 36 moments, the gripper pose
in the object frame (x, y, z, qx, qy, qz, qw), the approach angle and the object's code
(`object_code`); or, for the tactile kernel
alone, any number of tactile values (`tactile_columns`), as a real hand's electrodes give.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import expit
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.multiclass import unique_labels
from sklearn.utils.validation import check_is_fitted, validate_data

from stages.grasp.features import MOMENT_COLUMNS, POSE_COLUMNS

KLR_COLUMNS = (*MOMENT_COLUMNS, *POSE_COLUMNS, "approach_angle", "object_code")
KERNELS = ("tactile", "pose", "both")
_TACTILE = slice(0, len(MOMENT_COLUMNS))
_POSITION = slice(len(MOMENT_COLUMNS), len(MOMENT_COLUMNS) + 3)
_ORIENTATION = slice(len(MOMENT_COLUMNS) + 3, len(MOMENT_COLUMNS) + 7)
_ANGLE = len(MOMENT_COLUMNS) + 7
_OBJECT = len(MOMENT_COLUMNS) + 8


def orientation_concentration(deviation_deg: float) -> float:
    """κ of the antipodal kernel that falls by e^(−1/2) at a turn of `deviation_deg`: quaternions
    of rotations θ apart have |o₁·o₂| = cos(θ/2)."""
    return 0.5 / (1.0 - math.cos(math.radians(deviation_deg) / 2.0))


def orientation_kernel(o1: np.ndarray, o2: np.ndarray, kappa: float) -> np.ndarray:
    """(n, m) cosh(κ o₁·o₂) / cosh(κ) of unit quaternions, computed without overflow."""
    dots = np.abs(np.asarray(o1, dtype=float) @ np.asarray(o2, dtype=float).T)
    return np.exp(kappa * (dots - 1.0)) * (1.0 + np.exp(-2.0 * kappa * dots)) / (1.0 + np.exp(-2.0 * kappa))


def _gaussian(a: np.ndarray, b: np.ndarray, sigma: float) -> np.ndarray:
    squared = (a**2).sum(axis=1)[:, None] + (b**2).sum(axis=1)[None, :] - 2.0 * a @ b.T
    return np.exp(-np.maximum(squared, 0.0) / (2.0 * sigma**2))


class KernelLogisticRegression(ClassifierMixin, BaseEstimator):
    """Stability from touch and pose by kernel logistic regression.

    Args:
        features: ``"tactile"``, ``"pose"`` or ``"both"``: which kernels multiply.
        sigma_t: tactile bandwidth, in standard deviations of the normalised moments.
        sigma_p: position bandwidth, m.
        orientation_deg: orientation deviation of one bandwidth, degrees.
        sigma_a: approach-angle bandwidth, rad.
        c: regularisation constant of Eq. (4).
        max_iter, tol: Newton iterations and the step size (in v) that ends them.
        tactile_columns: with `features="tactile"`, rows of this many tactile values of any sensor
            (a real hand's electrodes, say) instead of `KLR_COLUMNS`; None: `KLR_COLUMNS`.
    """

    def __init__(self, features: str = "both", sigma_t: float = 2.0, sigma_p: float = 0.02,
                 orientation_deg: float = 20.0, sigma_a: float = 0.3, c: float = 0.01, max_iter: int = 50,
                 tol: float = 1e-8, tactile_columns: int | None = None):
        self.features = features
        self.sigma_t = sigma_t
        self.sigma_p = sigma_p
        self.orientation_deg = orientation_deg
        self.sigma_a = sigma_a
        self.c = c
        self.max_iter = max_iter
        self.tol = tol
        self.tactile_columns = tactile_columns

    def fit(self, X, y) -> KernelLogisticRegression:
        if self.features not in KERNELS:
            raise ValueError(f"features must be one of {KERNELS}, got {self.features!r}")
        X, y = validate_data(self, X, y)
        self._check_width(X)
        self.classes_ = unique_labels(y)
        if len(self.classes_) != 2:
            raise ValueError(f"needs two classes, got {len(self.classes_)}")
        target = (y == self.classes_[1]).astype(float)
        self.mean_ = X[:, self._tactile()].mean(axis=0)
        self.scale_ = X[:, self._tactile()].std(axis=0)
        self.scale_[self.scale_ == 0.0] = 1.0
        self.X_ = X
        K = self._kernel(X, X)
        self.dual_coef_, self.n_iter_ = newton_klr(K, target, self.c, self.max_iter, self.tol)
        return self

    def decision_function(self, X) -> np.ndarray:
        """(N,) Σ_i v_i K(x_i, x): the log-odds of the second class."""
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        return self._kernel(X, self.X_) @ self.dual_coef_

    def predict_proba(self, X) -> np.ndarray:
        stable = expit(self.decision_function(X))
        return np.column_stack([1.0 - stable, stable])

    def predict(self, X) -> np.ndarray:
        return self.classes_[(self.decision_function(X) > 0.0).astype(int)]

    def _tactile(self) -> slice:
        return _TACTILE if self.tactile_columns is None else slice(0, self.tactile_columns)

    def _check_width(self, X: np.ndarray) -> None:
        if self.tactile_columns is not None:
            if self.features != "tactile":
                raise ValueError(f"tactile_columns needs features='tactile', got {self.features!r}")
            if X.shape[1] != self.tactile_columns:
                raise ValueError(f"X must have tactile_columns={self.tactile_columns} columns, got {X.shape[1]}")
        elif X.shape[1] != len(KLR_COLUMNS):
            raise ValueError(f"X must have the {len(KLR_COLUMNS)} columns of KLR_COLUMNS, got {X.shape[1]}")

    def _kernel(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        K = np.ones((len(A), len(B)))
        if self.features in ("tactile", "both"):
            tactile = self._tactile()
            K *= _gaussian((A[:, tactile] - self.mean_) / self.scale_, (B[:, tactile] - self.mean_) / self.scale_,
                           self.sigma_t)
        if self.features in ("pose", "both"):
            K *= _gaussian(A[:, _POSITION], B[:, _POSITION], self.sigma_p)
            K *= orientation_kernel(_unit(A[:, _ORIENTATION]), _unit(B[:, _ORIENTATION]),
                                    orientation_concentration(self.orientation_deg))
            K *= _gaussian(A[:, [_ANGLE]], B[:, [_ANGLE]], self.sigma_a)
            K *= A[:, [_OBJECT]] == B[:, _OBJECT][None, :]
        return K


def newton_klr(K: np.ndarray, y: np.ndarray, c: float, max_iter: int = 50, tol: float = 1e-8) -> tuple[np.ndarray, int]:
    """The weights v minimising −Σ log p(y_i | f_i) + c vᵀKv with f = Kv, by Newton's method.

    The gradient is K[(μ − y) + 2cv] and the Hessian K(WK + 2cI) with μ = σ(f), W = diag(μ(1 − μ));
    the common factor K cancels from the Newton step, which is (WK + 2cI)⁻¹[(μ − y) + 2cv], halved
    until the objective falls.

    Returns:
        v and the iterations taken.
    """
    n = len(y)
    v = np.zeros(n)

    def objective(weights: np.ndarray) -> float:
        f = K @ weights
        return float(np.sum(np.logaddexp(0.0, f) - y * f) + c * weights @ f)

    current = objective(v)
    for iteration in range(1, max_iter + 1):
        mu = expit(K @ v)
        step = np.linalg.solve((mu * (1.0 - mu))[:, None] * K + 2.0 * c * np.eye(n), (mu - y) + 2.0 * c * v)
        for _ in range(30):
            candidate = v - step
            value = objective(candidate)
            if value <= current:
                break
            step = step / 2.0
        v, moved, current = candidate, float(np.max(np.abs(step))), value
        if moved < tol:
            return v, iteration
    return v, max_iter


def _unit(q: np.ndarray) -> np.ndarray:
    return q / np.linalg.norm(q, axis=1, keepdims=True)
