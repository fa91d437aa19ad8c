"""Stage `icra-thresholds`: the ICRA paper's Table III, left-to-right HMM pairs judged with a margin.

The paper sets a threshold on the log-likelihood ratio r = log L_stable − log L_unstable: a
sequence is recognised as stable only when r > th and as unstable only when r < −th, so a grasp
with |r| ≤ th is recognised as neither and counts as an error. It reports the rate at three
thresholds (the lowest th_1, the middle th_2, the largest th_3), each with the states and mixtures
that gave the best rate, with 10-fold cross-validation (the best parameters over all folds) and
without (one 75 / 25 split). The paper does not print its thresholds; ours are the quartiles of
|r| over each fitted pair's own training grasps, so they scale with the data as the paper's did;
`th0`, no margin at all, shows what the pair does by maximum likelihood alone.

As in the paper, the parameters are chosen by the rates on the test data ("how good the
classification could be"), so these rates lean optimistic; the grasp experiments' nested
selection is the honest figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.model_selection import StratifiedKFold, train_test_split

from schemas.errors import InputError
from stages.common.parquet_io import write_table
from stages.grasp.evaluate import CLASSIFIERS
from stages.grasp.experiments import load_grasps
from stages.grasp.features import GraspData

THRESHOLDS = {"th0": None, "th1": 0.25, "th2": 0.5, "th3": 0.75}
"""Each threshold as the quantile of the training grasps' |r| it is set to; `th0` is no margin
(plain maximum likelihood), for comparison."""


def margin_rate(stable: np.ndarray, ratios: np.ndarray, threshold: float) -> float:
    """Share of grasps recognised as their class: r > th for stable ones, r < −th for unstable ones."""
    stable, ratios = np.asarray(stable, dtype=bool), np.asarray(ratios, dtype=float)
    return float(np.mean(np.where(stable, ratios > threshold, ratios < -threshold)))


def pair_rates(train: GraspData, test: GraspData, features: str, n_states: int, n_mix: int,
               seed: int) -> dict[str, float]:
    """One left-to-right pair fitted on `train`, its margin rate on `test` at each threshold."""
    estimator, inputs = CLASSIFIERS["hmm_lr"](features, {"n_states": n_states, "n_mix": n_mix, "random_state": seed})
    estimator.fit(inputs(train), train.labels)
    on_train = np.abs(estimator.decision_function(inputs(train)))
    ratios = estimator.decision_function(inputs(test))
    return {name: margin_rate(test.labels == 1, ratios, 0.0 if q is None else float(np.quantile(on_train, q)))
            for name, q in THRESHOLDS.items()}


def threshold_table(data: GraspData, features: str = "tactile+joints", folds: int = 10, seed: int = 0,
                    states=range(2, 7), mixtures=range(2, 6), test_share: float = 0.25) -> pd.DataFrame:
    """Table III's rows: per threshold and protocol (`cross_validation`, `no_cross_validation`),
    the best rate over the structures tried and that structure, beside every structure's rate."""
    counts = np.bincount(data.labels, minlength=2)
    if counts.min() < max(folds, 4):
        raise InputError(f"{folds}-fold cross-validation needs at least {max(folds, 4)} grasps of each class; the "
                         f"calibration grasps have {counts[1]} stable and {counts[0]} unstable", source="config",
                         field="icra_folds")
    splits = {"cross_validation": list(StratifiedKFold(folds, shuffle=True, random_state=seed).split(
        np.zeros(len(data.labels)), data.labels)),
              "no_cross_validation": [train_test_split(np.arange(len(data.labels)), test_size=test_share,
                                                       stratify=data.labels, random_state=seed)]}
    rows = []
    for protocol, parts in splits.items():
        for n_states in states:
            for n_mix in mixtures:
                rates = [pair_rates(data.subset(_mask(train, data)), data.subset(_mask(test, data)), features,
                                    n_states, n_mix, seed) for train, test in parts]
                for name in THRESHOLDS:
                    rows.append({"protocol": protocol, "threshold": name, "n_states": n_states, "n_mix": n_mix,
                                 "rate": float(np.mean([r[name] for r in rates])), "folds": len(parts)})
    tried = pd.DataFrame(rows)
    tried["chosen"] = False
    tried.loc[tried.groupby(["protocol", "threshold"], sort=True)["rate"].idxmax(), "chosen"] = True
    return tried


def icra_thresholds(out_dir: Path, inputs: dict, *, features: str, folds: int, seed: int, states: list[int],
                    mixtures: list[int]) -> dict:
    """`tables/icra_thresholds.parquet` on the grasps of `inputs`' tables (the planner's executed
    calibration grasps)."""
    table = threshold_table(load_grasps(inputs), features, folds, seed, states, mixtures)
    write_table(table, out_dir / "tables" / "icra_thresholds.parquet", "icra_thresholds")
    chosen = table[table["chosen"]]
    return {f"{row.protocol} {row.threshold}": round(row.rate, 3) for row in chosen.itertuples()}


def _mask(index: np.ndarray, data: GraspData) -> np.ndarray:
    return np.isin(np.arange(len(data.labels)), index)
