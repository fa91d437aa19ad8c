"""Stages of `push-self-extend`: the calibration, the learner's run over a sequence of objects,
the baselines it is measured against, and exploration (the library: `library_stages`).

Data sets of the run (the `dataset` column of the trials): `library` (pushes each known
object's module learns from), `oracle` (as many pushes of each new object, for the module the
library would have had if it knew it), `validation` (held-out pushes of the known objects that
the residual density, the posterior's temperature and the novelty threshold are chosen on),
`pool` (held-out candidate pushes of the known objects for exploration) and `sequence` (the
pushes the learner meets, visit by visit, in trial order).
"""

from __future__ import annotations

from pathlib import Path

import joblib
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from stages.common import metrics, se3  # noqa: E402
from stages.common.atomic import AtomicFile  # noqa: E402
from stages.common.figures import save_figure  # noqa: E402
from stages.common.parquet_io import read_table, write_table  # noqa: E402
from stages.common.rerun_log import Recording  # noqa: E402
from stages.push.contexts import (POOLED, Calibration, ResidualDensity, fit_temperature,  # noqa: E402
                                  held_out_likelihoods, posterior_path, steps_to_identify, visit_thresholds)
from stages.push.exploration import run_session  # noqa: E402
from stages.push.learner import SelfExtendingLearner  # noqa: E402
from stages.push.library_stages import object_of, trials_of  # noqa: E402
from stages.push.modules import Module, load_library, save_library, train_module, transferred_module  # noqa: E402
from stages.push.objects import load_object  # noqa: E402
from stages.push.simulate import SAMPLE_HZ  # noqa: E402
from stages.push.trials import PushTrial  # noqa: E402
from stages.push.windows import WINDOW_STEPS  # noqa: E402

POLICY_COLORS = {"disagreement": (0.1, 0.6, 0.2), "random": (0.5, 0.5, 0.5)}
CURVE_COLORS = {"transfer": (0.1, 0.6, 0.2), "scratch": (0.9, 0.5, 0.1), "oracle": (0.2, 0.4, 1.0)}


def calibrate(out_dir: Path, inputs: dict, *, false_creation_rate: float, max_visit: int) -> dict:
    """Stage `calibrate-contexts`: from the validation pushes, each module's residual density (and
    a pooled one for created modules), the posterior's temperature and the novelty thresholds (per
    module, the `false_creation_rate` prediction bound of its mean log likelihood per window of
    contact over visits of 1 … `max_visit` of its own object's pushes). A push is judged by its
    own module's density fitted without it. Writes `models/contexts.json`,
    `tables/self_extend_validation.parquet` (one row per validation push) and
    `tables/self_extend_thresholds.parquet`."""
    parts = [joblib.load(path) for path in inputs["judged"]]
    names = parts[0]["modules"]
    pushes = [push for part in parts for push in part["pushes"]]
    truths = [names.index(p["object"]) for p in pushes]
    own = {m: [i for i, t in enumerate(truths) if t == m] for m in range(len(names))}
    densities = {name: ResidualDensity.fit(np.concatenate([pushes[i]["residuals"][m] for i in own[m]]))
                 for m, name in enumerate(names)}
    densities[POOLED] = ResidualDensity.fit(np.concatenate([p["residuals"][t] for p, t in zip(pushes, truths)]))
    # Every push judged by the other modules' densities, and by its own module's left out of it.
    likelihoods = [np.stack([densities[n].log_likelihood(r) for n, r in zip(names, p["residuals"])]) for p in pushes]
    for m in own:
        for i, L in zip(own[m], held_out_likelihoods([pushes[i]["residuals"][m] for i in own[m]])):
            likelihoods[i][m] = L
    temperature, _ = fit_temperature(likelihoods, truths)
    thresholds = {name: visit_thresholds([likelihoods[i][m][pushes[i]["contact"]] for i in own[m]], max_visit,
                                         false_creation_rate) for m, name in enumerate(names)}
    pooled = held_out_likelihoods([p["residuals"][t] for p, t in zip(pushes, truths)])
    thresholds[POOLED] = visit_thresholds([L[p["contact"]] for L, p in zip(pooled, pushes)], max_visit,
                                          false_creation_rate)
    calibration = Calibration(densities, thresholds, temperature, false_creation_rate)
    rows = []
    for L, p, truth in zip(likelihoods, pushes, truths):
        posterior = posterior_path(L, temperature=temperature)
        best = int(posterior[-1].argmax())
        novelty = float(L[best, p["contact"]].mean()) if p["contact"].any() else np.nan
        rows.append({"object": p["object"], "trial": p["trial"], "identified": names[best],
                     "correct": best == truth, "steps_to_identify": steps_to_identify(posterior, truth),
                     "posterior_true": float(posterior[-1][truth]), "novelty": novelty,
                     "threshold": calibration.threshold(names[best], 1),
                     "would_create": bool(novelty < calibration.threshold(names[best], 1))})
    write_table(pd.DataFrame(rows), out_dir / "tables" / "self_extend_validation.parquet", "self_extend_validation")
    write_table(pd.DataFrame([{"module": name, "pushes": k + 1, "threshold": t} for name, values in thresholds.items()
                              for k, t in enumerate(values)]),
                out_dir / "tables" / "self_extend_thresholds.parquet", "self_extend_thresholds")
    with AtomicFile(out_dir / "models" / "contexts.json") as out:
        out.file.write(calibration.to_json().encode())
    return {"temperature": round(temperature, 4), "accuracy": round(float(np.mean([r["correct"] for r in rows])), 3),
            **{f"threshold[{name}]": round(t[0], 2) for name, t in thresholds.items()}}


