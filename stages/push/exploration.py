"""Exploration: choose the next push by what the modules expect it to tell about the context.

The work plan asks how the mixture learner "should explore an object most effectively so as to
identify a context". A push on which every module predicts the same motion tells nothing about
which module is right, however well it is executed; one on which they disagree separates them,
unless the modules err on it by as much as they disagree. Two scores, each in the units the
evidence is (log likelihood under the modules' residual densities):

- `information`: the expected information about the context (the prior's entropy less the
  expected entropy after the push). Outcomes are drawn from each module's predictive
  distribution: its open-loop predicted motion over each window in which it expects contact,
  off by a residual of the kind it made on its own context's held-out windows pushed as far
  (`Spread`), and every module's posterior follows them as it would follow the evidence.
- `disagreement`: the log likelihood each module would lose, under its own density, if another
  module's predicted motion came true exactly (`divergences`), weighted by the posterior: the
  same without the modules' errors. (A score in metres of the objects' points instead, tried
  first, prefers the long slides of a push over a toppling that moves the points less but that
  no module but the cylinder's can explain.)

Both rest on open-loop predictions of the whole push, while the evidence restarts each window
from the observed pose. A session offers a few candidate pushes of one object, pushes until the
posterior is sure of a module, and counts the pushes; the same candidates are also tried by the
other policies, one of them random.

Whole pushes leave a policy little room: a random one identifies the context in the first push
in nineteen sessions of twenty. So the sessions are also run on `short` pushes, each stopped at
the end of its first window in which the finger reaches the object where it rests (`shortened`):
one window of contact carries less evidence, and which push it is matters more.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import joblib
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy.special import logsumexp  # noqa: E402
from scipy.stats import binomtest  # noqa: E402

from stages.common.figures import save_figure  # noqa: E402
from stages.common.parquet_io import write_table  # noqa: E402
from stages.push import frames  # noqa: E402
from stages.push.contexts import Calibration, ResidualDensity, contact_evidence, posterior_path  # noqa: E402
from stages.push.experts import CONTACT_GAP  # noqa: E402
from stages.push.library_stages import trials_of  # noqa: E402
from stages.push.trials import PushTrial  # noqa: E402
from stages.push.windows import RESIDUALS, WINDOW_STEPS, pose_residuals, window_contact, window_starts  # noqa: E402

IDENTIFIED = 0.9  # a context is identified when its module is the most probable with at least this
OUTCOME_SAMPLES = 64  # outcomes drawn from each module per candidate push, for its expected information
NEAREST_WINDOWS = 0.2  # share of a module's held-out windows, of the nearest finger travel, an error is drawn from
POLICIES = ("information", "disagreement", "random")
LENGTHS = ("whole", "short")  # of the candidate pushes (`shortened`)
POLICY_COLORS = {"information": (0.1, 0.6, 0.2), "disagreement": (0.2, 0.4, 0.8), "random": (0.5, 0.5, 0.5)}


def window_motions(poses: np.ndarray) -> np.ndarray:
    """(W, 4, 4) the motion over each window of a (T, 4, 4) pose path: the displacement of the
    object's origin and its rotation in the world frame, so that two paths' motions compare as
    their ends would from one start (`pose_residuals`)."""
    poses = np.asarray(poses)
    starts = window_starts(len(poses))
    start, end = poses[starts], poses[starts + WINDOW_STEPS]
    motions = np.repeat(np.eye(4)[None], len(starts), axis=0)
    motions[:, :3, :3] = end[:, :3, :3] @ np.swapaxes(start[:, :3, :3], -1, -2)
    motions[:, :3, 3] = end[:, :3, 3] - start[:, :3, 3]
    return motions


def divergences(predictions: np.ndarray, densities: list[ResidualDensity]) -> np.ndarray:
    """(M, M) log likelihood [nats] module j would lose over the push if module m's prediction came
    true (row m, column j): the window residuals of j's predicted motion against m's, judged
    under j's density against a residual of zero. Predictions (M, T, 4, 4), open loop."""
    motions = [window_motions(p) for p in predictions]
    loss = np.zeros((len(predictions), len(predictions)))
    for j, density in enumerate(densities):
        best = density.log_likelihood(np.zeros(len(RESIDUALS)))
        for m, motion in enumerate(motions):
            loss[m, j] = np.sum(best - density.log_likelihood(pose_residuals(motion, motions[j])))
    return loss


