"""Folds for choices made inside a training set (Platt scaling, KLR's settings): stratified, and
never more than its rarer class allows, so a small training set still gets a choice."""

from __future__ import annotations

import numpy as np
from sklearn.model_selection import StratifiedKFold


class InnerFolds:
    """A scikit-learn CV splitter: `folds` stratified folds, or as many as the rarer class has
    members (at least two). With `max_samples`, the folds split a stratified random share of at
    most that many samples: a settings search on a large training set then costs what it does on
    a small one (the chosen settings are still refitted on all of it)."""

    def __init__(self, folds: int = 5, seed: int = 0, max_samples: int | None = None):
        self.folds, self.seed, self.max_samples = folds, seed, max_samples

    def _drawn(self, y: np.ndarray) -> np.ndarray:
        index = np.arange(len(y))
        if self.max_samples is None or len(y) <= self.max_samples:
            return index
        rng = np.random.default_rng(self.seed)
        share = self.max_samples / len(y)
        return np.sort(np.concatenate([rng.permutation(index[y == label])[:max(1, round(share * np.sum(y == label)))]
                                       for label in np.unique(y)]))

    def _n(self, y: np.ndarray) -> int:
        return max(2, min(self.folds, int(np.unique(y, return_counts=True)[1].min())))

    def get_n_splits(self, X=None, y=None, groups=None) -> int:
        return self.folds if y is None else self._n(np.asarray(y)[self._drawn(np.asarray(y))])

    def split(self, X, y, groups=None):
        y = np.asarray(y)
        drawn = self._drawn(y)
        for train, test in StratifiedKFold(self._n(y[drawn]), shuffle=True, random_state=self.seed).split(
                drawn, y[drawn]):
            yield drawn[train], drawn[test]

    def __repr__(self) -> str:
        return f"InnerFolds(folds={self.folds}, seed={self.seed}, max_samples={self.max_samples})"
