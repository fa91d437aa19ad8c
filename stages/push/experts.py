"""Forward models as products of conditional densities (push paper, Sections III–IV).

`single_expert` is P_global alone (Eq. 6); `multi_expert` is P_global · P_local · Π_k P_shape,k
(Eqs. 10, 12). Each expert is a conditional KDE (`kde_expert`) over the one-step motion of its own
frame: the object frame B for the global expert, the contact frame B^l for the local expert, and
the shape frames B^{S_k} for the shape experts, which share one density learned from all shape
frames of the training objects, so that it transfers to the frames of a new shape. The shape
experts judge only what the table constrains, tilt, lift and sink (ours: the paper does not say
which parts of the motion they judge; see `training_samples`). A candidate
object motion T^{B_t,B_{t+1}} is mapped into each expert's frame by the similarity transforms of
Eqs. (8b) and (12), and the product is maximised by differential evolution over its 6 numbers.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation

from stages.common import metrics, se3
from stages.push import frames
from stages.push.kde_expert import Conditioned, ConditionalKDE, concatenate, log_density
from stages.push.objects import ObjectModel
from stages.push.predictor import PushPredictor
from stages.push.product_of_experts import DEFAULT_MAXITER, DEFAULT_POPSIZE, bounds_around, maximise_product
from stages.push.trials import PushTrial, evenly

# Bandwidths: the start of each fit's search (`select_factors`), and the motion bandwidth that
# bounds the optimiser's search (the paper tuned its bandwidths once by hand).
MOTION_BANDWIDTH = (0.01, 0.01, 0.01, 0.001, 0.001, 0.001)  # rad, rad, rad, m, m, m per step
# The shape experts judge a part's tilt and its lift or sink in a levelled frame, and leave its
# sliding and turning across the table free (infinite bandwidth: `levelled_frames`).
SHAPE_MOTION_BANDWIDTH = (0.01, 0.01, np.inf, np.inf, np.inf, 0.001)
GLOBAL_BANDWIDTH = frames.GLOBAL_FEATURE_SCALES
LOCAL_BANDWIDTH = (0.003, 0.001, 0.001, 0.001)  # gap (m), finger motion in the local frame (m)
SHAPE_BANDWIDTH = (0.05, 0.05, 0.05, 0.003)  # gravity direction (1), height above the table (m)
CONDITIONING_BANDWIDTHS = {"global": GLOBAL_BANDWIDTH, "local": LOCAL_BANDWIDTH, "shape": SHAPE_BANDWIDTH}
OUTCOME_BANDWIDTHS = {"global": MOTION_BANDWIDTH, "local": MOTION_BANDWIDTH, "shape": SHAPE_MOTION_BANDWIDTH}
SHAPE_JUDGES = {"tilt": SHAPE_MOTION_BANDWIDTH, "all": MOTION_BANDWIDTH}  # what the shape experts judge
# What the local expert judges: the whole motion, or only where the contact point goes (its
# rotation depends on the lever arm to the object's centre, which the contact frame does not see).
LOCAL_JUDGES = {"all": MOTION_BANDWIDTH, "translation": (np.inf,) * 3 + MOTION_BANDWIDTH[3:]}
CONTACT_GAP = 0.003  # m: finger and object closer than this (observed) count as touching
# Copies of each shape-expert sample, its motion turned about the up axis in equal steps; 1: none.
# None by default: in `push-ablation` the copies did not lower the error and let the object sink
# deeper into the table.
SHAPE_HEADINGS = 1
BANDWIDTH_SCALES = (0.5, 1.0, 2.0)  # factors of the start bandwidths a search tries, outcome and conditioning
BANDWIDTH_SEARCHES = ("open_loop", "likelihood", "none")
TUNING_PUSHES = 6  # training pushes the open-loop search holds out, at most
HELD_OUT_POINTS = 100  # points on the object a held-out push's error is measured at (Eq. 13)


def training_samples(trial: PushTrial, finger_radius: float,
                     headings: int = SHAPE_HEADINGS) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per expert, the (conditioning, outcome) pairs of one observed trial: one per step for the
    global and local experts, `headings` per shape frame and touching step for the shape expert.

    The shape experts learn only from steps where the finger touches the object: they say how
    parts can move against the table when the object is pushed (with `headings` > 1, tilting in
    every horizontal direction alike: `turned_about`). Their motions are those of levelled frames
    (`frames.levelled_frames`), judged only in what the table constrains: tilt, lift and sink.
    A uniform table says nothing of how far or which way a part slides, and shape experts that
    judged sliding too pulled every prediction towards rest: K experts whose density over
    horizontal motion is about the same in every direction each prefer small motions, and
    together they held the predicted box to a third of its pushed travel, the finger sinking
    centimetres into it. Learned from every step, most of their kernels would also be of an
    object at rest (seen on polyflap pushes: three times the violations of global and local
    experts alone).
    """
    T, finger = trial.T_world_object, trial.finger
    yaw = frames.push_yaw(finger)
    body = se3.motion_in_body(T[:-1], T[1:])
    T_B_Bl, gap = frames.contact_frames(trial.model, T[:-1], finger[:-1], finger_radius)
    T_B_S = frames.shape_frames(trial.model)
    touching = gap <= CONTACT_GAP
    shape_x = frames.shape_features(T[:-1][touching], T_B_S)
    shape_motion = frames.motion_in_frames(body[touching][:, None], frames.levelled_frames(T[:-1][touching], T_B_S))
    up = np.array([0.0, 0.0, 1.0])  # levelled frames' z
    angles = 2.0 * np.pi * np.arange(headings) / headings
    shape_x = np.repeat(shape_x[None], headings, axis=0)
    shape_y = np.stack([se3.to_euler6(turned_about(shape_motion, up, angle)) for angle in angles])
    return {
        "global": (frames.global_features(T[:-1], finger[:-1], finger[1:], yaw), se3.to_euler6(body)),
        "local": (frames.local_features(T_B_Bl, gap, T[:-1], finger[:-1], finger[1:]),
                  se3.to_euler6(frames.motion_in_frames(body, T_B_Bl))),
        "shape": (shape_x.reshape(-1, shape_x.shape[-1]), shape_y.reshape(-1, 6)),
    }


