"""The grasp-stability experiments: `grasp-exp-objects` (TRO paper, Table II)."""

from __future__ import annotations

from pipeline.configs import GraspExpConfig
from pipeline.flows.grasping import grasp_sim
from pipeline.run import RunContext
from stages.grasp.evaluate import FEATURE_SETS
from stages.grasp.experiments import evaluate_grasps, summarise_grasps


def grasp_exp_objects(ctx: RunContext, config: GraspExpConfig) -> None:
    """grasps (simulated, or `--from` recordings) → extract → evaluate-grasps[EXPERIMENT/CLASSIFIER/FEATURES]
    for known, unknown and all objects, fanned out → grasp-summary → report."""
    tables = grasp_sim(ctx, config)
    inputs = {"grasp_sequences": [tables["tables/grasp_sequences.parquet"]],
              "grasps": [tables["tables/grasps.parquet"]]}
    handles = []
    for experiment in config.experiments:
        for classifier in config.classifiers:
            for features in config.features or FEATURE_SETS[classifier]:
                if features not in FEATURE_SETS[classifier]:
                    continue
                handles.append(ctx.submit(
                    f"evaluate-grasps[{experiment}/{classifier}/{features}]", evaluate_grasps,
                    {"experiment": experiment, "classifier": classifier, "features": features, "folds": config.folds,
                     "seed": config.seed, "settings": config.settings_of(classifier)}, inputs))
    parts = [path for output in ctx.wait(handles, label="evaluate-grasps") for path in output.values()]
    ctx.run("grasp-summary", summarise_grasps, {"title": "Stability classification on known and unknown objects"},
            {"results": parts})
