"""The `gp` predictor: scikit-learn's Gaussian process regression on the regression's one-step inputs.

The reference a user would reach for instead of LWPR, and the model family of Bauza and Rodriguez
(2017) on the MIT pushes: the same conditioning (`frames.global_features`) to the same body-frame
motion on the same touched steps (`regression.one_step_pairs`), rolled out open loop like the
regression, the object left still while the finger is away. Exact GP regression costs cubic time
in the training steps, so it learns from an even subsample of them; its kernel (an amplitude, one
length scale per input, white noise) is fitted by maximising the marginal likelihood on that
subsample.
"""

from __future__ import annotations

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from stages.push import frames
from stages.push.regression import TouchedStepRegression
from stages.push.trials import PushTrial, evenly


class GaussianProcessPredictor(TouchedStepRegression):
    """One GP from the global conditioning to the one-step motion (its mean, each step).

    Args:
        max_samples: training steps the GP learns from, drawn evenly from all trials.
        n_restarts_optimizer: extra starts of the kernel fit (scikit-learn's).
        finger_radius: tip radius, m, for the contact test.
        random_state: seeds the kernel fit's restarts.
    """

    def __init__(self, max_samples: int = 600, n_restarts_optimizer: int = 0, finger_radius: float = 0.01,
                 random_state=0):
        self.max_samples = max_samples
        self.n_restarts_optimizer = n_restarts_optimizer
        self.finger_radius = finger_radius
        self.random_state = random_state

    def fit(self, trials: list[PushTrial]) -> "GaussianProcessPredictor":
        X, Y, _ = self._training_pairs(trials)
        X, Y = evenly(self.max_samples, X, Y)
        self.input_scale_ = np.asarray(frames.GLOBAL_FEATURE_SCALES)
        kernel = (ConstantKernel(1.0, (1e-3, 1e3)) * RBF(np.full(X.shape[1], 10.0), (1e-1, 1e4))
                  + WhiteKernel(0.1, (1e-5, 1e1)))
        self.model_ = GaussianProcessRegressor(kernel, normalize_y=True, n_restarts_optimizer=self.n_restarts_optimizer,
                                               random_state=self.random_state).fit(X / self.input_scale_, Y)
        return super().fit(trials)

    def chosen_settings(self) -> dict[str, float]:
        """The fitted kernel: amplitude, noise level and the input length scales (in feature scales)."""
        kernel = self.model_.kernel_
        scales = np.atleast_1d(kernel.k1.k2.length_scale)
        return {"amplitude": float(kernel.k1.k1.constant_value), "noise": float(kernel.k2.noise_level),
                **{f"length_scale_{i}": float(v) for i, v in enumerate(scales)}}

    def _motion(self, x: np.ndarray) -> np.ndarray:
        return self.model_.predict(x / self.input_scale_)[0]
