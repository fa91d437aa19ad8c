"""One-shot stability classifiers (TRO paper, Section III-B): AdaBoost and an RBF SVM on the
observation at the static state, each behind z-normalisation fitted on the training data.

Both are scikit-learn's: AdaBoost over decision stumps, 200 rounds; the SVM with the paper's
γ = 0.03 and C = 0.4 and Platt-scaled probabilities (Eq. 7): the sigmoid of `CalibratedClassifierCV`,
fitted on held-out decision values of the training data, then one SVM on all of it.
"""

from __future__ import annotations

from sklearn.calibration import CalibratedClassifierCV
from sklearn.ensemble import AdaBoostClassifier
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.tree import DecisionTreeClassifier

from stages.grasp.folds import InnerFolds


def adaboost(rounds: int = 200, seed: int = 0) -> Pipeline:
    """z-normalisation, then AdaBoost with decision stumps."""
    return Pipeline([("scale", StandardScaler()),
                     ("boost", AdaBoostClassifier(DecisionTreeClassifier(max_depth=1), n_estimators=rounds,
                                                  random_state=seed))])


def svm(gamma: float = 0.03, C: float = 0.4, folds: int = 5) -> Pipeline:
    """z-normalisation, then an RBF SVM with Platt-scaled probabilities."""
    return Pipeline([("scale", StandardScaler()),
                     ("svm", CalibratedClassifierCV(SVC(kernel="rbf", gamma=gamma, C=C), method="sigmoid", cv=InnerFolds(folds),
                                                    ensemble=False))])


ONE_SHOT = {"adaboost": adaboost, "svm": svm}
"""Classifier name → factory of a fresh, unfitted estimator."""
