"""The `grasp-sim` flow: balanced grasps of every object under its strategies, recorded and extracted."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from dashboards.blueprints import FLOW_BLUEPRINTS
from pipeline.checks import check_grasp_recordings, grasp_recordings_in
from pipeline.configs import GraspSimConfig
from pipeline.run import RunContext
from stages.grasp.extract import extract_grasps
from stages.grasp.objects import object_label
from stages.grasp.simulate import simulate_grasps


def grasp_sim(ctx: RunContext, config: GraspSimConfig) -> dict[str, Path]:
    """simulate (one stage per object, strategy and shard, fanned out) → extract → report.
    Returns the extraction's outputs (the tables)."""
    if ctx.from_dir is not None:
        check_grasp_recordings(ctx.from_dir)
        episodes = ctx.digest_files(grasp_recordings_in(ctx.from_dir))
    else:
        episodes = grasp_recordings(ctx, config)
    return ctx.run("extract-grasps", extract_grasps, {"rerun_grasps": config.rerun_grasps, "blueprint": FLOW_BLUEPRINTS["grasp-sim"]},
            {"episodes": episodes})


def grasp_recordings(ctx: RunContext, config: GraspSimConfig) -> list:
    """Simulate the config's grasps: each shard of an object's and strategy's grasps is a cached stage of its own."""
    handles = []
    for object in config.objects:
        for strategy in config.strategies_of(object):
            per_class = config.per_class_of(object, strategy)
            shards = min(config.shards, per_class)
            for shard in range(shards):  # never more shards than grasps to record
                handles.append(ctx.submit(
                    f"simulate-grasps[{object_label(object)}/{strategy}/{shard}]", simulate_grasps,
                    {"object": object, "strategy": strategy, "scales": list(config.scales), "shard": shard,
                     "stable": _share(per_class, shards, shard),
                     "unstable": _share(per_class, shards, shard),
                     "max_attempts": _share(config.max_attempts, shards, shard),
                     "give_up_attempts": _share(config.give_up_attempts, shards, shard), "seed": config.seed,
                     "world": asdict(config.world), "tactile": asdict(config.tactile),
                     "shake": asdict(config.shake), "setup": asdict(config.setup)}))
    outputs = ctx.wait(handles, label="simulate-grasps")
    return [path for output in outputs for path in output.values() if path.suffix == ".mcap"]


def _share(total: int, shards: int, shard: int) -> int:
    """Shard `shard`'s part of `total`, the remainder going to the first shards."""
    return total // shards + (1 if shard < total % shards else 0)
