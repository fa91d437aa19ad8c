"""Exploration: choose the next push by how strongly the modules disagree about its outcome.

The work plan asks how the mixture learner "should explore an object most effectively so as to
identify a context". A push on which every module predicts the same motion tells nothing about
which module is right, however well it is executed; one on which they disagree separates them.
The disagreement is measured in the units the evidence is: if module m's open-loop prediction of
a candidate push came true, each other module j would be judged on the difference of their
predicted motions over each window, under j's own residual density, and lose log likelihood by
it (`divergences`). The score is that loss averaged over pairs of modules weighted by the
posterior: the expected log Bayes factor the push would give against the wrong modules, which is
the expected information about the context for Gaussian predictions. (A score in metres of the
objects' points instead, tried first, prefers the long slides of a push over a toppling that
moves the points less but that no module but the cylinder's can explain.) A session offers a
few candidate pushes of one object, pushes until the posterior is sure of a module, and counts
the pushes; the same candidates are also tried in random order.
"""

from __future__ import annotations

from pathlib import Path

import joblib
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy.stats import binomtest  # noqa: E402

from stages.common.figures import save_figure  # noqa: E402
from stages.common.parquet_io import write_table  # noqa: E402
from stages.push.contexts import Calibration, ResidualDensity, contact_evidence, posterior_path  # noqa: E402
from stages.push.windows import RESIDUALS, WINDOW_STEPS, pose_residuals, window_starts  # noqa: E402

IDENTIFIED = 0.9  # a context is identified when its module is the most probable with at least this
POLICY_COLORS = {"disagreement": (0.1, 0.6, 0.2), "random": (0.5, 0.5, 0.5)}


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


def run_session(divergence: list[np.ndarray], log_likelihoods: list[np.ndarray], truth: int, temperature: float,
                policy: str, rng: np.random.Generator) -> list[dict]:
    """Push one object until its module is identified or the candidates run out.

    Args:
        divergence: per candidate push, its (M, M) `divergences`.
        log_likelihoods: per candidate push, (M, W) each module's window evidence
            (`contact_evidence`), which the session sees only once the push is made.
        truth: index of the object's own module.
        policy: "disagreement" (most disagreement first) or "random".

    Returns:
        One row per push made: the order, the candidate chosen, its score, the posterior of the
        truth and whether the context counts as identified after it.
    """
    if policy not in ("disagreement", "random"):
        raise ValueError(f"policy must be 'disagreement' or 'random', got '{policy}'")
    n_modules = len(log_likelihoods[0])
    log_prior = np.full(n_modules, -np.log(n_modules))
    left = list(range(len(divergence)))
    rows = []
    while left:
        weights = np.exp(log_prior)
        scores = [disagreement(divergence[c], weights) for c in left]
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


def explore(out_dir: Path, inputs: dict, *, sessions: int, candidates: int, seed: int) -> dict:
    """Stage `explore`: per known object, `sessions` sessions that each offer `candidates` pool
    pushes, pushed by module disagreement and in random order until the context is identified.
    Writes `tables/self_extend_exploration.parquet` (one row per push made), its summary
    `tables/self_extend_exploration_summary.parquet`, the paired comparison of the policies
    `tables/self_extend_exploration_comparison.parquet` and `figures/self_extend_exploration.png`."""
    calibration = Calibration.from_json(Path(inputs["calibration"][0]).read_text())
    rows = []
    for path in inputs["judged"]:
        part = joblib.load(path)
        names, pushes = part["modules"], part["pushes"]
        object = pushes[0]["object"]
        densities = [calibration.density(name) for name in names]
        evidence = [contact_evidence(np.stack([d.log_likelihood(r) for d, r in zip(densities, push["residuals"])]),
                                     push["contact"]) for push in pushes]
        divergence = [divergences(push["predictions"], densities) for push in pushes]
        rng = np.random.default_rng(seed)
        for session in range(sessions):
            offered = rng.choice(len(pushes), size=min(candidates, len(pushes)), replace=False)
            for policy in ("disagreement", "random"):
                made = run_session([divergence[i] for i in offered], [evidence[i] for i in offered],
                                   names.index(object), calibration.temperature, policy,
                                   np.random.default_rng([seed, session]))
                rows.extend({"object": object, "session": session, "policy": policy, "candidates": len(offered),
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
    return {f"pushes[{r.object}:{r.policy}]": round(float(r.pushes_mean), 2) for r in summary.itertuples()}


def exploration_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per object and policy: sessions, how many identified the context, and the pushes it took
    (sessions that never identified it count all the pushes they made)."""
    last = table.groupby(["object", "policy", "session"], sort=False).last().reset_index()
    rows = []
    for (object, policy), group in last.groupby(["object", "policy"], sort=False):
        rows.append({"object": object, "policy": policy, "sessions": len(group),
                     "identified": int(group["identified"].sum()), "pushes_mean": float(group["push"].mean()),
                     "pushes_median": float(group["push"].median()),
                     "first_push_identified": float((group["identified"] & (group["push"] == 1)).mean())})
    return pd.DataFrame(rows)


def policy_comparison(table: pd.DataFrame) -> pd.DataFrame:
    """Per object and over all: session by session (the same candidates for both policies), how
    often choosing by disagreement needed fewer pushes than random, as many, or more, and the
    two-sided sign test of fewer against more."""
    pushes = table.groupby(["object", "session", "policy"], sort=False)["push"].max().unstack("policy")
    rows = []
    for object, group in [*pushes.groupby(level="object", sort=False), ("all", pushes)]:
        fewer = int((group["disagreement"] < group["random"]).sum())
        more = int((group["disagreement"] > group["random"]).sum())
        rows.append({"object": object, "sessions": len(group),
                     "pushes_disagreement": float(group["disagreement"].mean()),
                     "pushes_random": float(group["random"].mean()), "fewer": fewer,
                     "same": len(group) - fewer - more, "more": more,
                     "p_value": float(binomtest(fewer, fewer + more).pvalue) if fewer + more else 1.0})
    return pd.DataFrame(rows)


def plot_exploration(summary: pd.DataFrame, path: Path) -> None:
    """Mean pushes to identify each known object's context, by policy."""
    objects = list(dict.fromkeys(summary["object"]))
    figure, axis = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    width = 0.38
    for k, policy in enumerate(("disagreement", "random")):
        rows = summary[summary["policy"] == policy].set_index("object").reindex(objects)
        axis.bar(np.arange(len(objects)) + (k - 0.5) * width, rows["pushes_mean"], width, label=policy,
                 color=POLICY_COLORS[policy])
    axis.set_xticks(np.arange(len(objects)), objects)
    axis.set_ylabel("pushes until identified (mean)")
    axis.set_title("exploration: pushes chosen by module disagreement vs random")
    axis.grid(alpha=0.3, axis="y")
    axis.legend()
    save_figure(figure, path)