def load_calibration(path: Path) -> Calibration:
    """The calibration `calibrate` kept in `models/contexts.json`."""
    return Calibration.from_json(Path(path).read_text())


def self_extend(out_dir: Path, inputs: dict, *, visits: list[list[int]], finger_radius: float, n_points: int,
                seed: int, blueprint: dict | None = None) -> dict:
    """Stage `self-extend`: the learner meets the sequence pushes visit by visit. Per push it
    predicts (before seeing it) and then observes. Writes `parts/learner.parquet` (one row per
    push), `tables/self_extend_posteriors.parquet` (the posterior after each window),
    `rerun/self_extend.rrd` and the library it ends with, `models/library-final/`.

    Args:
        visits: trial ids of the sequence, one list per visit of an object.
    """
    modules = load_library(inputs["library"][0].parent)
    calibration = load_calibration(inputs["calibration"][0])
    known = {m.name for m in modules}
    by_id = {t.trial: t for t in trials_of(inputs, "sequence")}
    learner = SelfExtendingLearner(modules, calibration, finger_radius, {"finger_radius": finger_radius})
    rows, posteriors = [], []
    with Recording(out_dir / "rerun" / "self_extend.rrd", "dexter", "push-self-extend", blueprint=blueprint) as rec:
        order = 0
        for visit, ids in enumerate(visits):
            learner.new_visit()
            for index, trial_id in enumerate(ids):
                trial = by_id[trial_id]
                cloud = trial.model.sample_points(n_points, np.random.default_rng(seed))
                predicted = learner.predict(trial)
                weights_before = dict(zip(learner.names, learner.weights()))
                decision = learner.observe(trial)
                errors = metrics.trajectory_errors(predicted, trial.T_world_object_true, cloud)
                truth = object_of(trial)
                rows.append({"order": order, "visit": visit, "push_in_visit": index, "trial": trial.trial,
                             "object": truth, "known": truth in known, "identified": decision.identified,
                             "created": decision.created, "refined": decision.refined or "",
                             "novelty": decision.novelty, "threshold": decision.threshold,
                             "modules": len(learner.modules),
                             "weight_top": max(weights_before.values()),
                             "module_before": max(weights_before, key=weights_before.get),
                             "steps_to_identify": steps_to_identify(decision.posterior, decision.modules.index(truth))
                             if truth in decision.modules else None,
                             "E_av_norm_mixture": errors["E_av_norm"]})
                for window, posterior in enumerate(decision.posterior):
                    posteriors.extend({"order": order, "trial": trial.trial, "object": truth, "window": window,
                                       "step": window * WINDOW_STEPS, "module": name, "posterior": float(p)}
                                      for name, p in zip(decision.modules, posterior))
                _log_push(rec, order, trial, predicted, decision)
                order += 1
    write_table(pd.DataFrame(rows), out_dir / "parts" / "learner.parquet", "self_extend_learner")
    write_table(pd.DataFrame(posteriors), out_dir / "tables" / "self_extend_posteriors.parquet",
                "self_extend_posteriors")
    save_library(learner.modules, out_dir / "models" / "library-final")
    return {"pushes": len(rows), "created": int(sum(r["created"] for r in rows)), "modules": len(learner.modules)}