def disagreement(divergence: np.ndarray, weights: np.ndarray) -> float:
    """Posterior-weighted mean of the (M, M) `divergences` of a push over pairs of modules [nats]."""
    weights = np.asarray(weights) / np.sum(weights)
    return float(weights @ divergence @ weights)


@dataclass(frozen=True)
class Spread:
    """How far off a module's predictions of its own context fall, by how far the finger pushes:
    its window residuals on held-out pushes of its own object, beside the finger's travel into
    the object over each window (`finger_travel`, known from the plan before a push is made).
    Window errors grow with the motion (a module is off by 3 mm over a window of a few
    millimetres of motion and by 9 mm over one of 3 cm, for the box), so a prediction is expected
    to be off as its module was on windows pushed as far."""

    travel: np.ndarray  # (N,) the finger's travel into the object over each window, m
    residuals: np.ndarray  # (N, 6) the module's residual on that window

    def draw(self, travel: np.ndarray, samples: int, rng: np.random.Generator) -> np.ndarray:
        """(samples, len(travel), 6) residuals for windows of `travel` metres, each drawn from the
        `NEAREST_WINDOWS` share of held-out windows of the nearest travel."""
        k = max(1, int(np.ceil(NEAREST_WINDOWS * len(self.travel))))
        nearest = np.argsort(np.abs(self.travel[None, :] - np.asarray(travel)[:, None]), axis=1)[:, :k]  # (w, k)
        picks = nearest[np.arange(len(travel))[None, :], rng.integers(k, size=(samples, len(travel)))]
        return self.residuals[picks]


def finger_travel(trial: PushTrial, finger_radius: float) -> np.ndarray:
    """(W,) how far the finger moves over each window once it has reached the object where it
    rests before the push: the push's planned reach into the object, which the object's motion
    and a module's error grow with."""
    rest = np.repeat(np.asarray(trial.T_world_object[:1]), len(trial.finger), axis=0)
    _, gap = frames.contact_frames(trial.model, rest, trial.finger, finger_radius)
    reached = np.nonzero(gap <= CONTACT_GAP)[0]
    steps = np.linalg.norm(np.diff(trial.finger, axis=0), axis=1)
    steps[:reached[0] if len(reached) else len(steps)] = 0.0  # before it reaches the object (or all of a miss)
    return np.array([steps[s:s + WINDOW_STEPS].sum() for s in window_starts(len(trial.finger))])


def own_spreads(parts: list[dict], trials: dict[int, PushTrial], names: list[str], finger_radius: float
                ) -> list[Spread]:
    """Per module, its `Spread` on the windows of contact of held-out pushes of its own object
    (judged parts as `library_stages.judge_pushes` keeps them, `trials` by id)."""
    travel, residuals = [[] for _ in names], [[] for _ in names]
    for part in parts:
        for push in part["pushes"]:
            m, contact = names.index(push["object"]), push["contact"]
            travel[m].append(finger_travel(trials[push["trial"]], finger_radius)[contact])
            residuals[m].append(push["residuals"][m][contact])
    return [Spread(np.concatenate(d) if d else np.zeros(0), np.concatenate(r) if r else np.zeros((0, len(RESIDUALS))))
            for d, r in zip(travel, residuals)]


