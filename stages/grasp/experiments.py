"""Stages `select-hmm`, `evaluate-grasps` and `grasp-summary`: the stability classifiers tested the
papers' way.

Experiments (TRO paper, Table II): `known` cross-validates one classifier per object on that
object's grasps; `unknown` trains on every other object and tests on the held-out one; `all`
cross-validates one classifier over every object's grasps together. Folds are stratified, so
every training and test set keeps the data's balance of stable and unstable grasps.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.model_selection import StratifiedKFold

from schemas.errors import InputError
from stages.common.atomic import AtomicFile
from stages.common.figures import save_figure
from stages.common.parquet_io import read_table, write_table
from stages.grasp.evaluate import fit_and_score
from stages.grasp.features import GraspData, grasp_data
from stages.grasp.hmm import select_structure

EXPERIMENTS = ("known", "unknown", "all")


def splits(data: GraspData, experiment: str, folds: int, seed: int) -> Iterator[tuple[str, int, np.ndarray, np.ndarray]]:
    """(node, fold, train mask, test mask) of every test of `experiment`."""
    objects = data.grasps["object"].to_numpy()
    labels = data.labels
    if experiment == "unknown":
        for node in sorted(set(objects)):
            yield node, 0, objects != node, objects == node
        return
    groups = sorted(set(objects)) if experiment == "known" else ["all"]
    for node in groups:
        members = np.flatnonzero(objects == node) if node != "all" else np.arange(len(objects))
        counts = np.bincount(labels[members], minlength=2)
        if counts.min() < folds:
            raise InputError(f"'{node}' has {counts.min()} grasps of its rarer class, fewer than the {folds} folds",
                             source="config", field="folds")
        cv = StratifiedKFold(folds, shuffle=True, random_state=seed)
        for fold, (train, test) in enumerate(cv.split(members, labels[members])):
            train_mask, test_mask = np.zeros(len(objects), bool), np.zeros(len(objects), bool)
            train_mask[members[train]], test_mask[members[test]] = True, True
            yield node, fold, train_mask, test_mask


def evaluate_grasps(out_dir: Path, inputs: dict, *, experiment: str, classifier: str, features: str, folds: int,
                    seed: int, settings: dict | None = None) -> dict:
    """Every test of `experiment` for one classifier and feature set, into
    `parts/grasp_results-EXPERIMENT-CLASSIFIER-FEATURES.parquet`."""
    if experiment not in EXPERIMENTS:
        raise InputError(f"unknown experiment '{experiment}' (known: {', '.join(EXPERIMENTS)})", source="config",
                         field="experiments")
    data = _load(inputs)
    rows = []
    for node, fold, train, test in splits(data, experiment, folds, seed):
        result = fit_and_score(classifier, features, data.subset(train), data.subset(test), settings)
        rows.append({"experiment": experiment, "node": node, "classifier": classifier, "features": features,
                     "fold": fold, **result})
    name = f"grasp_results-{experiment}-{classifier}-{features.replace('+', '_')}.parquet"
    write_table(pd.DataFrame(rows), out_dir / "parts" / name, "grasp_results")
    return {"tests": len(rows), "mean rate": float(np.mean([r["rate"] for r in rows]))}


def select_hmm(out_dir: Path, inputs: dict, *, topology: str, features: str, seed: int) -> dict:
    """The HMM pair's states and mixtures for one topology and feature set, by the lowest equal
    error rate on a held-out fifth of all grasps (the papers chose one setting per data set), into
    `parts/hmm_structure-TOPOLOGY-FEATURES.json` with every pair's rate."""
    data = _load(inputs)
    states, mixtures, rows = select_structure(data.series(features), data.labels, topology=topology,
                                              n_moments=36 if features == "tactile+joints" else 0,
                                              random_state=seed)
    path = out_dir / "parts" / f"hmm_structure-{topology}-{features.replace('+', '_')}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    with AtomicFile(path) as out:
        out.file.write(json.dumps({"n_states": states, "n_mix": mixtures, "tried": rows}, indent=1).encode())
    return {"states": states, "mixtures": mixtures}


def _load(inputs: dict) -> GraspData:
    [sequences_path], [grasps_path] = inputs["grasp_sequences"], inputs["grasps"]
    return grasp_data(read_table(sequences_path, "grasp_sequences"), read_table(grasps_path, "grasps"),
                      source=str(grasps_path.parent))


def summarise_grasps(out_dir: Path, inputs: dict, *, title: str) -> dict:
    """Gather the parts into `tables/grasp_results.parquet` and `tables/grasp_summary.parquet`
    (per node, and the mean over objects), and plot the rates."""
    results = pd.concat([read_table(path, "grasp_results") for path in inputs["results"]], ignore_index=True)
    summary = summarise(results)
    write_table(results, out_dir / "tables" / "grasp_results.parquet", "grasp_results")
    write_table(summary, out_dir / "tables" / "grasp_summary.parquet", "grasp_summary")
    plot_rates(summary, out_dir / "figures" / "grasp_rates.png", title)
    return {"results": len(results)}


def summarise(results: pd.DataFrame) -> pd.DataFrame:
    keys = ["experiment", "node", "classifier", "features"]
    per_node = results.groupby(keys, sort=True)["rate"].agg(folds="size", rate="mean", rate_std="std").reset_index()
    per_node["rate_std"] = per_node["rate_std"].fillna(0.0)
    objects = per_node[per_node["node"] != "all"]
    mean = objects.groupby(["experiment", "classifier", "features"], sort=True)["rate"].agg(
        folds="size", rate="mean", rate_std="std").reset_index().assign(node="mean")
    mean["rate_std"] = mean["rate_std"].fillna(0.0)
    return pd.concat([per_node, mean[per_node.columns]], ignore_index=True)


def plot_rates(summary: pd.DataFrame, path: Path, title: str) -> None:
    """Mean rate over objects (or the pooled 'all' rate) per experiment, classifier and feature set."""
    import matplotlib.pyplot as plt

    shown = summary[summary["node"].isin(["mean", "all"])]
    labels = [f"{c}\n{f}" for c, f in shown[["classifier", "features"]].drop_duplicates().itertuples(index=False)]
    pairs = list(shown[["classifier", "features"]].drop_duplicates().itertuples(index=False, name=None))
    experiments = [e for e in EXPERIMENTS if e in set(shown["experiment"])]
    figure, axes = plt.subplots(figsize=(max(6.0, 1.1 * len(pairs) + 2.0), 4.0))
    width = 0.8 / max(1, len(experiments))
    for k, experiment in enumerate(experiments):
        rows = shown[shown["experiment"] == experiment].set_index(["classifier", "features"])
        rates = [rows["rate"].get(pair, np.nan) for pair in pairs]
        axes.bar(np.arange(len(pairs)) + (k - (len(experiments) - 1) / 2) * width, rates, width, label=experiment)
    axes.set_xticks(np.arange(len(pairs)), labels, fontsize=8)
    axes.set_ylim(0.0, 1.0)
    axes.axhline(0.5, color="grey", linewidth=0.8, linestyle=":")
    axes.set_ylabel("correct classification rate")
    axes.set_title(title)
    axes.legend(fontsize=8)
    save_figure(figure, path)