def _log_push(rec: Recording, order: int, trial: PushTrial, predicted: np.ndarray, decision) -> None:
    """On one step timeline over the whole sequence: the push under `world/push_N` (the object as it
    moved, solid, and the mixture's prediction, a wireframe), the posterior over modules along it
    (one series per module) and a text event, a warning where a module is created."""
    base = order * (len(trial.finger) + WINDOW_STEPS)  # a gap of one window between pushes
    steps = base + np.arange(len(trial.finger))
    root = f"world/push_{order:03d}"
    vertices, faces = trial.model.mesh()
    rec.mesh(f"{root}/object", vertices, faces, color=trial.model.color)
    rec.pose_series(f"{root}/object", steps, steps / SAMPLE_HZ, *se3.to_pos_quat(trial.T_world_object_true))
    rec.wireframe(f"{root}/mixture", vertices, faces, color=(0.1, 0.9, 0.2))
    rec.pose_series(f"{root}/mixture", steps, steps / SAMPLE_HZ, *se3.to_pos_quat(predicted))
    rec.point_series(f"{root}/finger", steps, steps / SAMPLE_HZ, trial.finger, color=(0.95, 0.95, 0.95), radius=0.01)
    for window, posterior in enumerate(decision.posterior):
        step = base + window * WINDOW_STEPS
        rec.set_time(step, step / SAMPLE_HZ)
        for name, p in zip(decision.modules, posterior):
            rec.scalar(f"posterior/{name}", p)
    text = (f"push {order} (trial {trial.trial}, {object_of(trial)}): "
            + (f"created module {decision.identified}" if decision.created else f"identified {decision.identified}")
            + (f", refined {decision.refined}" if decision.refined else ""))
    rec.text("events", text, level="WARN" if decision.created else "INFO")


def baselines(out_dir: Path, inputs: dict, *, object: str, visits: list[list[int]], finger_radius: float,
              n_points: int, seed: int) -> dict:
    """Stage `baselines[OBJECT]`: on each sequence push of one object, the error of the oracle (the
    module trained on the object's `library` or `oracle` pushes), of a module trained from
    scratch on the object's earlier sequence pushes, and of a module initialised by transfer from
    the library and trained on the same pushes. Writes `parts/baselines-OBJECT.parquet`."""
    oracle: Module = joblib.load(inputs["oracle"][0])
    library = load_library(inputs["library"][0].parent)
    library = [m for m in library if m.name != object]  # what a new object's module could transfer from
    by_id = {t.trial: t for t in trials_of(inputs, "sequence", object)}
    ids = [trial_id for visit in visits for trial_id in visit if trial_id in by_id]
    params = {"finger_radius": finger_radius}
    rows = []
    for seen, trial_id in enumerate(ids):
        trial = by_id[trial_id]
        earlier = [by_id[i] for i in ids[:seen]]
        cloud = trial.model.sample_points(n_points, np.random.default_rng(seed))
        row = {"trial": trial_id, "pushes_seen": seen}
        candidates = {"oracle": oracle}
        if earlier:
            candidates["scratch"] = train_module("scratch", earlier, params)
            candidates["transfer"] = transferred_module("transfer", earlier, library, params)
        for name in ("oracle", "scratch", "transfer"):
            if name in candidates:
                predicted = candidates[name].predictor.predict_trajectory(trial.model, trial.T_world_object[0],
                                                                          trial.finger)
                row[f"E_av_norm_{name}"] = metrics.trajectory_errors(predicted, trial.T_world_object_true,
                                                                     cloud)["E_av_norm"]
            else:
                row[f"E_av_norm_{name}"] = np.nan
        rows.append(row)
    write_table(pd.DataFrame(rows), out_dir / "parts" / f"baselines-{object}.parquet", "self_extend_baselines")
    return {"pushes": len(rows)}


