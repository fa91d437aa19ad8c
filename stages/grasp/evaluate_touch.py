"""Stages `evaluate-touch` and `touch-summary`: the one-shot stability classifiers of the TRO and
IROS papers on real electrode snapshots (BTS3), under the data set authors' protocol and a harder one.

Protocols: `stratified`, 10-fold cross-validation stratified by label (the authors'), and `objects`,
folds that hold out whole objects (the papers' "unknown objects"). Classifiers: `adaboost` (200
stumps), `svm` (RBF, the TRO paper's γ = 0.03 and C = 0.4 on z-normalised features), `svm_grid` (the
same SVM with C and γ grid-searched on the training fold, as the data set's authors tuned theirs)
and `klr` (the IROS paper's KLR with its tactile kernel alone, σ_t and c cross-validated).
"""

from __future__ import annotations

import time
from pathlib import Path

import pandas as pd
from sklearn.model_selection import GridSearchCV, GroupKFold, StratifiedKFold
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from schemas.errors import InputError
from schemas.tables import TABLES
from stages.common.parquet_io import read_table, write_table
from stages.grasp.evaluate import KLR_GRID, KLR_SEARCH_SAMPLES
from stages.grasp.folds import InnerFolds
from stages.grasp.klr import KernelLogisticRegression
from stages.grasp.oneshot import adaboost, svm
from stages.grasp.touch_features import touch_features

PROTOCOLS = ("stratified", "objects")
ORIENTATIONS = ("palm_down", "palm_side", "both")
TOUCH_CLASSIFIERS = ("adaboost", "svm", "svm_grid", "klr")
SVM_GRID = {"svm__C": [0.1, 1.0, 10.0, 100.0], "svm__gamma": [0.001, 0.003, 0.01, 0.03, 0.1]}


def touch_classifier(name: str, n_features: int, seed: int):
    """A fresh, unfitted estimator of the papers' families for `n_features` tactile values."""
    if name == "adaboost":
        return adaboost(seed=seed)
    if name == "svm":
        return svm()
    if name == "svm_grid":
        return GridSearchCV(Pipeline([("scale", StandardScaler()), ("svm", SVC(kernel="rbf"))]), SVM_GRID,
                            cv=InnerFolds(5, seed))
    if name == "klr":
        return GridSearchCV(KernelLogisticRegression(features="tactile", tactile_columns=n_features),
                            {key: list(values) for key, values in KLR_GRID.items()},
                            cv=InnerFolds(max_samples=KLR_SEARCH_SAMPLES, seed=seed))
    raise InputError(f"unknown classifier '{name}' (known: {', '.join(TOUCH_CLASSIFIERS)})", source="config",
                     field="classifiers")


def evaluate_touch(out_dir: Path, inputs: dict, *, protocol: str, orientation: str, classifier: str, features: str,
                   folds: int, seed: int) -> dict:
    """`parts/touch_results-PROTOCOL-ORIENTATION-CLASSIFIER-FEATURES.parquet`: one row per fold.

    Args:
        inputs: `touch` (a `touch_grasps` table).
        orientation: palm_down, palm_side, or both together.
    """
    if protocol not in PROTOCOLS or orientation not in ORIENTATIONS:
        raise InputError(f"protocol must be one of {PROTOCOLS} and orientation one of {ORIENTATIONS}",
                         source="config", field="protocols" if protocol not in PROTOCOLS else "orientations")
    [path] = inputs["touch"]
    table = read_table(path, "touch_grasps")
    grasps = table if orientation == "both" else table[table["orientation"] == orientation]
    X, y = touch_features(grasps, features), grasps["stable"].to_numpy().astype(int)
    rows = []
    for fold, (train, test) in enumerate(touch_splits(grasps, protocol, folds, seed)):
        estimator = touch_classifier(classifier, X.shape[1], seed)
        started = time.perf_counter()
        estimator.fit(X[train], y[train])
        trained = time.perf_counter() - started
        started = time.perf_counter()
        predicted = estimator.predict(X[test])
        judged = time.perf_counter() - started
        rows.append({"protocol": protocol, "orientation": orientation, "classifier": classifier, "features": features,
                     "fold": fold, "rate": float((predicted == y[test]).mean()), "n_train": len(train),
                     "n_test": len(test), "train_seconds": trained, "classify_ms": 1000.0 * judged / len(test)})
    results = pd.DataFrame(rows, columns=TABLES["touch_results"].names)
    write_table(results, out_dir / "parts" / f"touch_results-{protocol}-{orientation}-{classifier}-{features}.parquet",
                "touch_results")
    return {"rate": float(results["rate"].mean())}


def touch_splits(grasps: pd.DataFrame, protocol: str, folds: int, seed: int):
    """(train, test) row indices of each fold: stratified by label, or holding out whole objects."""
    labels = grasps["stable"].to_numpy()
    if protocol == "stratified":
        return StratifiedKFold(folds, shuffle=True, random_state=seed).split(labels, labels)
    return GroupKFold(folds).split(labels, labels, groups=grasps["object"].to_numpy())


def summarise_touch(out_dir: Path, inputs: dict) -> dict:
    """`tables/touch_results.parquet` (every fold) and `tables/touch_summary.parquet` (mean and
    standard deviation over the folds)."""
    results = pd.concat([read_table(p, "touch_results") for p in inputs["results"]], ignore_index=True)
    keys = ["protocol", "orientation", "classifier", "features"]
    summary = (results.groupby(keys, sort=False)["rate"].agg(folds="size", rate="mean", rate_sd="std")
               .reset_index())
    order = {name: k for k, name in enumerate(PROTOCOLS + ORIENTATIONS)}
    summary = summary.sort_values(["protocol", "orientation", "features", "rate"],
                                  key=lambda c: c.map(order) if c.name in ("protocol", "orientation") else c,
                                  ascending=[True, True, True, False], ignore_index=True)
    write_table(results, out_dir / "tables" / "touch_results.parquet", "touch_results")
    write_table(summary, out_dir / "tables" / "touch_summary.parquet", "touch_summary")
    best = summary[(summary["protocol"] == "stratified") & (summary["orientation"] == "both")]
    return {"best stratified, both": float(best["rate"].max()) if len(best) else float("nan")}
