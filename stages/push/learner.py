"""The self-extending learner: identify the context of each push, refine it, or add a module.

Objects arrive one visit at a time: the robot is told that a new object has been put in front of
it, not which. Before each push it predicts with the modules weighted by the visit's posterior;
after it, the posterior follows the push's evidence (`stages.push.contexts`). When the motion of
the visit's pushes is unlikely under every module, a module is created for the visit from what
transfers from the most probable module then, the context whose predictions came nearest
(`stages.push.modules.transferred_module`), and every later push of the visit refines it. A
module explains the visit when the mean novelty score of the visit's pushes under it (how well
it predicts each push open loop up to its first tumble: `stages.push.novelty`) is at least its
threshold, the level its own context's held-out pushes fall below only at the chosen false
creation rate. No module fits when none of the modules the mixture predicts with (those of
posterior at least `contexts.PLAUSIBLE`) explains the visit. Judging every plausible module, not only the most
probable one, keeps a context from being duplicated when another module briefly leads the
posterior: the visit is new only if its own module, whichever it is, rejects it too, which its
threshold makes as rare as the chosen false creation rate. The price: a plausible module of
loose threshold (an imprecise one) explains almost any visit, so creation waits until the
posterior rules it out. It rules a module out only once two of the visit's pushes have touched
the object (`RULE_OUT_PUSHES`): the first push's windows alone, judged from a uniform prior, can
leave the visit's own module below plausible (seen: a created module of 5 pushes at 0.001 after
the first push of its object's next visit, 1.000 after the second), and one push is too little
evidence to add a module on.

A known module learns a visit's pushes only when the visit ends (`end_visit`), if the learner is
confident of it then and it explains the whole visit itself. Refined push by push, a known
module would learn a new object's first pushes before the evidence that the object is new is in,
and judge the rest of the visit by what it had learned from them. And a module that leads the
posterior only because the visit's own module is imprecise (a created one of few pushes) is not
refined with another context's pushes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from stages.push.contexts import PLAUSIBLE, Calibration, closest_explanation, contact_evidence, posterior_path
from stages.push.modules import Module, fit_predictor, settled, transferred_module
from stages.push.novelty import predicted_score, push_score, steady_horizon
from stages.push.trials import PushTrial
from stages.push.windows import window_contact, window_residuals

REFINE_CONFIDENCE = 0.9  # a visit refines the most probable module only when it is at least this sure
CREATED_PRIOR = 0.999  # the visit's belief in the module just created for it
RULE_OUT_PUSHES = 2  # pushes of a visit touching the object before the posterior can rule a module out


@dataclass(frozen=True)
class Decision:
    """What the learner made of one push.

    Attributes:
        modules: the module names the posterior is over (the library before the push).
        posterior: (W + 1, M) the posterior before the push and after each window.
        identified: the most probable module after the push, or the module created for it.
        created: whether this push made the learner add a module.
        refined: the module the push refined, if any.
        novelty: the mean novelty score (`stages.push.novelty`) of the visit's pushes so far
            under the plausible module that explains them best (most above its threshold), NaN
            before any scored push and once the visit has a module of its own.
        threshold: that module's novelty threshold.
        explained_by: that module's name ("" when there is no novelty to judge).
        created_from: the module a module created on this push transferred from.
        contact_windows: windows of the push in which the finger touched the object, the ones
            that are evidence (a push that misses the object tells nothing about its context).
        steady_steps: the push's steps before the object first tumbles, the ones its novelty
            score is over (`novelty.steady_horizon`).
        scores: (M,) each module's novelty score of the push; empty once the visit has a module
            of its own (nothing is judged then).
    """

    modules: tuple[str, ...]
    posterior: np.ndarray
    identified: str
    created: bool
    refined: str | None
    novelty: float
    threshold: float
    explained_by: str = ""
    created_from: str = ""
    contact_windows: int = 0
    steady_steps: int = 0
    scores: np.ndarray = field(default_factory=lambda: np.empty(0))


def blend(trajectories: list[np.ndarray], weights: np.ndarray) -> np.ndarray:
    """(T, 4, 4) weighted mean of pose trajectories: positions averaged, rotations by their
    weighted chordal mean (`Rotation.mean`)."""
    stacked = np.stack(trajectories)
    weights = np.asarray(weights, dtype=float) / np.sum(weights)
    blended = stacked[0].copy()
    blended[:, :3, 3] = np.einsum("m,mtk->tk", weights, stacked[:, :, :3, 3])
    for t in range(stacked.shape[1]):
        blended[t, :3, :3] = Rotation.from_matrix(stacked[:, t, :3, :3]).mean(weights).as_matrix()
    return blended


class SelfExtendingLearner:
    """A module library that identifies, refines and extends itself push by push.

    Args:
        modules: the library at the start (each a trained module of a known context).
        calibration: residual densities, novelty thresholds and temperature (`contexts.Calibration`).
        finger_radius: tip radius, m.
        params: constructor keyword arguments of the created modules' predictors.
    """

    def __init__(self, modules: list[Module], calibration: Calibration, finger_radius: float = 0.01,
                 params: dict | None = None):
        if not modules:
            raise ValueError("the learner needs at least one module to start from")
        self.modules = list(modules)
        self.calibration = calibration
        self.finger_radius = finger_radius
        self.params = params
        self.created = 0
        self.visit_trials: list[PushTrial] = []
        self._open_loop: tuple[PushTrial | None, dict[int, np.ndarray]] = (None, {})
        self.new_visit()

    def new_visit(self) -> None:
        """A new object is in front of the robot: the last visit ends (`end_visit`) and the
        posterior starts uniform again."""
        self.end_visit()
        self.log_prior = np.full(len(self.modules), -np.log(len(self.modules)))
        self.visit_trials = []
        self.visit_scores: list[np.ndarray] = []  # per push, (M,) novelty scores
        self.visit_module: str | None = None  # the module created in this visit
        self.visit_evidence = 0  # the visit's pushes that touched the object

    def end_visit(self) -> str | None:
        """The object is taken away: the most probable module learns the visit's pushes if the
        learner is confident of it and it explains the visit (a module created in the visit has
        learned them already). A created module is then judged anew on its pushes
        (`_cross_validate`).

        Returns:
            The known module refined, if any.
        """
        trials, self.visit_trials = self.visit_trials, []
        if not trials:
            return None
        if self.visit_module is not None:
            self._cross_validate(self.visit_module)
            return None
        best = int(np.argmax(self.log_prior))
        judged = self._visit_judged()
        explained = judged is None or judged[0][best] >= judged[1][best]  # nothing contradicts it without evidence
        if np.exp(self.log_prior[best]) < REFINE_CONFIDENCE or not explained:
            return None
        module = self.modules[best] = self.modules[best].refined(trials)
        if module.origin == "created":
            self._cross_validate(module.name)
        return module.name

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.modules)

    def weights(self) -> np.ndarray:
        """The visit's current posterior over the modules."""
        return np.exp(self.log_prior)

    def open_loop(self, trial: PushTrial, index: int) -> np.ndarray:
        """(T, 4, 4) module `index`'s open-loop prediction of the push, from its start pose along its
        finger path; made once per push and module (`predict` and the novelty scores share it)."""
        if self._open_loop[0] is not trial:
            self._open_loop = (trial, {})
        made = self._open_loop[1]
        if index not in made:
            made[index] = self.modules[index].predictor.predict_trajectory(trial.model, trial.T_world_object[0],
                                                                           trial.finger)
        return made[index]

    def predict(self, trial: PushTrial) -> np.ndarray:
        """(T, 4, 4) the push predicted open loop by the posterior-weighted modules."""
        weights = self.weights()
        used = np.nonzero(weights >= PLAUSIBLE)[0]
        trajectories = [self.open_loop(trial, i) for i in used]
        return trajectories[0] if len(used) == 1 else blend(trajectories, weights[used])

    def log_likelihoods(self, trial: PushTrial) -> np.ndarray:
        """(M, W) each module's log likelihood of each window of the push."""
        return np.stack([self.calibration.density(m.name).log_likelihood(window_residuals(m.predictor, trial))
                         for m in self.modules])

    def scores(self, trial: PushTrial, horizon: int) -> np.ndarray:
        """(M,) each module's novelty score of the push over its first `horizon` steps."""
        return np.array([push_score(self.open_loop(trial, i), trial, horizon) for i in range(len(self.modules))])

    def _visit_judged(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(M,) each module's mean novelty score of the visit's scored pushes and (M,) its
        threshold for a visit of that many; None before any scored push."""
        scores = np.stack(self.visit_scores)  # (pushes, M): same modules all visit long
        scored = scores[np.isfinite(scores).all(axis=1)]  # whether a push is scored depends on it alone
        if not len(scored):
            return None
        return scored.mean(axis=0), np.array([self.calibration.threshold(n, len(scored)) for n in self.names])

    def observe(self, trial: PushTrial) -> Decision:
        """Take in one observed push: update the posterior, then create a module, refine the
        visit's created one, or leave the library as it is until the visit ends."""
        names = self.names
        L = self.log_likelihoods(trial)
        contact = window_contact(trial, self.finger_radius)
        horizon = steady_horizon(trial, contact)
        posterior = posterior_path(contact_evidence(L, contact), self.log_prior, self.calibration.temperature)
        self.log_prior = np.log(np.maximum(posterior[-1], 1e-300))
        self.visit_trials.append(trial)
        self.visit_evidence += bool(contact.any())
        best = int(np.argmax(posterior[-1]))
        novelty = threshold = np.nan
        explained_by = ""
        refined = None
        scores = np.empty(0)
        if self.visit_module is None:  # does any plausible module explain this visit well enough?
            scores = self.scores(trial, horizon)
            self.visit_scores.append(scores)
            judged = self._visit_judged()
            if judged is not None:
                means, thresholds = judged
                weighed = posterior[-1] if self.visit_evidence >= RULE_OUT_PUSHES else np.ones(len(names))
                closest = closest_explanation(means, thresholds, weighed)
                novelty, threshold, explained_by = float(means[closest]), float(thresholds[closest]), names[closest]
        created = bool(novelty < threshold)
        if created:
            identified = self._create(posterior[-1])
        elif self.visit_module is not None:  # the visit's own module learns each push
            identified = refined = self.visit_module
            index = names.index(refined)
            self.modules[index] = self.modules[index].refined([trial])
        else:
            identified = names[best]
        created_from = self.modules[-1].sources[0] if created else ""
        self._open_loop = (None, {})  # a module may have changed
        return Decision(names, posterior, identified, created, refined, novelty, threshold, explained_by, created_from,
                        int(contact.sum()), horizon, scores)

    def _cross_validate(self, created: str) -> None:
        """A created module's own density and thresholds, from its residuals and novelty scores
        of each of its pushes by the module refitted without that push. A module of few pushes
        predicts less precisely than a trained one: held to the trained modules' standard (the
        pooled calibration, which judges it until it has a scored push of its own), its own
        object's next visit would look new."""
        module = self.modules[self.names.index(created)]
        if len(module.trials) < 2:
            return
        residuals, scores = [], []
        for i, trial in enumerate(module.trials):
            others = fit_predictor(module.trials[:i] + module.trials[i + 1:], module.transfer,
                                   settled(module.predictor))
            residuals.append(window_residuals(others, trial))
            scores.append(predicted_score(others, trial, steady_horizon(trial, window_contact(trial, self.finger_radius))))
        if np.isfinite(scores).any():
            self.calibration = self.calibration.calibrated(created, residuals, np.array(scores))

    def _create(self, posterior: np.ndarray) -> str:
        """Add a module for the visit, learned from its pushes so far and transferring from the
        most probable module under the visit's `posterior`; the visit now believes in it."""
        self.created += 1
        name = f"new-{self.created}"
        nearest = self.modules[int(np.argmax(posterior))]
        self.modules.append(transferred_module(name, self.visit_trials, [nearest], self.params))
        self.visit_module = name
        rest = (1.0 - CREATED_PRIOR) / max(len(self.modules) - 1, 1)
        prior = np.full(len(self.modules), rest)
        prior[-1] = CREATED_PRIOR
        self.log_prior = np.log(prior)
        return name