def explore(out_dir: Path, inputs: dict, *, sessions: int, candidates: int, n_points: int, seed: int) -> dict:
    """Stage `explore`: per known object, `sessions` sessions that each offer `candidates` pool
    pushes, pushed by module disagreement and in random order until the context is identified.
    Writes `tables/self_extend_exploration.parquet` (one row per push made), its summary
    `tables/self_extend_exploration_summary.parquet` and `figures/self_extend_exploration.png`."""
    calibration = load_calibration(inputs["calibration"][0])
    rows = []
    for path in inputs["judged"]:
        part = joblib.load(path)
        names, pushes = part["modules"], part["pushes"]
        object = pushes[0]["object"]
        points = load_object(object).sample_points(n_points, np.random.default_rng(seed))
        rng = np.random.default_rng(seed)
        for session in range(sessions):
            offered = rng.choice(len(pushes), size=min(candidates, len(pushes)), replace=False)
            predictions = [pushes[i]["predictions"] for i in offered]
            likelihoods = [np.stack([calibration.density(n).log_likelihood(r)
                                     for n, r in zip(names, pushes[i]["residuals"])]) for i in offered]
            for policy in ("disagreement", "random"):
                made = run_session(predictions, likelihoods, names.index(object), points, calibration.temperature,
                                   policy, np.random.default_rng([seed, session]))
                rows.extend({"object": object, "session": session, "policy": policy, "candidates": len(offered),
                             "trial": pushes[offered[r["candidate"]]]["trial"],
                             **{k: v for k, v in r.items() if k != "candidate"}} for r in made)
    table = pd.DataFrame(rows)
    write_table(table, out_dir / "tables" / "self_extend_exploration.parquet", "self_extend_exploration")
    summary = exploration_summary(table)
    write_table(summary, out_dir / "tables" / "self_extend_exploration_summary.parquet",
                "self_extend_exploration_summary")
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


def summarise(out_dir: Path, inputs: dict) -> dict:
    """Stage `self-extend-summary`: the learner's rows joined with the baselines into
    `tables/self_extend_results.parquet`, `tables/self_extend_summary.parquet` and
    `figures/self_extend_transfer.png` (error against pushes seen of each new object)."""
    learner = read_table(inputs["learner"][0], "self_extend_learner")
    base = pd.concat([read_table(p, "self_extend_baselines") for p in inputs["baselines"]], ignore_index=True)
    results = learner.merge(base, on="trial", how="left", validate="one_to_one").sort_values("order")
    write_table(results, out_dir / "tables" / "self_extend_results.parquet", "self_extend_results")
    summary = results_summary(results)
    write_table(summary, out_dir / "tables" / "self_extend_summary.parquet", "self_extend_summary")
    plot_transfer(results[~results["known"]], out_dir / "figures" / "self_extend_transfer.png")
    return {f"{r.object}": f"modules created {r.modules_created}, E mixture {r.E_av_norm_mixture:.3f} oracle "
                           f"{r.E_av_norm_oracle:.3f}" for r in summary.itertuples()}


def results_summary(results: pd.DataFrame) -> pd.DataFrame:
    """Per object: pushes, visits, modules created, identification and mean errors."""
    rows = []
    for object, group in results.groupby("object", sort=False):
        known = bool(group["known"].iloc[0])
        identified_as = group["identified"]
        rows.append({"object": object, "known": known, "pushes": len(group), "visits": group["visit"].nunique(),
                     "modules_created": int(group["created"].sum()),
                     "identified_correctly": float((identified_as == object).mean()) if known else np.nan,
                     "steps_to_identify_median": float(group["steps_to_identify"].median())
                     if group["steps_to_identify"].notna().any() else np.nan,
                     "E_av_norm_mixture": float(group["E_av_norm_mixture"].mean()),
                     "E_av_norm_oracle": float(group["E_av_norm_oracle"].mean()),
                     "E_av_norm_scratch": float(group["E_av_norm_scratch"].mean()),
                     "E_av_norm_transfer": float(group["E_av_norm_transfer"].mean())})
    return pd.DataFrame(rows)


def plot_transfer(results: pd.DataFrame, path: Path) -> None:
    """E_av^norm against the pushes of the new object seen before, transfer vs scratch (and the
    oracle for reference), one panel per new object."""
    objects = list(dict.fromkeys(results["object"]))
    figure, axes = plt.subplots(1, max(len(objects), 1), figsize=(5.2 * max(len(objects), 1), 4.0), dpi=120,
                                squeeze=False)
    for axis, object in zip(axes[0], objects):
        rows = results[results["object"] == object].sort_values("pushes_seen")
        for name in ("transfer", "scratch", "oracle"):
            axis.plot(rows["pushes_seen"], rows[f"E_av_norm_{name}"], marker="o", label=name,
                      color=CURVE_COLORS[name], linestyle="--" if name == "oracle" else "-")
        axis.set_xlabel("pushes of the object seen before")
        axis.set_ylabel("$E_{av}^{norm}$ of the next push")
        axis.set_title(f"new object: {object}")
        axis.grid(alpha=0.3)
        axis.legend()
    save_figure(figure, path)
