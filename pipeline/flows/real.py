"""Flows that put the learned models in front of real recordings."""

from __future__ import annotations

from pipeline.configs import GraspRealConfig
from pipeline.flows.imports import touch_tables
from pipeline.home import PROJECT_ROOT
from pipeline.run import RunContext
from stages.grasp.evaluate_touch import evaluate_touch, summarise_touch

PUBLISHED = PROJECT_ROOT / "datasets" / "reference" / "real_published.csv"


def grasp_real(ctx: RunContext, config: GraspRealConfig) -> None:
    """import-bts3 → extract-touch → evaluate-touch[PROTOCOL/ORIENTATION/CLASSIFIER/FEATURES] (fanned
    out) → touch-summary → report."""
    tables = touch_tables(ctx, config)
    grasps = {"touch": [tables["tables/touch_grasps.parquet"]]}
    handles = [ctx.submit(f"evaluate-touch[{protocol}/{orientation}/{classifier}/{features}]", evaluate_touch,
                          {"protocol": protocol, "orientation": orientation, "classifier": classifier,
                           "features": features, "folds": config.folds, "seed": config.seed}, grasps)
               for protocol in config.protocols for orientation in config.orientations
               for features in config.features for classifier in config.classifiers]
    parts = [path for output in ctx.wait(handles, label="evaluate-touch") for path in output.values()]
    ctx.run("touch-summary", summarise_touch, {}, {"results": parts, "published": ctx.digest_files([PUBLISHED])})
