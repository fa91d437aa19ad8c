"""Stages `predict`, `model` and `evaluate`: open-loop trajectory prediction errors of push predictors.

Two designs, as in the paper's experiments: k-fold cross-validation over the trials of one data
set (split by trial, never by step), or transfer, where predictors learn from one data set and
are tested on every trial of another (a new push direction, a new shape). Each predictor
predicts each test push from its observed start pose and the planned finger path alone, as
before the push starts (the measured path stops where the object blocks it, so it would carry
some of the outcome). Errors (push paper
Eqs. 13–16) are measured on points sampled inside the test object's model against the ground
truth; impenetrability violations are counted on the predicted poses.

The work is split so that a runner's workers share it and an interrupted run keeps what it
finished: a `predict` stage per predictor and training-set size, a `model` stage per predictor,
then one `evaluate` stage that gathers their parts into the tables and figures.
"""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from schemas.errors import InputError  # noqa: E402
from stages.common import metrics, se3  # noqa: E402
from stages.common.atomic import AtomicFile  # noqa: E402
from stages.common.figures import save_figure  # noqa: E402
from stages.common.intervals import half_width  # noqa: E402
from stages.common.model_files import save_model  # noqa: E402
from stages.common.parquet_io import read_table, write_table  # noqa: E402
from stages.common.rerun_log import Recording  # noqa: E402
from stages.push.experts import ExpertPredictor  # noqa: E402
from stages.push.gaussian_process import GaussianProcessPredictor  # noqa: E402
from stages.push.baselines import ConstantVelocityPredictor, StaticPredictor  # noqa: E402
from stages.push.horizons import horizon_errors, horizon_table  # noqa: E402
from stages.push.one_step import COMPONENTS, nmse, one_step_changes  # noqa: E402
from stages.push.physics import PhysicsPredictor  # noqa: E402
from stages.push.predictor import PushPredictor  # noqa: E402
from stages.push.regression import RegressionPredictor  # noqa: E402
from stages.push.simulate import DEFAULT_DATASET, SAMPLE_HZ  # noqa: E402
from stages.push.trials import PushTrial, load_trials  # noqa: E402
from stages.push.violations import count_violations  # noqa: E402

ERRORS = ["E_av", "E_av_norm", "E_f", "E_f_norm"]
MIN_PUSHES = 3  # an error curve shows the mean of at least this many pushes
VIOLATIONS = ["violations", "finger_violations", "ground_violations"]  # steps, summed over pushes
PENETRATIONS = ["finger_penetration", "ground_penetration"]  # mm·steps, averaged over pushes
GROUP = ["experiment", "pool_trials", "train_trials", "predictor"]  # a row of the summaries
COLORS = {"static": (0.6, 0.6, 0.6), "constant_velocity": (0.9, 0.5, 0.1), "physics": (0.2, 0.4, 1.0),
          "regression": (0.9, 0.2, 0.8), "gp": (0.5, 0.2, 0.9), "single_expert": (1.0, 0.9, 0.1), "multi_expert": (0.1, 0.9, 0.2)}

PREDICTORS: dict[str, Callable[[float, dict], PushPredictor]] = {
    "static": lambda finger_radius, settings: StaticPredictor(),
    "constant_velocity": lambda finger_radius, settings: ConstantVelocityPredictor(finger_radius),
    "physics": lambda finger_radius, settings: PhysicsPredictor(finger_radius=finger_radius,
                                                                **settings.get("physics", {})),
    "regression": lambda finger_radius, settings: RegressionPredictor(
        finger_radius=finger_radius, **settings.get("regression", {})),
    "gp": lambda finger_radius, settings: GaussianProcessPredictor(finger_radius=finger_radius,
                                                                   **settings.get("gp", {})),
    "single_expert": lambda finger_radius, settings: ExpertPredictor(
        experts=("global",), finger_radius=finger_radius, **settings.get("single_expert", {})),
    "multi_expert": lambda finger_radius, settings: ExpertPredictor(
        finger_radius=finger_radius, **settings.get("multi_expert", {})),
}


def make_predictor(name: str, finger_radius: float, settings: dict | None = None) -> PushPredictor:
    """A fresh, unfitted predictor by its name in the tables.

    Args:
        settings: per predictor name, keyword arguments for its constructor.
    """
    if name not in PREDICTORS:
        raise ValueError(f"unknown predictor '{name}' (known: {', '.join(PREDICTORS)})")
    return PREDICTORS[name](finger_radius, settings or {})


