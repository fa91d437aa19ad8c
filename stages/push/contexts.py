"""Context identification: which module of the library explains the observed pushes best.

The mixture of experts for context identification of the work plan: while a push goes on, each
module predicts the object's motion and the posterior over modules follows how well each did,
in the manner of MOSAIC's responsibilities. The evidence is the predictive likelihood of the
observed motion over windows of `WINDOW_STEPS` steps: from the observed pose at the start of a
window, a module predicts open loop along the observed finger path to the window's end, and the
observed end pose is judged under that module's heavy-tailed density of the residual (each
module has its own, as precise as the module proved on held-out pushes of its context, so a
precise module is not judged by an imprecise one's tolerance); only windows in which the finger
touches the object count (`contact_evidence`). Windows rather than
single steps, because one 15 Hz step moves the object by about as much as the tracker's noise
(`stages.push.noise`), so single steps carry little and correlated evidence, while over a window
the motion grows and the noise does not. The residual densities, the posterior's temperature
and the novelty thresholds are fitted on held-out pushes of the known objects (`Calibration`),
not set by hand.

Whether a context is new is judged otherwise, by the whole push's open-loop error
(`stages.push.novelty`): windows a second long tell known contexts apart, but hardly a new
object from a known one that moves like it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace

import numpy as np
from scipy.special import logsumexp
from scipy.stats import t as student_t

from stages.push.novelty import visit_thresholds
from stages.push.windows import RESIDUALS, WINDOW_STEPS

DEGREES_OF_FREEDOM = 4  # of the Student-t residual density: model errors are heavy-tailed
TEMPERATURES = tuple(np.geomspace(0.02, 1.0, 21))
POOLED = "*"  # the calibration's entry for modules it has no held-out pushes of (created ones)
PLAUSIBLE = 1e-3  # modules less probable than this neither predict in a mixture nor explain a visit


@dataclass(frozen=True)
class ResidualDensity:
    """Independent Student-t densities of the six window residuals, one scale each."""

    scales: tuple[float, ...]
    dof: float = DEGREES_OF_FREEDOM

    @classmethod
    def fit(cls, residuals: np.ndarray) -> "ResidualDensity":
        """Scales from residuals of modules on held-out pushes of their own contexts: the median
        absolute residual, scaled to a standard deviation for Gaussian data (robust to the
        windows a module gets badly wrong, which the heavy tails are there for)."""
        residuals = np.asarray(residuals, dtype=float).reshape(-1, len(RESIDUALS))
        if len(residuals) == 0:
            raise ValueError("need residuals of at least one window")
        scales = 1.4826 * np.median(np.abs(residuals), axis=0)
        return cls(tuple(float(s) for s in np.maximum(scales, 1e-6)))

    def log_likelihood(self, residuals: np.ndarray) -> np.ndarray:
        """(...,) log density of (..., 6) residuals [nats]."""
        scales = np.asarray(self.scales)
        return (student_t.logpdf(np.asarray(residuals) / scales, self.dof) - np.log(scales)).sum(axis=-1)


def posterior_path(log_likelihoods: np.ndarray, log_prior: np.ndarray | None = None,
                   temperature: float = 1.0) -> np.ndarray:
    """(W + 1, M) posterior over M modules before the first window and after each one.

    Args:
        log_likelihoods: (M, W) each module's log likelihood of each window.
        log_prior: (M,) log prior (uniform when None), e.g. the posterior after earlier pushes.
        temperature: the weight of one window's evidence; below 1 where windows are not
            independent (`fit_temperature`).
    """
    log_likelihoods = np.asarray(log_likelihoods, dtype=float)
    n_modules = len(log_likelihoods)
    if log_prior is None:
        log_prior = np.full(n_modules, -np.log(n_modules))
    evidence = np.concatenate([np.zeros((n_modules, 1)), np.cumsum(temperature * log_likelihoods, axis=1)], axis=1)
    log_posterior = log_prior[:, None] + evidence
    return np.exp(log_posterior - logsumexp(log_posterior, axis=0)).T


def contact_evidence(log_likelihoods: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """(M, W) window log likelihoods with the windows without contact set to 0, no evidence.

    Without contact the object mostly rests and every module predicts it resting; judged under
    densities of different spread, such a window would still favour the module of the tightest
    density, for no reason the push gives."""
    return np.where(np.asarray(contact, dtype=bool)[None, :], np.asarray(log_likelihoods, dtype=float), 0.0)


def closest_explanation(means: np.ndarray, thresholds: np.ndarray, posterior: np.ndarray) -> int:
    """Index of the plausible module (posterior at least `PLAUSIBLE`) whose mean novelty score
    (`stages.push.novelty`) is the most above its threshold; when even it is below, no module
    explains the pushes. Arguments (M,) each."""
    return int(np.argmax(np.where(np.asarray(posterior) >= PLAUSIBLE, np.asarray(means) - thresholds, -np.inf)))


def fit_temperature(log_likelihoods: list[np.ndarray], truths: list[int],
                    temperatures=TEMPERATURES) -> tuple[float, np.ndarray]:
    """The temperature whose end-of-push posteriors give the true module the highest mean log
    probability on held-out pushes (a calibration, like temperature scaling of a classifier).

    Returns:
        The chosen temperature and the mean log probability of the truth at each candidate.
    """
    scores = np.array([np.mean([np.log(max(posterior_path(L, temperature=beta)[-1][truth], 1e-300))
                                for L, truth in zip(log_likelihoods, truths)]) for beta in temperatures])
    return float(temperatures[int(np.argmax(scores))]), scores


def steps_to_identify(posterior: np.ndarray, truth: int) -> int | None:
    """Steps into a push after which the true module stays the most probable (None: it is not at
    the end); posterior as `posterior_path` gives it, one row per window boundary."""
    correct = posterior[:, truth] > np.delete(posterior, truth, axis=1).max(axis=1)  # a tie is not identified
    if not correct[-1]:
        return None
    wrong = np.nonzero(~correct)[0]
    return 0 if len(wrong) == 0 else int(wrong[-1] + 1) * WINDOW_STEPS


def held_out_likelihoods(residuals: list[np.ndarray]) -> list[np.ndarray]:
    """Each push's window log likelihoods under a density fitted on the other pushes' residuals
    (leave one push out), so that a module is not judged by a density fitted to the very
    residuals it is judged on."""
    if len(residuals) < 2:
        raise ValueError(f"leaving one push out needs at least 2 pushes, got {len(residuals)}")
    return [ResidualDensity.fit(np.concatenate(residuals[:i] + residuals[i + 1:])).log_likelihood(r)
            for i, r in enumerate(residuals)]


@dataclass(frozen=True)
class Calibration:
    """What the learner judges evidence with, fitted on held-out pushes of the known objects.

    Attributes:
        densities: per module name, its window residual density; `POOLED` for any other module.
        thresholds: per module name, the novelty threshold of the mean score of visits of 1, 2, …
            scored pushes (`novelty.visit_thresholds`); `POOLED` likewise.
        temperature: the posterior's weight of one window (`fit_temperature`).
        spread: the spread of one push's score within a known context, pooled, and its degrees
            of freedom (`novelty.pooled_spread`), which every module's thresholds are set with.
        rate: the false creation rate the thresholds were chosen for.
    """

    densities: dict[str, ResidualDensity]
    thresholds: dict[str, tuple[float, ...]]
    temperature: float
    spread: tuple[float, int]
    rate: float = 0.02

    def calibrated(self, module: str, residuals: list[np.ndarray], scores: np.ndarray) -> "Calibration":
        """With a module's own density and thresholds, from its window residuals and scores of
        pushes it had not learned from (a created module's: each of its pushes by the module
        refitted without it); the spread of scores is the pooled one."""
        density = ResidualDensity.fit(np.concatenate(residuals))
        longest = len(self.thresholds[POOLED])
        return replace(self, densities={**self.densities, module: density},
                       thresholds={**self.thresholds, module: visit_thresholds(scores, longest, self.rate, self.spread)})

    def density(self, module: str) -> ResidualDensity:
        return self.densities.get(module, self.densities[POOLED])

    def threshold(self, module: str, pushes: int) -> float:
        """The novelty threshold of a module for a visit of `pushes` scored pushes (the longest
        one calibrated for longer visits)."""
        thresholds = self.thresholds.get(module, self.thresholds[POOLED])
        return thresholds[min(max(pushes, 1), len(thresholds)) - 1]

    def to_json(self) -> str:
        return json.dumps({"temperature": self.temperature, "rate": self.rate, "spread": list(self.spread),
                           "densities": {k: {"scales": list(d.scales), "dof": d.dof} for k, d in self.densities.items()},
                           "thresholds": {k: list(t) for k, t in self.thresholds.items()}}, indent=2)

    @classmethod
    def from_json(cls, text: str) -> "Calibration":
        values = json.loads(text)
        spread, dof = values["spread"]
        return cls({k: ResidualDensity(tuple(d["scales"]), d["dof"]) for k, d in values["densities"].items()},
                   {k: tuple(t) for k, t in values["thresholds"].items()}, float(values["temperature"]),
                   (float(spread), int(dof)), float(values["rate"]))
