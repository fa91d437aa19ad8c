"""Flows that put the learned models in front of real recordings."""

from __future__ import annotations

from pipeline.configs import GraspRealConfig, PushRealConfig
from pipeline.flows.evaluation import expert_settings, gather_predictions, predictions
from pipeline.flows.imports import mit_push_tables, touch_tables
from pipeline.home import PROJECT_ROOT
from pipeline.run import RunContext
from stages.common.published import published_figures
from stages.grasp.evaluate_touch import evaluate_touch, summarise_touch
from stages.push.import_mit import object_name
from stages.push.resample import resample_push

PUBLISHED = PROJECT_ROOT / "datasets" / "reference" / "real_published.csv"


def push_real(ctx: RunContext, config: PushRealConfig) -> None:
    """import-mit-push → extract → resample-push (the models' step rate; train and test shapes) →
    predict[cv-PREDICTOR@N] (10-fold over the training pushes) and predict[shape-PREDICTOR@N]
    (all training shapes, tested on the new one) → evaluate → published → report."""
    raw = mit_push_tables(ctx, config)
    shapes = {"train": [object_name(s) for s in config.train_shapes], "test": [object_name(s) for s in config.test_shapes]}
    resampled = ctx.run("resample-push", resample_push, {"rate_hz": config.rate_hz, "datasets": shapes},
                        {"push_steps": [raw["tables/push_steps.parquet"]], "trials": [raw["tables/trials.parquet"]]})
    tables = {f"tables/{name}.parquet": resampled[f"tables/resampled/{name}.parquet"] for name in ("push_steps", "trials")}
    design = {"predictors": list(config.predictors), "train_sizes": None, "folds": config.folds,
              "n_points": config.n_points, "seed": config.seed, "finger_radius": config.tip_radius,
              "train_dataset": "train", "one_step": True, "settings": expert_settings(config.tuning_pushes)}
    known = predictions(ctx, tables, experiment="real-cv", tag="cv-", **design)
    new_shape = predictions(ctx, tables, experiment="real-new-shape", tag="shape-", test_dataset="test", **design)
    gather_predictions(ctx, [known, new_shape], "push-real")
    ctx.run("published", published_figures, {"dataset": "mit-push"}, {"published": ctx.digest_files([PUBLISHED])})


def grasp_real(ctx: RunContext, config: GraspRealConfig) -> None:
    """import-bts3 → extract-touch → evaluate-touch[PROTOCOL/ORIENTATION/CLASSIFIER/FEATURES] (fanned
    out) → touch-summary → published → report."""
    tables = touch_tables(ctx, config)
    grasps = {"touch": [tables["tables/touch_grasps.parquet"]]}
    handles = [ctx.submit(f"evaluate-touch[{protocol}/{orientation}/{classifier}/{features}]", evaluate_touch,
                          {"protocol": protocol, "orientation": orientation, "classifier": classifier,
                           "features": features, "folds": config.folds, "seed": config.seed}, grasps)
               for protocol in config.protocols for orientation in config.orientations
               for features in config.features for classifier in config.classifiers]
    parts = [path for output in ctx.wait(handles, label="evaluate-touch") for path in output.values()]
    ctx.run("touch-summary", summarise_touch, {}, {"results": parts})
    ctx.run("published", published_figures, {"dataset": "bts3"}, {"published": ctx.digest_files([PUBLISHED])})