def outcome_likelihoods(predictions: np.ndarray, contact: np.ndarray, travel: np.ndarray,
                        densities: list[ResidualDensity], spreads: list[Spread], rng: np.random.Generator,
                        samples: int = OUTCOME_SAMPLES) -> np.ndarray:
    """(M, S, M) the log likelihood [nats] each module (last axis) would give `samples` outcomes of
    a push drawn from each module's predictive distribution (first axis).

    An outcome of module m is its predicted motion over each window it expects contact in, off by
    a residual of m's own `Spread` for a window pushed as far: a module that often errs on
    its own context (a toppling cylinder's) is expected to err as much on this push. Module j
    judges the outcome by its residual against j's predicted motion under j's density, as the
    evidence will (the residuals are composed to first order, by adding them).

    Args:
        predictions: (M, T, 4, 4) each module's open-loop prediction of the push.
        contact: (M, W) the windows in which each module's prediction has the finger touch the object.
        travel: (W,) the push's `finger_travel`.
    """
    motions = [window_motions(p) for p in predictions]
    n = len(predictions)
    likelihoods = np.zeros((n, samples, n))
    for m in range(n):
        windows = np.nonzero(contact[m])[0]
        if not len(windows) or not len(spreads[m].travel):
            continue
        noise = spreads[m].draw(travel[windows], samples, rng)  # (S, w, 6)
        for j, density in enumerate(densities):
            apart = pose_residuals(motions[m][windows], motions[j][windows])  # (w, 6)
            likelihoods[m, :, j] = density.log_likelihood(apart[None] + noise).sum(axis=1)
    return likelihoods


def expected_information(likelihoods: np.ndarray, log_prior: np.ndarray, temperature: float) -> float:
    """The information a push is expected to give about the context [nats]: the prior's entropy
    less the expected entropy after it, each module taken as the truth as often as the prior
    believes in it, over the outcomes `outcome_likelihoods` drew from it."""
    prior = np.exp(log_prior)
    log_posterior = log_prior[None, None, :] + temperature * likelihoods
    log_posterior -= logsumexp(log_posterior, axis=2, keepdims=True)
    own = np.einsum("msm->ms", log_posterior).mean(axis=1)  # log posterior of the module the outcome is from
    return float(prior @ own - prior @ log_prior)


def predicted_contact(trial: PushTrial, predictions: np.ndarray, finger_radius: float) -> np.ndarray:
    """(M, W) the windows in which each module's open-loop prediction has the finger touch the object."""
    return np.stack([window_contact(replace(trial, T_world_object=p), finger_radius) for p in predictions])


def shortened(trial: PushTrial, push: dict, finger_radius: float) -> tuple[PushTrial, dict]:
    """The push stopped at the end of its first window in which the finger reaches the object
    where it rests (planned: `finger_travel`), and its judged entry (`library_stages.judge_pushes`)
    cut to match; a push that never reaches the object is kept whole. What was recorded up to
    then is what a push stopped there would have recorded."""
    reaching = np.nonzero(finger_travel(trial, finger_radius) > 0)[0]
    if not len(reaching):
        return trial, push
    windows = int(reaching[0]) + 1
    steps = windows * WINDOW_STEPS + 1
    short = PushTrial(trial.trial, trial.model, trial.T_world_object[:steps], trial.finger[:steps],
                      trial.T_world_object_true[:steps], trial.planned_finger[:steps])
    return short, {**push, "residuals": push["residuals"][:, :windows], "contact": push["contact"][:windows],
                   "predictions": push["predictions"][:, :steps]}


