"""The `demo` flow: the whole system end to end on a few simulated pushes, in about a minute."""

from __future__ import annotations

from pipeline.configs import DemoConfig
from pipeline.flows.evaluation import evaluate_predictors
from pipeline.flows.recordings import push_recordings
from pipeline.run import RunContext
from dashboards.blueprints import FLOW_BLUEPRINTS
from stages.push.simulate import DEFAULT_DATASET
from stages.push.extract import extract_push


def demo(ctx: RunContext, config: DemoConfig) -> None:
    """simulate → extract → fit and evaluate the forward models (product of experts, LWPR, physics,
    references) → report."""
    blueprint = FLOW_BLUEPRINTS["demo"]
    episodes = push_recordings(ctx, config)
    tables = ctx.run("extract", extract_push, {"blueprint": blueprint}, {"episodes": episodes})
    evaluate_predictors(ctx, tables, experiment="demo", predictors=list(config.predictors), train_sizes=None,
                        folds=config.folds, n_points=config.n_points, seed=config.seed,
                        finger_radius=config.world.finger_radius, train_dataset=DEFAULT_DATASET,
                        settings={"physics": {"tuning_trials": 3}, "regression": {"lwpr": {"n_epochs": 2}}},
                        blueprint=blueprint)
