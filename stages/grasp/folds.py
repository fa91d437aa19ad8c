"""Folds for choices made inside a training set (Platt scaling, KLR's settings): stratified, and
never more than its rarer class allows, so a small training set still gets a choice."""

from __future__ import annotations

import numpy as np
from sklearn.model_selection import StratifiedKFold


class InnerFolds:
    """A scikit-learn CV splitter: `folds` stratified folds, or as many as the rarer class has
    members (at least two)."""

    def __init__(self, folds: int = 5, seed: int = 0):
        self.folds, self.seed = folds, seed

    def _n(self, y) -> int:
        return max(2, min(self.folds, int(np.bincount(np.asarray(y, dtype=int)).min())))

    def get_n_splits(self, X=None, y=None, groups=None) -> int:
        return self.folds if y is None else self._n(y)

    def split(self, X, y, groups=None):
        return StratifiedKFold(self._n(y), shuffle=True, random_state=self.seed).split(X, y)

    def __repr__(self) -> str:
        return f"InnerFolds(folds={self.folds}, seed={self.seed})"