def predict_push(out_dir: Path, inputs: dict, *, experiment: str, predictor: str, pool_trials: int | None,
                 n_points: int, seed: int, finger_radius: float, folds: int = 10,
                 train_dataset: str = DEFAULT_DATASET, test_dataset: str | None = None,
                 settings: dict | None = None, rerun_trials: int = 0, blueprint: dict | None = None,
                 tag: str = "", one_step: bool = False, horizon_trials: int = 0, keep_model: bool = False) -> dict:
    """Stage `predict[PREDICTOR@N]`: one predictor at one training-set size, over every fold.

    Writes `parts/errors-PREDICTOR@N.parquet` (a `prediction_errors` row per test push),
    `parts/curves-PREDICTOR@N.npy` (E_t per test push and step), if `rerun_trials`,
    `rerun/evaluate-PREDICTOR.rrd` (the first test pushes of fold 0), and if `one_step`,
    `parts/onestep-PREDICTOR@N.parquet` (every test step's one-step planar change, true and
    predicted: `stages.push.one_step`), and if `horizon_trials`, `parts/horizons-PREDICTOR@N.parquet`
    (the h-step errors of that many test pushes per fold: `stages.push.horizons`). A `tag`
    prefixes these names, so that a flow with two experiments keeps both. With `keep_model`, a
    transfer experiment's one model, learned from the whole pool, is also kept as `fit_model`
    keeps it (`models/EXPERIMENT-PREDICTOR.joblib`), so that it is not fitted twice.

    Args:
        inputs: the `push_steps` and `trials` tables.
        pool_trials: the first N trials of the training data (the paper's 9/90/900); None for all.
            Cross-validation learns from the pool less a fold, transfer from all of it; the
            tables keep both counts (`pool_trials`, `train_trials`).
        train_dataset: the trials to learn from (their `dataset` column).
        test_dataset: the trials to test on, a transfer experiment; None for cross-validation
            with `folds` folds over the training trials (`folds` is ignored for transfer).
        n_points: points sampled in each object model for the metric.
        settings: constructor keyword arguments per predictor name.
    """
    if keep_model and test_dataset is None:
        raise ValueError("keep_model is for transfer experiments, whose one model learns from the whole pool")
    train_all, test_all = _datasets(inputs, train_dataset, test_dataset)
    train_all = train_all[:pool_trials]
    pool = len(train_all)
    splits = list(_splits(train_all, test_all, folds, seed))
    learned = min(len(train) for _, train, _ in splits)  # folds may differ by one push: the smaller
    keys = {"experiment": experiment, "pool_trials": pool, "train_trials": learned, "predictor": predictor}
    rows, curves, steps, horizons = [], [], [], []
    name = f"{tag}{predictor}@{pool}"
    recording = Recording(out_dir / "rerun" / f"evaluate-{tag}{predictor}.rrd", "dexter", f"evaluate-{experiment}",
                          blueprint=blueprint) if rerun_trials else nullcontext()
    with recording as rec:
        for fold, train, test in splits:
            model = make_predictor(predictor, finger_radius, settings).fit(train)
            if keep_model:
                save_model(model, out_dir / "models" / f"{experiment}-{predictor}.joblib")
            for index, trial in enumerate(test):
                predicted = model.predict_trajectory(trial.model, trial.T_world_object[0], trial.planned_finger)
                truth = trial.T_world_object_true
                cloud = trial.model.sample_points(n_points, np.random.default_rng(seed))
                curves.append(metrics.point_errors(predicted, truth, cloud))
                if rec is not None and fold == 0 and index < rerun_trials:
                    _log_prediction(rec, trial, predictor, predicted)
                rows.append({**keys, "fold": fold, "trial": trial.trial, **metrics.trajectory_errors(predicted, truth, cloud),
                             **count_violations(trial.model, predicted, trial.planned_finger, finger_radius)})
                if index < horizon_trials:
                    horizons += [{**keys, "fold": fold, "trial": trial.trial, **row}
                                 for row in horizon_errors(model, trial, cloud)]
                if one_step:
                    true, guess = one_step_changes(model, trial)
                    steps.append(pd.DataFrame({**keys, "fold": fold, "trial": trial.trial, "step": np.arange(len(true)),
                                               **{f"true_{c}": true[:, k] for k, c in enumerate(COMPONENTS)},
                                               **{f"pred_{c}": guess[:, k] for k, c in enumerate(COMPONENTS)}}))
    errors = pd.DataFrame(rows)
    write_table(errors, out_dir / "parts" / f"errors-{name}.parquet", "prediction_errors")
    if one_step:
        write_table(pd.concat(steps, ignore_index=True), out_dir / "parts" / f"onestep-{name}.parquet",
                    "one_step_changes")
    if horizon_trials:
        write_table(pd.DataFrame(horizons), out_dir / "parts" / f"horizons-{name}.parquet", "horizon_errors")
    with AtomicFile(out_dir / "parts" / f"curves-{name}.npy") as out:
        np.save(out.file, _padded(curves))
    return {"test_pushes": len(errors), "E_av_norm": round(float(errors["E_av_norm"].mean()), 4),
            "violations": int(errors["violations"].sum()), **(model.chosen_settings() if keep_model else {})}


