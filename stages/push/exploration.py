"""Exploration: choose the next push by how strongly the modules disagree about its outcome.

The work plan asks how the mixture learner "should explore an object most effectively so as to
identify a context". A push on which every module predicts the same motion tells nothing about
which module is right, however well it is executed; one on which they disagree separates them.
The score of a candidate push is the posterior-weighted spread of the modules' open-loop
predictions around their mixture, as the mean squared distance of points of the object
(query by committee; for Gaussian predictions of equal spread it grows with the expected
information about the context). A session offers a few candidate pushes of one object, pushes
until the posterior is sure of a module, and counts the pushes; the same candidates are also
tried in random order.
"""

from __future__ import annotations

import numpy as np

from stages.common import metrics
from stages.push.contexts import posterior_path
from stages.push.learner import blend

IDENTIFIED = 0.9  # a context is identified when its module is the most probable with at least this


def disagreement(predictions: np.ndarray, weights: np.ndarray, points: np.ndarray) -> float:
    """Posterior-weighted mean squared point distance [m²] of the modules' predictions of one push
    from their weighted mixture; predictions (M, T, 4, 4), weights (M,)."""
    mixture = blend(list(predictions), weights)
    spread = np.stack([metrics.point_errors(p, mixture, points) ** 2 for p in predictions])  # (M, T)
    return float(np.dot(np.asarray(weights) / np.sum(weights), spread.mean(axis=1)))


def run_session(predictions: list[np.ndarray], log_likelihoods: list[np.ndarray], truth: int, points: np.ndarray,
                temperature: float, policy: str, rng: np.random.Generator) -> list[dict]:
    """Push one object until its module is identified or the candidates run out.

    Args:
        predictions: per candidate push, (M, T, 4, 4) each module's open-loop prediction.
        log_likelihoods: per candidate push, (M, W) each module's window log likelihoods, which
            the session sees only once the push is made.
        truth: index of the object's own module.
        points: points in the object frame for the disagreement.
        policy: "disagreement" (most disagreement first) or "random".

    Returns:
        One row per push made: the order, the candidate chosen, its score, the posterior of the
        truth and whether the context counts as identified after it.
    """
    if policy not in ("disagreement", "random"):
        raise ValueError(f"policy must be 'disagreement' or 'random', got '{policy}'")
    n_modules = len(log_likelihoods[0])
    log_prior = np.full(n_modules, -np.log(n_modules))
    left = list(range(len(predictions)))
    rows = []
    while left:
        weights = np.exp(log_prior)
        scores = [disagreement(predictions[c], weights, points) for c in left]
        pick = int(np.argmax(scores)) if policy == "disagreement" else int(rng.integers(len(left)))
        chosen = left.pop(pick)
        posterior = posterior_path(log_likelihoods[chosen], log_prior, temperature)[-1]
        log_prior = np.log(np.maximum(posterior, 1e-300))
        identified = bool(posterior.argmax() == truth and posterior[truth] >= IDENTIFIED)
        rows.append({"push": len(rows) + 1, "candidate": chosen, "score": scores[pick],
                     "posterior_true": float(posterior[truth]), "identified": identified})
        if identified:
            break
    return rows