def run_session(candidates: list[dict], log_likelihoods: list[np.ndarray], truth: int, temperature: float,
                policy: str, rng: np.random.Generator) -> list[dict]:
    """Push one object until its module is identified or the candidates run out.

    Args:
        candidates: per candidate push, its (M, M) `divergences` under "divergence" and its
            (M, S, M) `outcome_likelihoods` under "outcomes".
        log_likelihoods: per candidate push, (M, W) each module's window evidence
            (`contact_evidence`), which the session sees only once the push is made.
        truth: index of the object's own module.
        policy: one of `POLICIES`: "information" (the push of most expected information
            first), "disagreement" (of most disagreement first) or "random".

    Returns:
        One row per push made: the order, the candidate chosen, its score, the posterior of the
        truth and whether the context counts as identified after it.
    """
    if policy not in POLICIES:
        raise ValueError(f"policy must be one of {', '.join(POLICIES)}, got '{policy}'")
    n_modules = len(log_likelihoods[0])
    log_prior = np.full(n_modules, -np.log(n_modules))
    left = list(range(len(candidates)))
    rows = []
    while left:
        if policy == "information":
            scores = [expected_information(candidates[c]["outcomes"], log_prior, temperature) for c in left]
        else:
            scores = [disagreement(candidates[c]["divergence"], np.exp(log_prior)) for c in left]
        pick = int(rng.integers(len(left))) if policy == "random" else int(np.argmax(scores))
        chosen = left.pop(pick)
        posterior = posterior_path(log_likelihoods[chosen], log_prior, temperature)[-1]
        log_prior = np.log(np.maximum(posterior, 1e-300))
        identified = bool(posterior.argmax() == truth and posterior[truth] >= IDENTIFIED)
        rows.append({"push": len(rows) + 1, "candidate": chosen, "score": scores[pick],
                     "posterior_true": float(posterior[truth]), "identified": identified})
        if identified:
            break
    return rows


def explore(out_dir: Path, inputs: dict, *, sessions: int, candidates: int, seed: int, finger_radius: float) -> dict:
    """Stage `explore`: per known object and push length (`LENGTHS`), `sessions` sessions that each
    offer `candidates` pool pushes, pushed by each of `POLICIES` until the context is identified
    (the same candidates for both lengths). The modules' predictive
    spread is their residuals on the validation pushes (`inputs["spread"]`).
    Writes `tables/self_extend_exploration.parquet` (one row per push made), its summary
    `tables/self_extend_exploration_summary.parquet`, the paired comparison of the policies
    `tables/self_extend_exploration_comparison.parquet` and `figures/self_extend_exploration.png`."""
    calibration = Calibration.from_json(Path(inputs["calibration"][0]).read_text())
    parts = [joblib.load(path) for path in inputs["judged"]]
    names = parts[0]["modules"]
    densities = [calibration.density(name) for name in names]
    spreads = own_spreads([joblib.load(path) for path in inputs["spread"]],
                          {t.trial: t for t in trials_of(inputs, "validation")}, names, finger_radius)
    rows = []
    for part, length in [(part, length) for part in parts for length in LENGTHS]:
        object = part["pushes"][0]["object"]
        trials = {t.trial: t for t in trials_of(inputs, "pool", object)}
        if length == "short":
            cut = [shortened(trials[push["trial"]], push, finger_radius) for push in part["pushes"]]
            trials, pushes = {t.trial: t for t, _ in cut}, [push for _, push in cut]
        else:
            pushes = part["pushes"]
        evidence = [contact_evidence(np.stack([d.log_likelihood(r) for d, r in zip(densities, push["residuals"])]),
                                     push["contact"]) for push in pushes]
        outcome_rng = np.random.default_rng([seed, 1])
        scored = [{"divergence": divergences(push["predictions"], densities),
                   "outcomes": outcome_likelihoods(
                       push["predictions"], predicted_contact(trials[push["trial"]], push["predictions"], finger_radius),
                       finger_travel(trials[push["trial"]], finger_radius), densities, spreads, outcome_rng)}
                  for push in pushes]
        rng = np.random.default_rng(seed)
        for session in range(sessions):
            offered = rng.choice(len(pushes), size=min(candidates, len(pushes)), replace=False)
            for policy in POLICIES:
                made = run_session([scored[i] for i in offered], [evidence[i] for i in offered],
                                   names.index(object), calibration.temperature, policy,
                                   np.random.default_rng([seed, session]))
                rows.extend({"length": length, "object": object, "session": session, "policy": policy,
                             "candidates": len(offered),
                             "trial": pushes[offered[r["candidate"]]]["trial"],
                             **{k: v for k, v in r.items() if k != "candidate"}} for r in made)
    table = pd.DataFrame(rows)
    write_table(table, out_dir / "tables" / "self_extend_exploration.parquet", "self_extend_exploration")
    summary = exploration_summary(table)
    write_table(summary, out_dir / "tables" / "self_extend_exploration_summary.parquet",
                "self_extend_exploration_summary")
    write_table(policy_comparison(table), out_dir / "tables" / "self_extend_exploration_comparison.parquet",
                "self_extend_exploration_comparison")
    plot_exploration(summary, out_dir / "figures" / "self_extend_exploration.png")
    return {f"pushes[{r.length}/{r.object}:{r.policy}]": round(float(r.pushes_mean), 2) for r in summary.itertuples()}


