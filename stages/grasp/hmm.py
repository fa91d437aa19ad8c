"""Temporal stability classifier (TRO paper, Section III-C): a pair of HMMs, one fitted on stable
and one on unstable grasp sequences; a sequence is judged by the log-likelihood ratio.

Each HMM is hmmlearn's `GMMHMM` with diagonal covariances, `n_states` states of `n_mix` Gaussians,
trained by Baum–Welch (tolerance 1e-4, at most 10 iterations). Ergodic models start from k-means
clusters of the observations (k = states); left-to-right models from equal temporal segments of
each sequence; in both, each state's mixture is first fitted by EM (scikit-learn's
`GaussianMixture`) on its share. Left-to-right transitions start upper-bidiagonal, so the zeros
stay zero through Baum–Welch. Observations are z-normalised, then the moments and the joints are
reduced by PCA to 99 % of their variance each (ICRA paper, Section IV-C), all fitted on the
training sequences. The initialisation and the pairing are written here because hmmlearn offers
neither.

`select_structure` chooses states (2–6) and mixtures (2–5) the papers' way, by the lowest equal
error rate on held-out sequences.

Sequences are passed as a list of ``(T_i, d)`` arrays, so the estimator follows scikit-learn's
API (``fit``, ``predict``, ``predict_proba``, ``decision_function``, ``get_params``) but not its
2-D input checks.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from hmmlearn.hmm import GMMHMM
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.cluster import KMeans
from sklearn.decomposition import PCA
from sklearn.mixture import GaussianMixture
from sklearn.preprocessing import StandardScaler
from threadpoolctl import threadpool_limits

TOPOLOGIES = ("left_to_right", "ergodic")
EMPTY_COMPONENT_PRIORS = {"weights_prior": 1.001, "means_weight": 1e-3, "covars_prior": 0.0, "covars_weight": 1e-3}
"""Faint priors on the mixtures (a thousandth of an observation each), so that Baum–Welch keeps a
mixture component no observation falls in finite instead of dividing zero by zero; hmmlearn's
defaults are none. The transition and start priors stay flat, keeping the left-to-right zeros."""


class HMMPairClassifier(ClassifierMixin, BaseEstimator):
    """Stable/unstable HMM pair over grasp sequences.

    Args:
        topology: ``"left_to_right"`` or ``"ergodic"``.
        n_states: hidden states per model.
        n_mix: Gaussians per state.
        tol, n_iter: Baum–Welch convergence (log-likelihood gain) and iteration limit.
        n_moments: how many leading columns are tactile moments (the rest are joints), each part
            reduced by PCA of its own; 0 for one PCA over all columns.
        variance: share of the variance each PCA keeps.
        threshold: a sequence is stable when its log-likelihood ratio exceeds this.
        random_state: seed of k-means and the mixtures' EM.
    """

    def __init__(self, topology: str = "left_to_right", n_states: int = 3, n_mix: int = 2, tol: float = 1e-4,
                 n_iter: int = 10, n_moments: int = 36, variance: float = 0.99, threshold: float = 0.0,
                 random_state: int = 0):
        self.topology = topology
        self.n_states = n_states
        self.n_mix = n_mix
        self.tol = tol
        self.n_iter = n_iter
        self.n_moments = n_moments
        self.variance = variance
        self.threshold = threshold
        self.random_state = random_state

    def fit(self, X: Sequence[np.ndarray], y: Sequence[int]) -> HMMPairClassifier:
        """Fit the reduction on all sequences, then one HMM per class on its own."""
        if self.topology not in TOPOLOGIES:
            raise ValueError(f"topology must be one of {TOPOLOGIES}, got {self.topology!r}")
        sequences, y = _check_sequences(X), np.asarray(y)
        if len(sequences) != len(y):
            raise ValueError(f"{len(sequences)} sequences but {len(y)} labels")
        self.classes_ = np.unique(y)
        if len(self.classes_) != 2:
            raise ValueError(f"needs sequences of two classes, got {self.classes_.tolist()}")
        fewest = min(sum(len(s) for s, label in zip(sequences, y) if label == c) for c in self.classes_)
        if fewest < self.n_states * self.n_mix:  # a sequence may be shorter than the states: it need not visit all
            raise ValueError(f"a class has {fewest} observations, fewer than the {self.n_states} states × "
                             f"{self.n_mix} mixtures")
        self._fit_reduction(np.concatenate(sequences))
        reduced = [self._reduce(s) for s in sequences]
        # Per-state k-means and EM are small problems whose OpenMP threads mostly wait on each
        # other, and on the other workers' stages: one thread each fits several times faster.
        with threadpool_limits(limits=1):
            self.models_ = [self._fit_model([s for s, label in zip(reduced, y) if label == c]) for c in self.classes_]
        counts = np.array([np.sum(y == c) for c in self.classes_], dtype=float)
        self.log_prior_ratio_ = float(np.log(counts[1] / counts[0]))
        return self

    def decision_function(self, X: Sequence[np.ndarray]) -> np.ndarray:
        """(N,) log-likelihood ratio log p(o | classes_[1]) − log p(o | classes_[0]) per sequence."""
        reduced = [self._reduce(s) for s in _check_sequences(X)]
        return np.array([self.models_[1].score(s) - self.models_[0].score(s) for s in reduced])

    def predict(self, X: Sequence[np.ndarray]) -> np.ndarray:
        return self.classes_[(self.decision_function(X) > self.threshold).astype(int)]

    def predict_proba(self, X: Sequence[np.ndarray]) -> np.ndarray:
        """(N, 2) class probabilities by Bayes' rule from the two likelihoods and the training priors."""
        stable = 1.0 / (1.0 + np.exp(-np.clip(self.decision_function(X) + self.log_prior_ratio_, -500, 500)))
        return np.column_stack([1.0 - stable, stable])

    # --- internals ---------------------------------------------------------------------------

    def _fit_reduction(self, observations: np.ndarray) -> None:
        self.scaler_ = StandardScaler().fit(observations)
        scaled = self.scaler_.transform(observations)
        split = self.n_moments if 0 < self.n_moments < scaled.shape[1] else scaled.shape[1]
        self.parts_ = [slice(0, split)] + ([slice(split, scaled.shape[1])] if split < scaled.shape[1] else [])
        self.pcas_ = [PCA(n_components=self.variance, svd_solver="full").fit(scaled[:, part]) for part in self.parts_]

    def _reduce(self, sequence: np.ndarray) -> np.ndarray:
        scaled = self.scaler_.transform(sequence)
        return np.hstack([pca.transform(scaled[:, part]) for pca, part in zip(self.pcas_, self.parts_)])

    def _fit_model(self, sequences: list[np.ndarray]) -> GMMHMM:
        observations = np.concatenate(sequences)
        if self.topology == "ergodic":
            states = KMeans(self.n_states, n_init=4, random_state=self.random_state).fit_predict(observations)
            transmat = np.full((self.n_states, self.n_states), 1.0 / self.n_states)
        else:
            states = np.concatenate([np.repeat(np.arange(self.n_states), [len(p) for p in
                                     np.array_split(np.arange(len(s)), self.n_states)]) for s in sequences])
            transmat = np.eye(self.n_states) * 0.5 + np.eye(self.n_states, k=1) * 0.5
            transmat[-1, -1] = 1.0
        startprob = np.full(self.n_states, 1.0 / self.n_states) if self.topology == "ergodic" else \
            np.eye(self.n_states)[0]
        model = GMMHMM(n_components=self.n_states, n_mix=self.n_mix, covariance_type="diag", tol=self.tol,
                       n_iter=self.n_iter, init_params="", params="stmcw", random_state=self.random_state,
                       **EMPTY_COMPONENT_PRIORS)
        d = observations.shape[1]
        model.means_ = np.empty((self.n_states, self.n_mix, d))
        model.covars_ = np.empty((self.n_states, self.n_mix, d))
        model.weights_ = np.empty((self.n_states, self.n_mix))
        for state in range(self.n_states):
            share = observations[states == state]
            if len(share) < self.n_mix:  # an empty cluster: start it from all observations
                share = observations
            mixture = GaussianMixture(self.n_mix, covariance_type="diag", reg_covar=1e-3,
                                      random_state=self.random_state).fit(share)
            model.means_[state], model.covars_[state], model.weights_[state] = (
                mixture.means_, mixture.covariances_, mixture.weights_)
        model.startprob_, model.transmat_ = startprob, transmat
        return model.fit(observations, [len(s) for s in sequences])


