"""Stage `simulate-planned`: the planner's hypotheses on one object, each judged analytically and
executed `repeats` times; the executions recorded to MCAP like any grasp, and a table part that
sets each execution beside its hypothesis's analytic verdict (ICRA paper III, Tables I and II).

Execution k of hypothesis h draws its randomness from (seed, object, tag, h, k) alone, so the same seed
gives the same recordings. An execution whose hand never touches the object is kept in the table
at level `none` (it is a failed grasp the planner proposed), but has no recording.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from schemas.channels import GRASP_TOPICS
from schemas.errors import InputError
from schemas.tables import TABLES
from stages.common.mcap_io import RecordingWriter
from stages.common.parquet_io import write_table
from stages.grasp.episode import resting_pose
from stages.grasp.execution import (AnalyticThresholds, Uncertainty, analytic_grasp, analytic_stable, draw_truth,
                                    executed_grasp)
from stages.grasp.objects import grasp_object, object_label
from stages.grasp.physical_test import LEVELS
from stages.grasp.planner import OFFSETS, object_boxes, plan_hypotheses
from stages.grasp.simulate import GRASP_WINDOW_NS, attempt_seed, record_grasp, settings_from
from stages.grasp.world import GraspWorld


def simulate_planned(out_dir: Path, inputs: dict, *, object: str, repeats: int, seed: int, preshape: str,
                     offsets: list[float], max_boxes: int, max_hypotheses: int, uncertainty: dict, thresholds: dict,
                     world: dict, tactile: dict, shake: dict, setup: dict, only: list[str] | None = None,
                     tag: str = "") -> dict:
    """`episodes/planned-OBJECT[-TAG].mcap` and `parts/planned_grasps-OBJECT[-TAG].parquet` for one object.

    Args:
        object: a grasp object's name or a mesh file; planned for its standing pose at scale 1.
        repeats: executions of each hypothesis.
        preshape, offsets, max_boxes: the planner's (`stages.grasp.planner`).
        max_hypotheses: the first this many hypotheses only (0: all).
        only: these hypotheses only, by name (None: every one).
        tag: tells this stage's files from another's of the same object.
        uncertainty, thresholds: `Uncertainty` and `AnalyticThresholds` fields.
        world, tactile, shake, setup: as for `simulate-grasps`.
    """
    if repeats < 1:
        raise InputError("must be at least 1", source="config", field="repeats")
    params, pads, shaking, grasp_setup = settings_from(world, tactile, shake, setup)
    errors, bounds = Uncertainty(**uncertainty), AnalyticThresholds(**thresholds)
    model = grasp_object(object)
    T_nominal = resting_pose(model, "standing")
    hypotheses = plan_hypotheses(object_boxes(model, max_boxes, seed=seed), T_nominal, preshape,
                                 tuple(offsets or OFFSETS))
    hypotheses = hypotheses[:max_hypotheses] if max_hypotheses else hypotheses
    if only is not None:
        missing = sorted(set(only) - {h.name for h in hypotheses})
        if missing:
            raise InputError(f"the planner has no hypothesis '{missing[0]}' for '{object}'", source="config",
                             field="only")
        hypotheses = [h for h in hypotheses if h.name in set(only)]
    label = object_label(object) + (f"-{tag}" if tag else "")
    path = out_dir / "episodes" / f"planned-{label}.mcap"
    path.parent.mkdir(parents=True, exist_ok=True)
    rows, recorded = [], 0
    with RecordingWriter(path) as rec, GraspWorld(model, params, pads) as nominal_world:
        rec.metadata("grasps", {"object": object, "strategy": "planner", "seed": str(seed), "scales": "[1.0]",
                                "world": json.dumps(asdict(params)), "tactile": json.dumps(asdict(pads)),
                                "shake": json.dumps(asdict(shaking)), "uncertainty": json.dumps(asdict(errors))})
        for topic in sorted(GRASP_TOPICS):
            rec.declare(topic)
        for index, hypothesis in enumerate(hypotheses):
            nominal = analytic_grasp(nominal_world, hypothesis, T_nominal, grasp_setup, shaking)
            qualities = nominal.qualities if nominal else {"epsilon_force": 0.0, "epsilon_torque": 0.0,
                                                           "epsilon_cmc": float("nan")}
            planned = {"object": object, "hypothesis": hypothesis.name, "box": hypothesis.box, "face": hypothesis.face,
                       "offset": hypothesis.offset, "approach_x": hypothesis.plan.approach[0],
                       "approach_y": hypothesis.plan.approach[1], "approach_z": hypothesis.plan.approach[2],
                       "analytic_epsilon_force": qualities["epsilon_force"],
                       "analytic_epsilon_torque": qualities["epsilon_torque"],
                       "analytic_epsilon_cmc": qualities["epsilon_cmc"],
                       "analytic_stable": analytic_stable(qualities, bounds),
                       "analytic_level": nominal.outcome.level if nominal else "none"}
            for repeat in range(repeats):
                rng = np.random.default_rng(attempt_seed(seed, object, f"planner{tag}", index, repeat))
                T_true, true_params = draw_truth(T_nominal, params, rng, errors)
                with GraspWorld(model, true_params, pads) as true_world:
                    episode = executed_grasp(true_world, hypothesis, T_true, rng, errors, grasp_setup, shaking,
                                             T_nominal)
                grasp_id = ""
                if episode is not None:
                    grasp_id = f"{label}-planner-{index:03d}-{repeat:02d}"
                    record_grasp(rec, recorded * GRASP_WINDOW_NS, grasp_id, object, 1.0, episode)
                    recorded += 1
                rows.append({**planned, "repeat": repeat, "grasp": grasp_id,
                             "level": episode.outcome.level if episode else "none",
                             "stable": bool(episode and episode.outcome.stable)})
        rec.metadata("attempts", {"attempts": str(len(rows)), "misses": str(len(rows) - recorded),
                                  "stable": str(sum(row["stable"] for row in rows)),
                                  "unstable": str(recorded - sum(row["stable"] for row in rows))})
    table = pd.DataFrame(rows, columns=TABLES["planned_grasps"].names)
    write_table(table, out_dir / "parts" / f"planned_grasps-{label}.parquet", "planned_grasps")
    levels = table["level"].value_counts()
    return {"hypotheses": len(hypotheses), "executions": len(rows), "recorded": recorded,
            **{level: int(levels.get(level, 0)) for level in LEVELS}}

