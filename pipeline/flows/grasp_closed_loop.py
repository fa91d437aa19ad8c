"""The `grasp-closed-loop` flow: the planner with online stability assessment (ICRA paper; TRO
Algorithms 1 and 2) on objects held out from calibration."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from pipeline.configs import GraspClosedLoopConfig
from pipeline.run import RunContext
from stages.common.parquet_io import read_table
from stages.grasp.calibration import calibrate
from stages.grasp.closed_loop import POLICIES, closed_loop_trials
from stages.grasp.closed_loop_summary import summarise_closed_loop
from stages.grasp.extract import extract_grasps
from stages.grasp.icra_thresholds import icra_thresholds
from stages.grasp.objects import object_label
from stages.grasp.operation import rank_hypotheses
from stages.grasp.planned import simulate_planned


def grasp_closed_loop(ctx: RunContext, config: GraspClosedLoopConfig) -> None:
    """simulate-planned[calibration objects] → extract-grasps → calibrate[CLASSIFIER] and
    icra-thresholds (ICRA Table III); simulate-planned[held-out objects] → simulate-planned[first/repeated];
    closed-loop[held-out object] (every policy) → closed-loop-summary → report."""
    executing = _executing(config)
    calibration = [ctx.submit(f"simulate-planned[{object_label(o)}/calibration]", simulate_planned,
                              {**executing, "object": o, "repeats": config.calibration_repeats, "tag": "calibration"})
                   for o in config.calibration_objects]
    held_out = plan_held_out(ctx, config)
    episodes = [p for out in ctx.wait(calibration, label="simulate-planned") for p in out.values() if p.suffix == ".mcap"]
    tables = ctx.run("extract-grasps", extract_grasps, {"rerun_grasps": 0}, {"episodes": episodes})
    table_iii = None if not config.icra_folds else ctx.submit(
        "icra-thresholds", icra_thresholds,
        {"features": "tactile+joints", "folds": config.icra_folds, "seed": config.seed,
         "states": list(config.icra_states), "mixtures": list(config.icra_mixtures)},
        {"grasp_sequences": [tables["tables/grasp_sequences.parquet"]], "grasps": [tables["tables/grasps.parquet"]]})
    operate_held_out(ctx, config, tables, held_out)
    if table_iii is not None:
        ctx.wait([table_iii], label="icra-thresholds")


def plan_held_out(ctx: RunContext, config: GraspClosedLoopConfig) -> list:
    """Submit `simulate-planned` for each held-out object: its hypotheses judged and executed."""
    return [ctx.submit(f"simulate-planned[{object_label(o)}]", simulate_planned,
                       {**_executing(config), "object": o, "repeats": config.repeats}) for o in config.objects]


def operate_held_out(ctx: RunContext, config: GraspClosedLoopConfig, tables: dict, held_out: list) -> None:
    """calibrate[CLASSIFIER] on the grasp `tables`; simulate-planned[first/repeated] (when
    `repeated_grasps`); closed-loop[held-out object] on the planned parts of `held_out`;
    closed-loop-summary."""
    planner, world = _planner(config), _world(config)
    grasps = {"grasp_sequences": [tables["tables/grasp_sequences.parquet"]], "grasps": [tables["tables/grasps.parquet"]]}
    classifiers = sorted({POLICIES[p] for p in config.policies if POLICIES[p] is not None})
    models = [ctx.submit(f"calibrate[{classifier}/{features}]", calibrate,
                         {"classifier": classifier, "features": features, "seed": config.seed,
                          "settings": {"n_states": config.hmm_states, "n_mix": config.hmm_mix}
                          if classifier.startswith("hmm") else {}}, grasps)
              for classifier, features in classifiers]
    planned = [next(p for p in out.values() if p.suffix == ".parquet")
               for out in ctx.wait(held_out, label="simulate-planned")]
    repeated = None
    if config.repeated_grasps and config.repeated_times:
        only = _spread(rank_hypotheses(read_table(planned[0], "planned_grasps")), config.repeated_grasps)
        repeated = ctx.submit(f"simulate-planned[{object_label(config.objects[0])}/repeated]", simulate_planned,
                              {**_executing(config), "object": config.objects[0], "repeats": config.repeated_times,
                               "tag": "repeated", "only": only})
    saved = [p for out in (ctx.wait(models, label="calibrate") if models else []) for p in out.values()]
    trials = [ctx.submit(f"closed-loop[{object_label(o)}]", closed_loop_trials,
                         {**planner, **world, "object": o, "policies": list(config.policies), "trials": config.trials,
                          "max_attempts": config.max_attempts, "uncertainty": asdict(config.uncertainty)},
                         {"planned": [part], "models": saved})
              for o, part in zip(config.objects, planned)]
    results = [p for out in ctx.wait(trials, label="closed-loop") for p in out.values()]
    repeated_parts: list[Path] = [] if repeated is None else [
        p for p in ctx.wait([repeated], label="repeated")[0].values() if p.suffix == ".parquet"]
    ctx.run("closed-loop-summary", summarise_closed_loop,
            {"planner": planner, "seed": config.seed, "stable_level": config.shake.stable_level},
            {"planned": planned, "repeated": repeated_parts, "results": results})


def _planner(config: GraspClosedLoopConfig) -> dict:
    return {"preshape": config.preshape, "offsets": list(config.offsets), "max_boxes": config.max_boxes}


def _world(config: GraspClosedLoopConfig) -> dict:
    return {"seed": config.seed, "world": asdict(config.world), "tactile": asdict(config.tactile),
            "shake": asdict(config.shake), "setup": asdict(config.setup)}


def _executing(config: GraspClosedLoopConfig) -> dict:
    """simulate-planned's parameters, but for the object and its repeats."""
    return {**_planner(config), **_world(config), "uncertainty": asdict(config.uncertainty),
            "thresholds": asdict(config.thresholds), "max_hypotheses": config.max_hypotheses}


def _spread(ranked: list[str], count: int) -> list[str]:
    """`count` hypotheses spread evenly over the planner's ranking, from the best to the worst."""
    if not ranked or count == 0:
        return []
    return [ranked[i] for i in sorted(set(np.linspace(0, len(ranked) - 1, min(count, len(ranked))).round().astype(int)))]
