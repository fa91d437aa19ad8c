"""Stages of `push-self-extend`: the calibration, the learner's run over a sequence of objects and
the baselines it is measured against (the library: `library_stages`; exploration: `exploration`;
the tables and figure that gather them: `self_extend_summary`).

Data sets of the run (the `dataset` column of the trials): `library` (pushes each known
object's module learns from), `oracle` (as many pushes of each new object, for the module the
library would have had if it knew it), `validation` (held-out pushes of the known objects that
the residual density, the posterior's temperature and the novelty threshold are chosen on),
`pool` (held-out candidate pushes of the known objects for exploration), `sequence` (the
pushes the learner meets, visit by visit, in trial order) and `held_out` (pushes of each new
object that transfer and learning from scratch are judged on).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import joblib
import numpy as np
import pandas as pd

from stages.common import metrics, se3
from stages.common.atomic import AtomicFile
from stages.common.parquet_io import write_table
from stages.common.rerun_log import Recording
from stages.push.contexts import (POOLED, Calibration, ResidualDensity, closest_explanation,
                                  contact_evidence, fit_temperature, held_out_likelihoods, posterior_path,
                                  steps_to_identify)
from stages.push.learner import SelfExtendingLearner
from stages.push.library_stages import object_of, trials_of
from stages.push.modules import Module, load_library, save_library, train_module, transferred_module
from stages.push.novelty import (context_thresholds, predicted_score, push_score, steady_horizon,
                                 visit_thresholds)
from stages.push.simulate import SAMPLE_HZ
from stages.push.trials import PushTrial
from stages.push.windows import WINDOW_STEPS, window_contact


def calibrate(out_dir: Path, inputs: dict, *, false_creation_rate: float, max_visit: int) -> dict:
    """Stage `calibrate-contexts`: from the validation pushes, each module's residual density (and
    a pooled one for created modules), the posterior's temperature and the novelty thresholds (per
    module, the `false_creation_rate` prediction bound of its mean novelty score over visits of
    1 … `max_visit` of its own object's pushes, scored from the judged open-loop predictions, with
    the spread of scores pooled over the modules). A push's windows are judged
    by its own module's density fitted without it. Writes `models/contexts.json`,
    `tables/self_extend_validation.parquet` (one row per validation push) and
    `tables/self_extend_thresholds.parquet`."""
    parts = [joblib.load(path) for path in inputs["judged"]]
    names = parts[0]["modules"]
    pushes = [push for part in parts for push in part["pushes"]]
    trials = {t.trial: t for t in trials_of(inputs, "validation")}
    horizons = [steady_horizon(trials[p["trial"]], p["contact"]) for p in pushes]
    scores = np.array([[push_score(predicted, trials[p["trial"]], horizon) for predicted in p["predictions"]]
                       for p, horizon in zip(pushes, horizons)])  # (pushes, modules)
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
    evidence = [contact_evidence(L, p["contact"]) for L, p in zip(likelihoods, pushes)]
    temperature, _ = fit_temperature(evidence, truths)
    try:  # a module with no scored push is judged by the pooled thresholds
        thresholds, spread = context_thresholds({name: scores[own[m], m] for m, name in enumerate(names)},
                                                max_visit, false_creation_rate)
    except ValueError:
        raise ValueError("no known object has 2 validation pushes that move it before it tumbles: "
                         "more are needed (validation_trials)") from None
    thresholds[POOLED] = visit_thresholds(scores[np.arange(len(pushes)), truths], max_visit, false_creation_rate)
    calibration = Calibration(densities, thresholds, temperature, spread, false_creation_rate)
    rows = []
    for E, p, truth, score, horizon in zip(evidence, pushes, truths, scores, horizons):
        posterior = posterior_path(E, temperature=temperature)
        best = int(posterior[-1].argmax())
        row = {"object": p["object"], "trial": p["trial"], "identified": names[best], "correct": best == truth,
               "steps_to_identify": steps_to_identify(posterior, truth), "posterior_true": float(posterior[-1][truth]),
               "novelty": np.nan, "threshold": np.nan, "explained_by": "", "would_create": False,
               "steady_steps": horizon}
        if np.isfinite(score).all():
            limits = np.array([calibration.threshold(n, 1) for n in names])
            closest = closest_explanation(score, limits, np.ones(len(names)))  # a visit's first push
            row.update(novelty=float(score[closest]), threshold=float(limits[closest]), explained_by=names[closest],
                       would_create=bool(score[closest] < limits[closest]))
        rows.append(row)
    write_table(pd.DataFrame(rows), out_dir / "tables" / "self_extend_validation.parquet", "self_extend_validation")
    write_table(pd.DataFrame([{"module": name, "pushes": k + 1, "threshold": t} for name, values in thresholds.items()
                              for k, t in enumerate(values)]),
                out_dir / "tables" / "self_extend_thresholds.parquet", "self_extend_thresholds")
    save_calibration(calibration, out_dir / "models" / "contexts.json")
    return {"temperature": round(temperature, 4), "accuracy": round(float(np.mean([r["correct"] for r in rows])), 3),
            **{f"threshold[{name}]": round(t[0], 2) for name, t in thresholds.items()}}


def load_calibration(path: Path) -> Calibration:
    """The calibration `calibrate` kept in `models/contexts.json`."""
    return Calibration.from_json(Path(path).read_text())


def save_calibration(calibration: Calibration, path: Path) -> None:
    with AtomicFile(path) as out:
        out.file.write(calibration.to_json().encode())


def self_extend(out_dir: Path, inputs: dict, *, visits: list[list[int]], params: dict, n_points: int,
                seed: int, blueprint: dict | None = None) -> dict:
    """Stage `self-extend`: the learner meets the sequence pushes visit by visit. Per push it
    predicts (before seeing it) and then observes. Writes `parts/learner.parquet` (one row per
    push), `tables/self_extend_posteriors.parquet` (the posterior after each window),
    `tables/self_extend_scores.parquet` (each module's novelty score of each push judged),
    `rerun/self_extend.rrd`, the library it ends with, `models/library-final/`, and the calibration
    it ends with, `models/contexts-final.json` (with the densities and thresholds of the modules it
    created, from each one's pushes predicted by the module refitted without them).

    Args:
        visits: trial ids of the sequence, one list per visit of an object.
    """
    modules = load_library(inputs["library"][0].parent)
    calibration = load_calibration(inputs["calibration"][0])
    known = {m.name for m in modules}
    by_id = {t.trial: t for t in trials_of(inputs, "sequence")}
    learner = SelfExtendingLearner(modules, calibration, params["finger_radius"], params)
    rows, posteriors, scores = [], [], []
    with Recording(out_dir / "rerun" / "self_extend.rrd", "dexter", "push-self-extend", blueprint=blueprint) as rec:
        order = 0
        for visit, ids in enumerate(visits):
            learner.new_visit()
            first_row = len(rows)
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
                             "explained_by": decision.explained_by, "created_from": decision.created_from,
                             "contact_windows": decision.contact_windows,
                             "steady_steps": decision.steady_steps,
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
                scores.extend({"order": order, "object": truth, "trial": trial.trial, "module": name,
                               "score": float(score)} for name, score in zip(decision.modules, decision.scores))
                _log_push(rec, order, trial, predicted, decision)
                order += 1
            refined = learner.end_visit()
            if refined:
                for row in rows[first_row:]:
                    row["refined"] = refined
                rec.text("events", f"visit {visit} ends: refined {refined} with its {len(ids)} pushes", level="INFO")
    write_table(pd.DataFrame(rows), out_dir / "parts" / "learner.parquet", "self_extend_learner")
    write_table(pd.DataFrame(posteriors), out_dir / "tables" / "self_extend_posteriors.parquet",
                "self_extend_posteriors")
    write_table(pd.DataFrame(scores, columns=["order", "object", "trial", "module", "score"]),
                out_dir / "tables" / "self_extend_scores.parquet", "self_extend_scores")
    save_library(learner.modules, out_dir / "models" / "library-final")
    save_calibration(learner.calibration, out_dir / "models" / "contexts-final.json")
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


def baselines(out_dir: Path, inputs: dict, *, object: str, visits: list[list[int]], params: dict,
              n_points: int, seed: int, curve_pushes: int = 0, others: tuple[str, ...] = ()) -> dict:
    """Stage `baselines[OBJECT]`: on each sequence push of one object, the error of the oracle (the
    module trained on the object's `library` or `oracle` pushes), of a module trained from
    scratch on the object's earlier sequence pushes, and of a module initialised by transfer and
    trained on the same pushes. Transfer is from the most probable library module under the
    posterior over the earlier pushes, as the learner's choice is. And the error of the library
    module (other than the object's own) that predicts the object's sequence pushes best on average,
    its closest known module: where that is about the oracle's, the object moves like a known
    one, and no test of how likely its motion is under the library can find it new. Writes
    `parts/baselines-OBJECT.parquet`; with `curve_pushes`, also the errors on the object's
    `held_out` pushes of scratch and transfer after 1 … `curve_pushes` sequence pushes,
    `parts/transfer-OBJECT.parquet`, a curve one push's error is too noisy to give. With `others`
    (the other new objects), the curve also holds the transfer module's and the oracle's errors on
    their held-out pushes: whether a module of this object, as young as the learner's, predicts
    its own object better than another new one. Where it does not, no test of how well it
    predicts a visit can tell that object from its own, and the learner refines it with the
    other object instead of adding a module. And with `curve_pushes`, each held-out push's
    novelty score under the oracle and under every library module (`separation_scores`),
    `parts/separation-OBJECT.parquet`: whether a module should have been created for it."""
    oracle: Module = joblib.load(inputs["oracle"][0])
    library = load_library(inputs["library"][0].parent)
    library = [m for m in library if m.name != object]  # what a new object's module could transfer from
    judge = SelfExtendingLearner(library, load_calibration(inputs["calibration"][0]), params["finger_radius"])
    by_id = {t.trial: t for t in trials_of(inputs, "sequence", object)}
    ids = [trial_id for visit in visits for trial_id in visit if trial_id in by_id]
    evidence = [contact_evidence(judge.log_likelihoods(by_id[i]), window_contact(by_id[i], judge.finger_radius))
                for i in ids]

    @cache
    def learned_from(seen: int) -> dict[str, Module]:
        """Scratch and transfer modules of the first `seen` pushes."""
        earlier = [by_id[i] for i in ids[:seen]]
        posterior = posterior_path(np.concatenate(evidence[:seen], axis=1), temperature=judge.calibration.temperature)
        nearest = library[int(np.argmax(posterior[-1]))]
        return {"scratch": train_module("scratch", earlier, params),
                "transfer": transferred_module("transfer", earlier, [nearest], params)}

    known_errors = np.array([[trajectory_error(m, by_id[i], n_points, seed) for m in library] for i in ids])
    closest = int(np.argmin(known_errors.mean(axis=0)))
    rows = []
    for seen, trial_id in enumerate(ids):
        candidates = {"oracle": oracle, **(learned_from(seen) if seen else {})}
        row = {"trial": trial_id, "pushes_seen": seen,
               "transfer_from": candidates["transfer"].sources[0] if seen else "",
               "closest_known": library[closest].name, "E_av_norm_closest_known": known_errors[seen, closest]}
        for name in ("oracle", "scratch", "transfer"):
            row[f"E_av_norm_{name}"] = (trajectory_error(candidates[name], by_id[trial_id], n_points, seed)
                                        if name in candidates else np.nan)
        rows.append(row)
    write_table(pd.DataFrame(rows), out_dir / "parts" / f"baselines-{object}.parquet", "self_extend_baselines")
    if not curve_pushes:
        return {"pushes": len(rows)}
    held_out = {name: trials_of(inputs, "held_out", name) for name in (object, *others)}

    def errors(module: Module, judged: str) -> list[float]:
        return [trajectory_error(module, trial, n_points, seed) for trial in held_out[judged]]

    oracle_errors = {judged: errors(oracle, judged) for judged in held_out}
    curve = []
    for seen in range(1, min(curve_pushes, len(ids)) + 1):
        models = learned_from(seen)
        for judged in held_out:  # another object's pushes only by the learner's kind of module
            errors_of = {"oracle": oracle_errors[judged],
                         **{name: errors(module, judged) for name, module in models.items()
                            if judged == object or name == "transfer"}}
            for name, values in errors_of.items():
                curve.append({"object": object, "judged": judged, "pushes_seen": seen, "model": name,
                              "held_out": len(values), "E_av_norm_mean": float(np.mean(values)),
                              "E_av_norm_median": float(np.median(values)),
                              "E_av_norm_sem": float(np.std(values, ddof=1) / np.sqrt(len(values))) if len(values) > 1
                              else np.nan,
                              "transfer_from": models["transfer"].sources[0] if name == "transfer" else ""})
    write_table(pd.DataFrame(curve), out_dir / "parts" / f"transfer-{object}.parquet", "self_extend_transfer")
    separation = separation_scores(object, oracle, library, held_out[object], judge.finger_radius)
    write_table(separation, out_dir / "parts" / f"separation-{object}.parquet", "self_extend_separation")
    return {"pushes": len(rows), **{f"{r['model']}@{r['pushes_seen']}" + ("" if r["judged"] == object
                                                                          else f" on {r['judged']}"):
                                    round(r["E_av_norm_mean"], 3) for r in curve if r["model"] != "oracle"}}


def separation_scores(object: str, oracle: Module, library: list[Module], trials: list[PushTrial],
                      finger_radius: float) -> pd.DataFrame:
    """Each push's novelty score (`novelty.push_score`, the measure the learner creates modules by)
    under the object's oracle and under every library module: whether the object's own module
    would predict its pushes better than a known one, which is what a created module is for."""
    rows = []
    for trial in trials:
        horizon = steady_horizon(trial, window_contact(trial, finger_radius))
        rows.extend({"object": object, "trial": trial.trial, "module": name,
                     "score": predicted_score(module.predictor, trial, horizon)}
                    for name, module in [("oracle", oracle), *((m.name, m) for m in library)])
    return pd.DataFrame(rows, columns=["object", "trial", "module", "score"])


def trajectory_error(module: Module, trial: PushTrial, n_points: int, seed: int) -> float:
    """E_av^norm of a module's open-loop prediction of one push."""
    predicted = module.predictor.predict_trajectory(trial.model, trial.T_world_object[0], trial.finger)
    cloud = trial.model.sample_points(n_points, np.random.default_rng(seed))
    return metrics.trajectory_errors(predicted, trial.T_world_object_true, cloud)["E_av_norm"]