def turned_about(motion: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Body-frame motions (..., 4, 4) turned by `angle` about `axis` (..., 3, unit) of their frame.

    A uniform table lets a part tip the same whichever way it is pushed, so the shape experts'
    samples may also be shown turned about the up axis (`training_samples`' `headings`), lest they
    learn only the training pushes' directions (in exp 3 every training push drives the polyflap
    the same way in its own frame).
    """
    Q = Rotation.from_rotvec((axis * angle).reshape(-1, 3)).as_matrix().reshape(*axis.shape[:-1], 3, 3)
    turned = motion.copy()
    turned[..., :3, :3] = Q @ motion[..., :3, :3] @ Q.swapaxes(-1, -2)
    turned[..., :3, 3] = np.einsum("...ij,...j->...i", Q, motion[..., :3, 3])
    return turned


class ExpertPredictor(PushPredictor):
    """Predicts each step as the most probable motion under a product of experts.

    The experts' bandwidths are the start ones (`CONDITIONING_BANDWIDTHS`, `OUTCOME_BANDWIDTHS`)
    times two factors, one for every outcome bandwidth and one for every conditioning bandwidth,
    chosen on the training pushes (`bandwidth_search`).

    Args:
        experts: which experts take part: ("global",) is the single expert; ("global", "local",
            "shape") the multi-expert predictor.
        n_neighbours: kernels per expert and step, the nearest in its conditioning space.
        popsize, maxiter: differential evolution's population (per dimension) and generations.
        prior_distance: each expert's prior pseudo-count (`ConditionalKDE`): how far its nearest
            training situation may be, in bandwidths, before it defers to the others; np.inf: none.
        prior_width: the prior's spread, a multiple of the training outcomes' (`ConditionalKDE`).
        floor_distance: each expert's density floor (`ConditionalKDE`), in bandwidths; np.inf: none.
        shape_headings: copies of each shape-expert sample turned about the up axis
            (`turned_about`); 1, the default, keeps the pushes' own headings.
        local_judges: what the local expert judges: "all" (the whole motion of the contact frame) or
            "translation" (where the contact point goes, leaving the rotation to the others).
        shape_judges: what the shape experts judge: "tilt" (tilt, lift and sink,
            `SHAPE_MOTION_BANDWIDTH`) or "all" (the whole motion, `MOTION_BANDWIDTH`).
        bandwidth_search: how the factors are chosen from `bandwidth_scales`: "open_loop" by the
            open-loop error of held-out training pushes (`select_factors`); "likelihood" per expert
            by held-out log-likelihood of one-step motions (`select_bandwidths`; the likeliest
            bandwidths are the narrowest, whose product predicts worse open loop); "none" keeps
            `bandwidth_factors`.
        bandwidth_scales: the factors a search tries (about `bandwidth_factors`).
        bandwidth_factors: (outcome, conditioning) factors of the start bandwidths, the search's start.
        tuning_pushes: at most this many training pushes the open-loop search holds out (a
            quarter of the pushes when there are fewer than four times as many).
        tuning_samples: samples per expert the likelihood search scores on.
        finger_radius: tip radius, m.
        random_state: seeds the optimiser; the same seed gives the same prediction.

    Fitted attributes: `bandwidth_factors_` (the factors used), `bandwidth_scales_` (per expert,
    its chosen outcome and conditioning factors) and `bandwidth_scores_` (what the search measured:
    per candidate, the held-out open-loop error, or per expert and pair, the log-likelihood).
    """

    def __init__(self, experts=("global", "local", "shape"), n_neighbours: int = 32, popsize: int = DEFAULT_POPSIZE,
                 maxiter: int = DEFAULT_MAXITER, prior_distance: float = 3.0, prior_width: float = 1.0,
                 floor_distance: float = 8.0, shape_headings: int = SHAPE_HEADINGS, shape_judges: str = "tilt",
                 local_judges: str = "all",
                 bandwidth_search: str = "open_loop", bandwidth_scales=BANDWIDTH_SCALES,
                 bandwidth_factors=(1.0, 1.0), tuning_pushes: int = TUNING_PUSHES, tuning_samples: int = 6000,
                 finger_radius: float = 0.01, random_state=0):
        self.experts = experts
        self.n_neighbours = n_neighbours
        self.prior_distance = prior_distance
        self.prior_width = prior_width
        self.floor_distance = floor_distance
        self.shape_headings = shape_headings
        self.shape_judges = shape_judges
        self.local_judges = local_judges
        self.bandwidth_search = bandwidth_search
        self.bandwidth_scales = bandwidth_scales
        self.bandwidth_factors = bandwidth_factors
        self.tuning_pushes = tuning_pushes
        self.tuning_samples = tuning_samples
        self.popsize = popsize
        self.maxiter = maxiter
        self.finger_radius = finger_radius
        self.random_state = random_state

    def fit(self, trials: list[PushTrial], transfer_trials: list[PushTrial] = ()) -> "ExpertPredictor":
        """Learn each expert's conditional density from the observed steps of the trials.

        Args:
            transfer_trials: pushes of other objects whose steps also train the local and shape
                experts, not the global one. Those experts encode contacts and the ground rather
                than one object's motion, so they carry over to a new object (`stages.push.modules`).
        """
        unknown = set(self.experts) - {"global", "local", "shape"}
        if unknown or "global" not in self.experts:
            raise ValueError(f"experts must include 'global' and be among global, local, shape; got {self.experts}")
        if self.shape_judges not in SHAPE_JUDGES:
            raise ValueError(f"shape_judges must be one of {', '.join(SHAPE_JUDGES)}; got {self.shape_judges!r}")
        if self.local_judges not in LOCAL_JUDGES:
            raise ValueError(f"local_judges must be one of {', '.join(LOCAL_JUDGES)}; got {self.local_judges!r}")
        if self.bandwidth_search not in BANDWIDTH_SEARCHES:
            raise ValueError(f"bandwidth_search must be one of {', '.join(BANDWIDTH_SEARCHES)}; "
                             f"got {self.bandwidth_search!r}")
        if self.shape_headings < 1:
            raise ValueError(f"shape_headings must be at least 1, got {self.shape_headings}")
        factors, self.bandwidth_scores_ = tuple(self.bandwidth_factors), []
        if self.bandwidth_search == "open_loop" and self.bandwidth_scales:
            factors, self.bandwidth_scores_ = select_factors(self, trials, transfer_trials)
        self.bandwidth_factors_ = factors
        samples = [training_samples(trial, self.finger_radius, self.shape_headings) for trial in trials]
        transferred = [training_samples(trial, self.finger_radius, self.shape_headings) for trial in transfer_trials]
        outcome_bandwidths = {**OUTCOME_BANDWIDTHS, "shape": SHAPE_JUDGES[self.shape_judges],
                              "local": LOCAL_JUDGES[self.local_judges]}
        self.experts_, self.bandwidth_scales_ = {}, {}
        for name in self.experts:
            learned_from = samples if name == "global" else samples + transferred
            X, Y, groups = _stacked(learned_from, name)
            if len(Y) == 0:  # a shape expert of pushes that never touch the object: the others predict
                continue
            scales = factors
            expert = ConditionalKDE(n_neighbours=self.n_neighbours, prior_distance=self.prior_distance,
                                    prior_width=self.prior_width, floor_distance=self.floor_distance)
            start = {"y_bandwidth": tuple(np.multiply(outcome_bandwidths[name], factors[0])),
                     "x_bandwidth": tuple(np.multiply(CONDITIONING_BANDWIDTHS[name], factors[1]))}
            expert.set_params(**start)
            if self.bandwidth_search == "likelihood" and self.bandwidth_scales and len(np.unique(groups)) >= 2:
                scores = select_bandwidths(expert, *evenly(self.tuning_samples, X, Y, groups), self.bandwidth_scales)
                best = max(scores, key=lambda row: row["log_likelihood"])
                scales = (factors[0] * best["outcome_scale"], factors[1] * best["conditioning_scale"])
                self.bandwidth_scores_ += [{"expert": name, **row} for row in scores]
                expert.set_params(y_bandwidth=tuple(np.multiply(start["y_bandwidth"], best["outcome_scale"])),
                                  x_bandwidth=tuple(np.multiply(start["x_bandwidth"], best["conditioning_scale"])))
            self.bandwidth_scales_[name] = scales
            self.experts_[name] = expert.fit(X, Y)
        return super().fit(trials)

    def chosen_settings(self) -> dict[str, float]:
        """The chosen factors of the start bandwidths (per expert, for a likelihood search)."""
        if self.bandwidth_search == "likelihood":
            return {f"{name}_{kind}_scale": scales[i] for name, scales in self.bandwidth_scales_.items()
                    for i, kind in enumerate(("outcome", "conditioning"))}
        return {"outcome_scale": self.bandwidth_factors_[0], "conditioning_scale": self.bandwidth_factors_[1]}

    def predict_trajectory(self, model: ObjectModel, T_world_object_0: np.ndarray, finger: np.ndarray,
                           yaw: float | None = None) -> np.ndarray:
        """As the base class, with the optimiser's random stream restarted for each push, so a
        prediction does not depend on which pushes were predicted before it."""
        self._rng = np.random.default_rng(self.random_state)
        return super().predict_trajectory(model, T_world_object_0, finger, yaw)

    def predict_step(self, model: ObjectModel, T_world_object, finger, finger_next, yaw) -> np.ndarray:
        step = self._step(model, T_world_object, finger, finger_next, yaw)
        rng = getattr(self, "_rng", None)
        if rng is None:  # a single step, outside a trajectory
            rng = self._rng = np.random.default_rng(self.random_state)
        best, _ = maximise_product([step.log_product], bounds_around(step.outcomes, MOTION_BANDWIDTH),
                                   np.stack(step.guesses), rng=rng, popsize=self.popsize, maxiter=self.maxiter)
        return T_world_object @ se3.from_euler6(best)

    def sample_steps(self, model: ObjectModel, T_world_objects, finger, finger_next, yaw,
                     rng: np.random.Generator | int | None = None, proposals: int = 4) -> np.ndarray:
        """(P, 4, 4): each of P object poses after one step, drawn from the product of experts
        conditioned on that pose: `proposals` draws from its global expert, one of them chosen by
        the other experts' densities (importance resampling with the global expert as proposal).
        A tracker's particles each move by their own draw (`stages.track.motion_models`)."""
        rng = np.random.default_rng(rng)
        T = np.asarray(T_world_objects, dtype=float)
        count, experts = len(T), self.experts_
        fingers, nexts = np.broadcast_to(finger, (count, 3)), np.broadcast_to(finger_next, (count, 3))
        global_ = experts["global"].condition(frames.global_features(T, fingers, nexts, yaw))
        draws = experts["global"].sample(global_, proposals, rng)  # (P, proposals, 6)
        motions = se3.from_euler6(draws)
        log_weights = np.zeros(draws.shape[:-1])
        if "local" in experts:
            T_B_Bl, gap = frames.contact_frames(model, T, fingers, self.finger_radius)
            local = experts["local"].condition(frames.local_features(T_B_Bl, gap, T, fingers, nexts))
            in_local = frames.motion_in_frames(motions, T_B_Bl[:, None])
            log_weights += log_density(local, se3.to_euler6(in_local, assume_valid=True))
        if "shape" in experts:
            T_B_S = frames.shape_frames(model)
            levelled = frames.levelled_frames(T, T_B_S)  # (P, K, 4, 4)
            shape = experts["shape"].condition(frames.shape_features(T, T_B_S).reshape(count * len(T_B_S), -1))
            in_shape = se3.to_euler6(frames.motion_in_frames(motions[:, None], levelled[:, :, None]), assume_valid=True)
            log_weights += log_density(shape, in_shape.reshape(count * len(T_B_S), proposals, 6)).reshape(
                count, len(T_B_S), proposals).sum(axis=1)
        chosen = np.argmax(log_weights + rng.gumbel(size=log_weights.shape), axis=1)  # one draw per pose, by weight
        return T @ motions[np.arange(count), chosen]

    def _step(self, model: ObjectModel, T_world_object, finger, finger_next, yaw) -> "_Step":
        """Every expert conditioned on one step's situation, and the product's log density."""
        T = np.asarray(T_world_object)[None]
        experts = self.experts_
        global_ = experts["global"].condition(frames.global_features(T, finger[None], finger_next[None], yaw)[0])
        # Frames rigidly attached to B whose motion an expert judges, with its conditionals.
        attached: list[tuple[np.ndarray, Conditioned]] = []
        if "local" in experts:
            T_B_Bl, gap = frames.contact_frames(model, T, finger[None], self.finger_radius)
            attached.append((T_B_Bl, experts["local"].condition(
                frames.local_features(T_B_Bl, gap, T, finger[None], finger_next[None]))))
        if "shape" in experts:
            T_B_S = frames.shape_frames(model)
            attached.append((frames.levelled_frames(T, T_B_S)[0],
                             experts["shape"].condition(frames.shape_features(T, T_B_S)[0])))
        T_B_X = np.concatenate([frame for frame, _ in attached]) if attached else np.zeros((0, 4, 4))
        T_X_B = se3.inverse(T_B_X)
        # Every expert of the step in one stack: one density evaluation per generation.
        everyone = concatenate([global_] + [c for _, c in attached])

        def log_product(candidates: np.ndarray) -> np.ndarray:
            motions = frames.motion_in_frames(se3.from_euler6(candidates)[None], T_B_X[:, None], T_X_B[:, None])
            in_frames = np.concatenate([candidates[None], se3.to_euler6(motions, assume_valid=True)])
            return log_density(everyone, in_frames).sum(axis=0)

        # Every expert's neighbours, seen as object motions, bound the search and seed it.
        outcomes = [global_.outcomes]
        for frame, c in attached:  # (frames, k, 6) neighbour motions in each frame, back in B
            in_frames = se3.from_euler6(c.outcomes.reshape(len(frame), -1, 6))
            back_in_B = frame[:, None] @ in_frames @ se3.inverse(frame)[:, None]
            outcomes.extend(se3.to_euler6(back_in_B, assume_valid=True))
        guesses = [experts["global"].mode(global_)] + [outcome[0] for outcome in outcomes[1:]]
        return _Step(log_product, outcomes, guesses)


class _Step(NamedTuple):
    log_product: Callable[[np.ndarray], np.ndarray]
    outcomes: list[np.ndarray]
    guesses: list[np.ndarray]


def _stacked(samples: list[dict], name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One expert's (conditioning, outcome) pairs of every trial's samples, and the trial of each."""
    X = np.concatenate([s[name][0] for s in samples])
    Y = np.concatenate([s[name][1] for s in samples])
    groups = np.concatenate([np.full(len(s[name][0]), i) for i, s in enumerate(samples)])
    return X, Y, groups


def select_bandwidths(expert: ConditionalKDE, X: np.ndarray, Y: np.ndarray, groups: np.ndarray, scales,
                      folds: int = 3) -> list[dict]:
    """Held-out log-likelihood per step (nats) of `expert` with its bandwidths scaled, for every
    pair of outcome and conditioning factors in `scales`: scikit-learn's `GridSearchCV`, folds
    grouped by push (the steps of one push are not independent)."""
    from sklearn.model_selection import GridSearchCV, GroupKFold

    distinct = len(np.unique(groups))
    if distinct < 2:
        raise ValueError(f"a bandwidth search needs samples from at least 2 pushes, got {distinct}")
    pairs = [(y, x) for y in scales for x in scales]
    grid = [{"y_bandwidth": [tuple(np.multiply(expert.y_bandwidth, y))],
             "x_bandwidth": [tuple(np.multiply(expert.x_bandwidth, x))]} for y, x in pairs]
    search = GridSearchCV(expert, grid, cv=GroupKFold(min(folds, distinct))).fit(X, Y, groups=groups)
    results = search.cv_results_
    return [{"outcome_scale": y, "conditioning_scale": x, "log_likelihood": float(results["mean_test_score"][i]),
             "sd_over_folds": float(results["std_test_score"][i])} for i, (y, x) in enumerate(pairs)]


def select_factors(predictor: ExpertPredictor, trials: list[PushTrial], transfer_trials: list[PushTrial] = ()
                   ) -> tuple[tuple[float, float], list[dict]]:
    """The (outcome, conditioning) factors of the start bandwidths whose product of experts
    predicts held-out training pushes best open loop, and every candidate's score.

    Up to `tuning_pushes` of the pushes, spread evenly over them, are held out; candidates learn
    from the rest (and the transfer pushes) and predict each held-out push from its observed start
    along its planned finger path, scored by E_av^norm against the observed poses: the error the
    experiments measure, which a one-step likelihood does not foresee. The search moves one factor
    at a time, outcome then conditioning, over `bandwidth_scales` about the current factors, and
    takes a candidate only when it beats the current one by more than the standard error of the
    paired differences over the held-out pushes: a handful of pushes cannot tell near-equal
    settings apart, and then the start stands. Too few pushes to hold two out (fewer than 8): the
    start, and no scores.
    """
    from sklearn.base import clone

    start = (float(predictor.bandwidth_factors[0]), float(predictor.bandwidth_factors[1]))
    count = min(predictor.tuning_pushes, len(trials) // 4)
    if count < 2:
        return start, []
    held = set(np.linspace(0, len(trials) - 1, count).round().astype(int).tolist())
    learn = [t for i, t in enumerate(trials) if i not in held]
    judged = [trials[i] for i in sorted(held)]
    errors: dict[tuple[float, float], np.ndarray] = {}

    def held_out_errors(factors: tuple[float, float]) -> np.ndarray:
        if factors not in errors:
            candidate = clone(predictor).set_params(bandwidth_search="none", bandwidth_factors=factors)
            candidate.fit(learn, transfer_trials)
            errors[factors] = np.array([held_out_error(candidate, trial) for trial in judged])
        return errors[factors]

    current = start
    for axis in (0, 1):
        for scale in predictor.bandwidth_scales:
            factors = tuple(float(f * scale) if i == axis else f for i, f in enumerate(current))
            if factors == current:
                continue
            gain = held_out_errors(current) - held_out_errors(factors)
            gain = gain[np.isfinite(gain)]
            if len(gain) > 1 and gain.mean() > gain.std(ddof=1) / np.sqrt(len(gain)):
                current = factors
    rows = [{"outcome_scale": f[0], "conditioning_scale": f[1], "held_out_pushes": len(judged),
             "E_av_norm": float(np.nanmean(e)), "chosen": f == current} for f, e in errors.items()]
    return current, rows


def held_out_error(predictor: PushPredictor, trial: PushTrial) -> float:
    """E_av^norm of the predictor's open-loop prediction of a push it did not learn from, from the
    observed start along the planned finger path, against the observed poses."""
    predicted = predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.planned_finger)
    points = trial.model.sample_points(HELD_OUT_POINTS, np.random.default_rng(0))
    return metrics.trajectory_errors(predicted, trial.T_world_object, points)["E_av_norm"]


def bandwidth_likelihoods(trials: list[PushTrial], scales=BANDWIDTH_SCALES, finger_radius: float = 0.01,
                          folds: int = 5) -> list[dict]:
    """Held-out log-likelihood of each expert's one-step motions, its start bandwidths scaled
    (`select_bandwidths` with `folds` folds, on every sample). One row per expert and pair of
    scales, mean and spread over folds of the mean log density per step [nats]."""
    samples = [training_samples(trial, finger_radius) for trial in trials]
    rows = []
    for name in CONDITIONING_BANDWIDTHS:
        X, Y, groups = _stacked(samples, name)
        expert = ConditionalKDE(x_bandwidth=CONDITIONING_BANDWIDTHS[name], y_bandwidth=OUTCOME_BANDWIDTHS[name])
        scores = select_bandwidths(expert, X, Y, groups, scales, folds)
        best = max(row["log_likelihood"] for row in scores)
        rows += [{"expert": name, "samples": len(X), "outcome scale": row["outcome_scale"],
                  "conditioning scale": row["conditioning_scale"], "log-lik per step": row["log_likelihood"],
                  "sd over folds": row["sd_over_folds"], "best": row["log_likelihood"] == best} for row in scores]
    return rows
