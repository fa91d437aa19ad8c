"""`push-ablation`: the variants of the product of experts on the same pushes of exp 1 and exp 3."""

from __future__ import annotations

from dashboards.blueprints import FLOW_BLUEPRINTS
from pipeline.configs import PushAblationConfig
from pipeline.flows.push_experiments import EXPERIMENTS, TEST_IDS, parts
from pipeline.flows.recordings import recordings_from, simulate_parts
from pipeline.run import RunContext
from stages.push.ablation import predict_variant, summarise_ablation
from stages.push.extract import extract_push

FIRST_IDS = {"exp1": 0, "exp3": 1_000_000}  # each experiment's training trials, so no id is shared


def push_ablation(ctx: RunContext, config: PushAblationConfig) -> None:
    """simulate (each experiment's data sets) → extract → predict-variant[EXPERIMENT/VARIANT] → ablation → report."""
    if ctx.from_dir is not None:
        episodes = recordings_from(ctx)
    else:
        datasets = []
        for name in config.experiments:
            experiment = EXPERIMENTS[f"push-{name}"]
            datasets += parts(f"{name}-train", experiment.train, config.trials, FIRST_IDS[name])
            if experiment.test is not None:
                datasets += parts(f"{name}-test", experiment.test, config.test_trials, TEST_IDS + FIRST_IDS[name])
        episodes = simulate_parts(ctx, datasets, config)
    tables = ctx.run("extract", extract_push, {"blueprint": FLOW_BLUEPRINTS["push-exp"], "camera_trials": 0},
                     {"episodes": episodes})
    inputs = {"push_steps": [tables["tables/push_steps.parquet"]], "trials": [tables["tables/trials.parquet"]]}
    runs = [(name, variant) for name in config.experiments for variant in config.variants]
    handles = []
    for name, variant in runs:
        transfer = EXPERIMENTS[f"push-{name}"].test is not None
        design = {"test_dataset": f"{name}-test"} if transfer else {"folds": config.folds}
        handles.append(ctx.submit(f"predict-variant[{name}/{variant}]", predict_variant,
                                  {"experiment": name, "variant": variant, "pool_trials": config.trials,
                                   "n_points": config.n_points, "seed": config.seed,
                                   "finger_radius": config.world.finger_radius, "train_dataset": f"{name}-train",
                                   **design}, inputs))
    errors = [path for output in ctx.wait(handles, label="predict-variant") for rel, path in output.items()
              if rel.startswith("parts/errors-")]
    ctx.run("ablation", summarise_ablation, {"variants": [variant for _, variant in runs]}, {"errors": errors})