def exploration_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per push length, object and policy: sessions, how many identified the context, and the
    pushes it took (sessions that never identified it count all the pushes they made)."""
    last = table.groupby(["length", "object", "policy", "session"], sort=False).last().reset_index()
    rows = []
    for (length, object, policy), group in last.groupby(["length", "object", "policy"], sort=False):
        rows.append({"length": length, "object": object, "policy": policy, "sessions": len(group),
                     "identified": int(group["identified"].sum()), "pushes_mean": float(group["push"].mean()),
                     "pushes_median": float(group["push"].median()),
                     "first_push_identified": float((group["identified"] & (group["push"] == 1)).mean())})
    return pd.DataFrame(rows)


def policy_comparison(table: pd.DataFrame) -> pd.DataFrame:
    """Per push length and policy other than random, per object and over all: session by session
    (the same candidates for every policy), how often it needed fewer pushes than random, as
    many, or more, and the two-sided sign test of fewer against more."""
    pushes = table.groupby(["length", "object", "session", "policy"], sort=False)["push"].max().unstack("policy")
    rows = []
    for (length, of_length), policy in [(g, p) for g in pushes.groupby(level="length", sort=False)
                                        for p in POLICIES if p != "random" and p in pushes]:
        for object, group in [*of_length.groupby(level="object", sort=False), ("all", of_length)]:
            fewer = int((group[policy] < group["random"]).sum())
            more = int((group[policy] > group["random"]).sum())
            rows.append({"length": length, "object": object, "policy": policy, "sessions": len(group),
                         "pushes_policy": float(group[policy].mean()), "pushes_random": float(group["random"].mean()),
                         "fewer": fewer, "same": len(group) - fewer - more, "more": more,
                         "p_value": float(binomtest(fewer, fewer + more).pvalue) if fewer + more else 1.0})
    return pd.DataFrame(rows)


def plot_exploration(summary: pd.DataFrame, path: Path) -> None:
    """Mean pushes to identify each known object's context, by policy, one panel per push length."""
    objects = list(dict.fromkeys(summary["object"]))
    lengths = [length for length in LENGTHS if (summary["length"] == length).any()]
    figure, axes = plt.subplots(1, len(lengths), figsize=(5.2 * len(lengths), 4.0), dpi=120, sharey=True,
                                squeeze=False)
    width = 0.8 / len(POLICIES)
    for axis, length in zip(axes[0], lengths):
        for k, policy in enumerate(POLICIES):
            rows = summary[(summary["policy"] == policy) & (summary["length"] == length)]
            rows = rows.set_index("object").reindex(objects)
            axis.bar(np.arange(len(objects)) + (k - (len(POLICIES) - 1) / 2) * width, rows["pushes_mean"], width,
                     label=policy, color=POLICY_COLORS[policy])
        axis.set_xticks(np.arange(len(objects)), objects)
        axis.set_title(f"{length} pushes")
        axis.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("pushes until identified (mean)")
    axes[0][0].legend()
    figure.suptitle("exploration: pushes chosen by expected information, by disagreement, at random")
    save_figure(figure, path)