def fit_model(out_dir: Path, inputs: dict, *, experiment: str, predictor: str, pool_trials: int | None,
              finger_radius: float, train_dataset: str = DEFAULT_DATASET, settings: dict | None = None) -> dict:
    """Stage `model[PREDICTOR]`: the predictor fitted on the first `pool_trials` training trials
    (None: all; the flows pass their largest size), kept as
    `models/EXPERIMENT-PREDICTOR.joblib`. The fold models only measure; this is the one to use on
    new pushes (`stages.common.model_files.load_model`; beside it, its sidecar). Its summary holds
    what the fit chose (`chosen_settings`)."""
    train, _ = _datasets(inputs, train_dataset, None)
    model = make_predictor(predictor, finger_radius, settings).fit(train[:pool_trials])
    save_model(model, out_dir / "models" / f"{experiment}-{predictor}.joblib")
    return {"train_trials": model.n_train_trials_, **model.chosen_settings()}


def summarise_push(out_dir: Path, inputs: dict, *, experiment: str) -> dict:
    """Stage `evaluate`: the predict parts gathered into `prediction_errors`, `push_results`,
    `push_summary` (the paper's Table I) and the figures.

    Args:
        inputs: `errors`, every `parts/errors-*.parquet`; `curves`, the `parts/curves-*.npy` of the
            largest training-set size, one per predictor, for `figures/errors.png`; and, if any,
            `one_step`, the `parts/onestep-*.parquet`, gathered into `one_step_nmse`; and
            `horizons`, the `parts/horizons-*.parquet`, gathered into `push_horizons` and
            `figures/horizons.png`.
    """
    errors = pd.concat([read_table(path, "prediction_errors") for path in inputs["errors"]], ignore_index=True)
    summary = summarise(errors)
    if inputs.get("horizons"):
        parts = pd.concat([read_table(path, "horizon_errors") for path in inputs["horizons"]], ignore_index=True)
        horizons = horizon_table(parts, GROUP)
        write_table(horizons, out_dir / "tables" / "push_horizons.parquet", "push_horizons")
        plot_horizons(horizons, out_dir / "figures" / "horizons.png", title=f"{experiment}: h-step prediction")
    if inputs.get("one_step"):
        changes = pd.concat([read_table(path, "one_step_changes") for path in inputs["one_step"]], ignore_index=True)
        write_table(one_step_table(changes), out_dir / "tables" / "one_step_nmse.parquet", "one_step_nmse")
    write_table(errors, out_dir / "tables" / "prediction_errors.parquet", "prediction_errors")
    write_table(fold_results(errors), out_dir / "tables" / "push_results.parquet", "push_results")
    write_table(summary, out_dir / "tables" / "push_summary.parquet", "push_summary")
    curves = {Path(path).stem.removeprefix("curves-").split("@")[0]: np.load(path) for path in inputs["curves"]}
    plot_error_curves(curves, out_dir / "figures" / "errors.png", title=f"{experiment}: prediction error")
    if errors["train_trials"].nunique() > 1:
        plot_learning_curves(summary, out_dir / "figures" / "learning_curve.png", title=f"{experiment}: learning")
    return {"rows": len(errors),
            **{f"E_av_norm[{r.predictor}@{r.pool_trials}]": round(float(r.E_av_norm), 4)
               for r in summary.itertuples()}}


