"""The `demo` flow: the whole system end to end on a few simulated pushes, in a few minutes."""

from __future__ import annotations

from dashboards.blueprints import FLOW_BLUEPRINTS
from pipeline.checks import grasp_recordings_in, has_camera
from pipeline.configs import DemoConfig
from pipeline.flows.evaluation import evaluate_predictors
from pipeline.flows.grasp_closed_loop import operate_held_out, plan_held_out
from pipeline.flows.grasp_experiments import classify_grasps
from pipeline.flows.grasping import grasp_sim
from pipeline.flows.real import grasp_real
from pipeline.flows.recordings import DatasetPart, recordings_from, simulate_parts
from pipeline.flows.self_extend import learn_and_extend, register_meshes, simulated
from pipeline.flows.tracking import track_and_summarise
from pipeline.run import RunContext
from stages.push.extract import extract_push
from stages.push.simulate import DEFAULT_DATASET

FIRST_ID = 10_000_000  # the forward models' pushes, apart from the self-extension's (ids 0 to 5 999 999)
TRACK_ID = 11_000_000  # the camera push's trial id


def demo(ctx: RunContext, config: DemoConfig) -> None:
    """simulate (and one camera push) → extract → fit and evaluate the forward models (product of
    experts, LWPR, physics, references) → track the camera push with and without the learned
    model → a few balanced grasps of a cylinder, recorded, extracted and classified by stability
    (cross-validated AdaBoost and KLR) → grasps planned on a held-out box, executed open loop and
    in operation mode with AdaBoost calibrated on the cylinder's grasps → the real BTS3 grasps,
    imported and judged by the SVM (when the shared data sets are there) → a self-extending module
    library meets a box, a polyflap and a new wedge, and explores → report."""
    blueprint = FLOW_BLUEPRINTS["demo"]
    if ctx.from_dir is not None:
        episodes = recordings_from(ctx)
    else:
        parts = [DatasetPart(DEFAULT_DATASET, config.object, config.family, list(range(FIRST_ID, FIRST_ID + config.trials)))]
        if config.track_pushes:
            parts.append(DatasetPart("track", config.object, config.family,
                                     [TRACK_ID + i for i in range(config.track_pushes)], camera=config.track_camera))
        episodes = simulate_parts(ctx, parts, config)
    self_extend = config.self_extend and ctx.from_dir is None
    if self_extend:  # its pushes are extracted with the others; the predictors keep to their own data set
        register_meshes(config.self_extension)
        episodes = episodes + simulated(ctx, config.self_extension)
    tables = ctx.run("extract", extract_push, {"blueprint": blueprint}, {"episodes": episodes})
    outputs = evaluate_predictors(ctx, tables, experiment="demo", predictors=list(config.predictors),
                                  train_sizes=None, folds=config.folds, n_points=config.n_points, seed=config.seed,
                                  finger_radius=config.world.finger_radius, train_dataset=DEFAULT_DATASET,
                                  settings={"physics": {"tuning_trials": 3}, "regression": {"lwpr": {"n_epochs": 2}}},
                                  blueprint=blueprint, horizon_trials=config.horizon_trials)
    filmed = [path for path in episodes if has_camera(path)]
    model = outputs.get("models/demo-multi_expert.joblib")
    trackers = [name for name in config.trackers if name == "static" or model is not None]
    if filmed and trackers:
        track_and_summarise(ctx, "demo", {"demo": (filmed, model)}, trackers=trackers, seed=config.seed)
    if config.grasps and (ctx.from_dir is None or grasp_recordings_in(ctx.from_dir)):
        grasps = grasp_sim(ctx, config.grasp)
        closed_loop = config.plan_grasps and ctx.from_dir is None  # executing plans is simulation
        held_out = plan_held_out(ctx, config.closed_loop) if closed_loop else []
        classify_grasps(ctx, grasps, config.grasp, "Grasp stability of the demo's grasps")
        if closed_loop:
            operate_held_out(ctx, config.closed_loop, grasps, held_out)
    if config.real_grasps and config.real.folder().is_dir():  # the shared data sets are optional
        grasp_real(ctx, config.real)
    if self_extend:
        learn_and_extend(ctx, config.self_extension, tables)

