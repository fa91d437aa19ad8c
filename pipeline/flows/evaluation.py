"""Wiring shared by the push flows: evaluate predictors as parallel `predict` and `model` stages,
then gather them in one `evaluate` stage."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pipeline.run import RunContext
from stages.push.evaluate import fit_model, predict_push, summarise_push, training_count


def expert_settings(tuning_pushes: int) -> dict:
    """Settings of the expert predictors that hold out `tuning_pushes` training pushes (at most)
    for their bandwidth search; below 2, the search keeps the start bandwidths."""
    return {name: {"tuning_pushes": tuning_pushes} for name in ("single_expert", "multi_expert")}


def evaluate_predictors(ctx: RunContext, tables: dict[str, Path], *, experiment: str, **design) -> dict[str, Path]:
    """predict[PREDICTOR@N] for every predictor and training-set size and the model of every
    predictor, fanned out over the runner's workers (`predictions`); then evaluate. Returns the
    models' and evaluate's outputs (`models/EXPERIMENT-PREDICTOR.joblib`, the tables and figures)."""
    parts = predictions(ctx, tables, experiment=experiment, **design)
    return {**parts.models, **gather_predictions(ctx, [parts], experiment)}


@dataclass
class Predictions:
    """The outputs of one experiment's predict and model stages."""

    models: dict[str, Path]
    errors: list[Path]
    curves: list[Path]
    one_step: list[Path]
    horizons: list[Path]


def predictions(ctx: RunContext, tables: dict[str, Path], *, experiment: str, predictors: list[str],
                train_sizes: list[int] | None, folds: int, n_points: int, seed: int, finger_radius: float,
                train_dataset: str, test_dataset: str | None = None, settings: dict | None = None,
                rerun_trials: int = 3, blueprint: dict | None = None, tag: str = "",
                one_step: bool = False, horizon_trials: int = 3) -> Predictions:
    """predict[TAG PREDICTOR@N] for every predictor and training-set size and, for cross-validation,
    model[TAG PREDICTOR] for every predictor (a transfer experiment's largest predict stage keeps
    its model instead). `train_sizes` None means every training trial; the Rerun recording shows the
    largest size. A `tag` keeps the stages and parts of two experiments of one flow apart; with
    `one_step`, the predict stages also measure the one-step planar change; the first
    `horizon_trials` test pushes of each fold also give their h-step errors (`stages.push.horizons`)."""
    inputs = {"push_steps": [tables["tables/push_steps.parquet"]], "trials": [tables["tables/trials.parquet"]]}
    available = training_count(tables["tables/trials.parquet"], train_dataset)
    sizes = sorted({min(size, available) for size in (train_sizes or [available])}, reverse=True)
    # Each stage gets only what it reads, so a change to one predictor's settings recomputes its
    # stages alone.
    def own(name: str) -> dict:
        chosen = {name: settings[name]} if name in (settings or {}) else None
        return {"experiment": experiment, "predictor": name, "finger_radius": finger_radius,
                "train_dataset": train_dataset, "settings": chosen}

    design = {"test_dataset": test_dataset} if test_dataset is not None else {"folds": folds}
    design |= {"tag": tag} if tag else {}
    design |= {"one_step": True} if one_step else {}
    # The largest (slowest) parts first, so that the workers finish together.
    parts = [(name, size) for size in sizes for name in predictors]
    # A transfer experiment's largest predict stage learns from the whole pool, as `model` would:
    # it keeps that model instead of a model stage fitting it again.
    transfer = test_dataset is not None
    predicted = [ctx.submit(f"predict[{tag}{name}@{size}]", predict_push,
                            {**own(name), **design, "pool_trials": size, "n_points": n_points, "seed": seed,
                             "horizon_trials": horizon_trials,
                             "rerun_trials": rerun_trials if size == sizes[0] else 0, "blueprint": blueprint,
                             **({"keep_model": True} if transfer and size == sizes[0] else {})},
                            inputs) for name, size in parts]
    models = [] if transfer else [ctx.submit(f"model[{tag}{name}]", fit_model, {**own(name), "pool_trials": sizes[0]},
                                             inputs) for name in predictors]
    outputs = ctx.wait(predicted, label="predict")
    fitted = {rel: path for output in [*outputs, *(ctx.wait(models, label="model") if models else [])]
              for rel, path in output.items() if rel.startswith("models/")}
    return Predictions(
        models=fitted,
        errors=[path for output in outputs for rel, path in output.items() if rel.startswith("parts/errors-")],
        curves=[path for (name, size), output in zip(parts, outputs) if size == sizes[0]
                for rel, path in output.items() if rel.startswith("parts/curves-")],
        one_step=[path for output in outputs for rel, path in output.items() if rel.startswith("parts/onestep-")],
        horizons=[path for output in outputs for rel, path in output.items() if rel.startswith("parts/horizons-")])


def gather_predictions(ctx: RunContext, experiments: list[Predictions], title: str) -> dict[str, Path]:
    """The `evaluate` stage over the parts of one or more experiments; returns its outputs."""
    inputs = {"errors": [p for parts in experiments for p in parts.errors],
              "curves": [p for parts in experiments for p in parts.curves]}
    inputs["horizons"] = [p for parts in experiments for p in parts.horizons]
    one_step = [p for parts in experiments for p in parts.one_step]
    return ctx.run("evaluate", summarise_push, {"experiment": title}, inputs | ({"one_step": one_step} if one_step else {}))