def one_step_table(changes: pd.DataFrame) -> pd.DataFrame:
    """Per experiment, training size and predictor: the one-step NMSE over every test step."""
    return pd.DataFrame([{**dict(zip(GROUP, keys)), **nmse(group)}
                         for keys, group in changes.groupby(GROUP, sort=False)])


def training_count(trials_path: Path, dataset: str) -> int:
    """How many trials the data set holds (for a flow to size its predict stages)."""
    trials = read_table(trials_path, "trials")
    return int((trials["dataset"] == dataset).sum())


def _datasets(inputs: dict, train_dataset: str, test_dataset: str | None):
    steps, trials = inputs["push_steps"][0], inputs["trials"][0]
    return _load(steps, trials, train_dataset), None if test_dataset is None else _load(steps, trials, test_dataset)


def _load(steps_path: Path, trials_path: Path, dataset: str) -> list[PushTrial]:
    trials = read_table(trials_path, "trials")
    chosen = trials[trials["dataset"] == dataset]
    if chosen.empty:
        known = ", ".join(sorted(trials["dataset"].unique()))
        raise InputError(f"no trials of data set '{dataset}' (has: {known})", source=trials_path, field="dataset")
    return load_trials(read_table(steps_path, "push_steps"), chosen, source=str(trials_path))


def _splits(train: list[PushTrial], test: list[PushTrial] | None, folds: int, seed: int):
    """(fold, training trials, test trials) for cross-validation, or the one transfer split."""
    if test is not None:
        yield 0, train, test
        return
    if len(train) < 2:
        raise ValueError(f"cross-validation needs at least 2 trials, got {len(train)}")
    folds = min(folds, len(train))  # 10-fold on 9 trials is leave-one-out
    fold_of = np.random.default_rng(seed).permutation(len(train)) % folds
    for fold in range(folds):
        yield fold, [t for t, f in zip(train, fold_of) if f != fold], [t for t, f in zip(train, fold_of) if f == fold]


def fold_results(errors: pd.DataFrame) -> pd.DataFrame:
    """Per experiment, training size, predictor and fold: mean errors and penetrations, total violations."""
    grouped = errors.groupby([*GROUP, "fold"], sort=False)
    table = grouped[ERRORS + PENETRATIONS].mean()
    table["n_test"] = grouped.size()
    table[VIOLATIONS] = grouped[VIOLATIONS].sum()
    return table.reset_index()


def summarise(errors: pd.DataFrame) -> pd.DataFrame:
    """The paper's Table I: per experiment, training size and predictor, over all test trials.

    Folds may differ by a trial in size, so means are over trials, not over fold means. The
    intervals are over fold means where there are folds (the folds' models are the independent
    units), over test pushes for a transfer experiment's single split.
    """
    grouped = errors.groupby(GROUP, sort=False)
    table = grouped[ERRORS + PENETRATIONS].mean()
    table["E_av_std"] = grouped["E_av"].std(ddof=0)
    table["E_av_norm_std"] = grouped["E_av_norm"].std(ddof=0)
    for column in ("E_av_norm", "E_f_norm"):
        table[f"{column}_ci95"] = grouped.apply(lambda run: half_width(
            run.groupby("fold")[column].mean() if run["fold"].nunique() > 1 else run[column]), include_groups=False)
    table["folds"] = grouped["fold"].nunique()
    table["n_test"] = grouped.size()
    table[VIOLATIONS] = grouped[VIOLATIONS].sum()
    return table.reset_index()


def _log_prediction(rec: Recording, trial: PushTrial, predictor: str, predicted: np.ndarray) -> None:
    """Ground truth as a solid mesh, the predictor as a wireframe of its colour, the finger as a ball."""
    root = f"world/trial_{trial.trial:04d}"
    steps = np.arange(len(predicted))
    times = steps / SAMPLE_HZ
    vertices, faces = trial.model.mesh()
    rec.mesh(f"{root}/truth", vertices, faces, color=trial.model.color)
    rec.pose_series(f"{root}/truth", steps, times, *se3.to_pos_quat(trial.T_world_object_true))
    rec.point_series(f"{root}/finger", steps, times, trial.finger, color=(0.95, 0.95, 0.95), radius=0.01)
    rec.wireframe(f"{root}/{predictor}", vertices, faces, color=COLORS.get(predictor, (1.0, 1.0, 1.0)))
    rec.pose_series(f"{root}/{predictor}", steps, times, *se3.to_pos_quat(predicted))


