"""Stages `select-hmm`, `evaluate-grasps` and `grasp-summary`: the stability classifiers tested the
papers' way (the experiments' splits: `stages.grasp.splits`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from schemas.errors import InputError
from stages.common.atomic import AtomicFile
from stages.common.parquet_io import read_table, write_table
from stages.grasp.evaluate import fit_and_score
from stages.grasp.features import GraspData, grasp_data, moments_apart
from stages.grasp.hmm import select_structure
from stages.grasp.result_figures import plot_results
from stages.grasp.splits import EXPERIMENTS, hierarchy_level, splits

__all__ = ["EXPERIMENTS", "HMM_CLASSIFIERS", "choose_structure", "evaluate_grasps", "load_grasps", "select_hmm",
           "summarise", "summarise_grasps"]

HMM_CLASSIFIERS = {"hmm_lr": "left_to_right", "hmm_ergodic": "ergodic"}
"""The HMM classifiers and their topologies."""


def evaluate_grasps(out_dir: Path, inputs: dict, *, experiment: str, classifier: str, features: str, folds: int,
                    seed: int, objects: list[str], sizes: list[int] | None = None, settings: dict | None = None,
                    select_per_class: int = 0) -> dict:
    """Every test of `experiment` for one classifier and feature set on the grasps of `objects`, into
    `parts/grasp_results-EXPERIMENT-CLASSIFIER-FEATURES.parquet` and, grasp by grasp, `parts/grasp_scores-….parquet`.

    `select_per_class` > 0 (HMM classifiers): each test's training set chooses the HMM pair's
    structure from at most that many of its grasps of each class (nested selection: no test grasp
    helps choose), unless `settings` fixes it.
    """
    data = load_grasps(inputs, objects)
    settings = dict(settings or {})
    nested = classifier in HMM_CLASSIFIERS and select_per_class > 0 and "n_states" not in settings
    rows, scores = [], []
    for test in splits(data, experiment, folds, seed, tuple(sizes or ())):
        if len(set(data.labels[test.train])) < 2:
            raise InputError(f"the {experiment} test of '{test.node}' would train on '{test.trained_on}', whose grasps "
                             "are all of one class", source="config", field="objects")
        train = data.subset(test.train)
        chosen = dict(settings)
        if nested:
            chosen["n_states"], chosen["n_mix"], _ = choose_structure(train, HMM_CLASSIFIERS[classifier], features,
                                                                      seed, select_per_class)
        result = fit_and_score(classifier, features, train, data.subset(test.test), chosen)
        keys = {"experiment": experiment, "node": test.node, "trained_on": test.trained_on, "samples": test.samples,
                "classifier": classifier, "features": features, "fold": test.fold}
        scores.append(pd.DataFrame({**keys, "grasp": data.grasps["grasp"][test.test].to_numpy(),
                                    "stable": data.labels[test.test].astype(bool), "log_odds": result.pop("log_odds")}))
        rows.append({**keys, **result, "hmm_states": int(chosen.get("n_states", 0)),
                     "hmm_mix": int(chosen.get("n_mix", 0))})
    name = f"{experiment}-{classifier}-{features.replace('+', '_')}.parquet"
    write_table(pd.DataFrame(rows), out_dir / "parts" / f"grasp_results-{name}", "grasp_results")
    write_table(pd.concat(scores, ignore_index=True), out_dir / "parts" / f"grasp_scores-{name}", "grasp_scores")
    return {"tests": len(rows), "mean rate": float(np.mean([r["rate"] for r in rows]))}


def select_hmm(out_dir: Path, inputs: dict, *, topology: str, features: str, seed: int, objects: list[str],
               per_class: int = 100) -> dict:
    """The HMM pair's states and mixtures for one topology and feature set over all the grasps of
    `objects` (the papers' protocol: one setting per data set, so the test folds help choose),
    into `parts/hmm_structure-TOPOLOGY-FEATURES.json` with every pair's rate."""
    data = load_grasps(inputs, objects)
    states, mixtures, rows = choose_structure(data, topology, features, seed, per_class)
    path = out_dir / "parts" / f"hmm_structure-{topology}-{features.replace('+', '_')}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    with AtomicFile(path) as out:
        drawn = int(np.minimum(np.bincount(data.labels, minlength=2), per_class).sum())
        out.file.write(json.dumps({"n_states": states, "n_mix": mixtures, "grasps": drawn, "tried": rows},
                                  indent=1).encode())
    return {"states": states, "mixtures": mixtures}


def choose_structure(data: GraspData, topology: str, features: str, seed: int,
                     per_class: int) -> tuple[int, int, list[dict]]:
    """States and mixtures by the lowest equal error rate on a held-out fifth (`select_structure`),
    judged on at most `per_class` of `data`'s grasps of each class, drawn at random: on all of
    them the choice would take longer than the experiment."""
    rng = np.random.default_rng(seed)
    drawn = np.sort(np.concatenate([rng.permutation(np.flatnonzero(data.labels == label))[:per_class]
                                    for label in (0, 1)]))
    chosen = data.subset(np.isin(np.arange(len(data.labels)), drawn))
    return select_structure(chosen.series(features), chosen.labels, topology=topology,
                            n_moments=moments_apart(features), random_state=seed)


def load_grasps(inputs: dict, objects: list[str] | None = None) -> GraspData:
    """The grasps of `objects` (as the config names them, and so the grasps table); None: every one."""
    [sequences_path], [grasps_path] = inputs["grasp_sequences"], inputs["grasps"]
    data = grasp_data(read_table(sequences_path, "grasp_sequences"), read_table(grasps_path, "grasps"),
                      source=str(grasps_path.parent))
    if objects is None:
        return data
    recorded = set(data.grasps["object"])
    missing = [name for name in objects if name not in recorded]
    if missing:
        raise InputError(f"no grasps of '{missing[0]}' were recorded (recorded: {', '.join(sorted(recorded))})",
                         source="config", field="objects")
    return data.subset(data.grasps["object"].isin(objects).to_numpy())


def summarise_grasps(out_dir: Path, inputs: dict, *, title: str) -> dict:
    """Gather the parts into `tables/grasp_results.parquet`, `tables/grasp_scores.parquet` and
    `tables/grasp_summary.parquet` (per node, and the means over nodes), with the figures (PNG in
    `figures/`, and all of them in `rerun/grasp_results.rrd`)."""
    results = pd.concat([read_table(path, "grasp_results") for path in inputs["results"]], ignore_index=True)
    scores = pd.concat([read_table(path, "grasp_scores") for path in inputs["scores"]], ignore_index=True)
    summary = summarise(results)
    write_table(results, out_dir / "tables" / "grasp_results.parquet", "grasp_results")
    write_table(scores, out_dir / "tables" / "grasp_scores.parquet", "grasp_scores")
    write_table(summary, out_dir / "tables" / "grasp_summary.parquet", "grasp_summary")
    figures = plot_results(summary, scores, out_dir, title)
    return {"results": len(results), "figures": len(figures)}


def summarise(results: pd.DataFrame) -> pd.DataFrame:
    """Rates per node over its folds, then the means over nodes the papers quote: per experiment,
    training node and size (`mean`), and for the hierarchy per level (`level2_mean`, `level3_mean`)."""
    keys = ["experiment", "node", "trained_on", "samples", "classifier", "features"]
    per_node = results.groupby(keys, sort=True)["rate"].agg(folds="size", rate="mean", rate_std="std").reset_index()
    pooled = per_node[~per_node["node"].isin(["all", "root"])].copy()
    pooled["mean_of"] = [_mean_of(*row) for row in zip(pooled["experiment"], pooled["node"], pooled["trained_on"])]
    # the mean of a transfer test is over nodes of different sizes
    pooled["samples"] = np.where(pooled["experiment"] == "samples", pooled["samples"], 0)
    mean = pooled.groupby(["experiment", "mean_of", "trained_on", "samples", "classifier", "features"], sort=True)[
        "rate"].agg(folds="size", rate="mean", rate_std="std").reset_index().rename(columns={"mean_of": "node"})
    summary = pd.concat([per_node, mean[per_node.columns]], ignore_index=True)
    summary["rate_std"] = summary["rate_std"].fillna(0.0)
    return summary


def _mean_of(experiment: str, node: str, trained_on: str) -> str:
    """Which mean a node's rate joins: its hierarchy level's; for a natural object's own rate in
    the primitive experiment, its strategy's (each primitive judges one strategy); else `mean`."""
    if experiment == "hierarchy":
        return f"level{hierarchy_level(node)}_mean"
    if experiment == "primitive" and trained_on == "own" and "/" in node:
        return "mean/" + node.split("/", 1)[1]
    return "mean"