def _check_sequences(X: Sequence[np.ndarray]) -> list[np.ndarray]:
    sequences = [np.asarray(s, dtype=float) for s in X]
    if not sequences:
        raise ValueError("no sequences")
    widths = {s.shape[1] if s.ndim == 2 else None for s in sequences}
    if None in widths or len(widths) != 1:
        raise ValueError("every sequence must be a (T, d) array with the same d")
    if min(len(s) for s in sequences) == 0:
        raise ValueError("a sequence has no samples")
    return sequences


def equal_error_rate(labels: np.ndarray, scores: np.ndarray) -> float:
    """The error rate at the threshold where false positives and false negatives are equally
    frequent (read off scikit-learn's ROC curve, interpolated between its points)."""
    from sklearn.metrics import roc_curve

    false_positive, true_positive, _ = roc_curve(labels, scores)
    false_negative = 1.0 - true_positive
    gap = false_positive - false_negative  # rises from −1 to 1 along the curve
    k = int(np.argmax(gap >= 0.0))
    if k == 0:
        return float(false_positive[0])
    share = -gap[k - 1] / (gap[k] - gap[k - 1])
    return float(false_positive[k - 1] + share * (false_positive[k] - false_positive[k - 1]))


def select_structure(X: Sequence[np.ndarray], y: np.ndarray, states=range(2, 7), mixtures=range(2, 6),
                     validation: float = 0.2, **settings) -> tuple[int, int, list[dict]]:
    """The papers' choice of HMM structure: every (states, mixtures) pair is trained on a
    stratified share of the data and the one with the lowest equal error rate on the rest wins
    (ties: the simpler). Returns the states, the mixtures and every pair's rate."""
    from sklearn.model_selection import train_test_split

    y = np.asarray(y)
    index = np.arange(len(y))
    train, held = train_test_split(index, test_size=validation, stratify=y, random_state=settings.get("random_state", 0))
    rows = []
    for n_states in states:
        for n_mix in mixtures:
            model = HMMPairClassifier(n_states=n_states, n_mix=n_mix, **settings).fit([X[i] for i in train], y[train])
            rows.append({"states": n_states, "mixtures": n_mix,
                         "eer": equal_error_rate(y[held], model.decision_function([X[i] for i in held]))})
    best = min(rows, key=lambda row: (row["eer"], row["states"] * row["mixtures"]))
    return best["states"], best["mixtures"], rows