def _padded(curves: list[np.ndarray]) -> np.ndarray:
    """(pushes, longest) E_t of pushes of unequal length (real ones), NaN past each push's end."""
    stacked = np.full((len(curves), max(len(c) for c in curves)), np.nan)
    for row, curve in zip(stacked, curves):
        row[:len(curve)] = curve
    return stacked


def plot_error_curves(curves: dict[str, np.ndarray], path: Path, title: str) -> None:
    """Mean E_t over held-out pushes against time, one line per predictor, interquartile band; one
    panel per experiment where a flow tags two (`cv-static`, `shape-static`). Pushes of unequal
    length are averaged over those still going, and a line stops where fewer than `MIN_PUSHES`
    (or a tenth of them) are."""
    panels: dict[str, dict[str, np.ndarray]] = {}
    for name, series in curves.items():
        tag, _, predictor = name.rpartition("-")
        panels.setdefault(tag, {})[predictor] = np.asarray(series, dtype=float) * 1000.0
    figure, axes = plt.subplots(1, len(panels), figsize=(6.4 * len(panels), 4.0), dpi=120, squeeze=False)
    for axis, (tag, series) in zip(axes[0], sorted(panels.items())):
        for predictor, stacked in series.items():
            going = (~np.isnan(stacked)).sum(axis=0) >= max(MIN_PUSHES, len(stacked) // 10)
            stacked = stacked[:, going]
            time = np.arange(stacked.shape[1]) / SAMPLE_HZ
            axis.plot(time, np.nanmean(stacked, axis=0), label=f"{predictor} (n={len(stacked)})",
                      color=COLORS.get(predictor))
            axis.fill_between(time, np.nanpercentile(stacked, 25, axis=0), np.nanpercentile(stacked, 75, axis=0),
                              alpha=0.2, color=COLORS.get(predictor))
        axis.set_xlabel("time into push [s]")
        axis.set_ylabel("mean point error $E_t$ [mm]")
        _finish(figure, axis, f"{title} ({tag})" if tag else title, path if axis is axes[0][-1] else None)


def plot_horizons(horizons: pd.DataFrame, path: Path, title: str) -> None:
    """E_norm of h-step predictions restarted from the true pose against h, per predictor (and
    pool size, where there are several): a line above 1 at h = 1 is a poor one-step model, one that
    rises with h drifts open loop."""
    figure, axis = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    several = horizons["pool_trials"].nunique() > 1
    for (experiment, pool, name), rows in horizons.groupby(["experiment", "pool_trials", "predictor"], sort=False):
        label = f"{name}@{pool}" if several else name
        if horizons["experiment"].nunique() > 1:
            label = f"{experiment}: {label}"
        axis.plot(rows["horizon"], rows["E_norm"], marker="o", label=label, color=COLORS.get(name))
    axis.axhline(1.0, color="0.5", linewidth=0.8, linestyle="--")
    axis.set_xscale("log")
    axis.set_xlabel("horizon h [steps]")
    axis.set_ylabel("$E^{norm}$ of the h-step prediction")
    _finish(figure, axis, title, path)


def plot_learning_curves(summary: pd.DataFrame, path: Path, title: str) -> None:
    """E_av^norm against training-set size per predictor (the paper's Figs. 8 and 10), with the
    standard error of the mean over test pushes: the spread between pushes is wide, but the means
    are what the paper compares."""
    figure, axis = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for name, rows in summary.groupby("predictor", sort=False):
        rows = rows.sort_values("train_trials")
        sem = rows["E_av_norm_std"] / np.sqrt(rows["n_test"])
        axis.errorbar(rows["train_trials"], rows["E_av_norm"], yerr=sem, marker="o", capsize=3,
                      label=name, color=COLORS.get(name))
    axis.set_xscale("log")
    axis.set_xlabel("training trials")
    axis.set_ylabel("$E_{av}^{norm}$ (mean ± s.e.m.)")
    _finish(figure, axis, title, path)


def _finish(figure, axis, title: str, path: Path | None) -> None:
    """Title, grid and legend; saved to `path` when it is given (the figure's last panel)."""
    axis.set_title(title)
    axis.grid(alpha=0.3)
    axis.legend()
    if path is not None:
        save_figure(figure, path)
