"""Stage `closed-loop`: every policy's trials on one held-out object (ICRA paper; TRO Algorithm 2).

A trial is one placement of the object, drawn from the execution uncertainty, on which a policy
goes down the planner's ranked hypotheses (`stages.grasp.operation`). A rejected grasp is never
lifted: the hand opens where it is, and the object stays wherever the attempt left it; the robot
looks again (with the perception error) and plans the next hypothesis for what it sees. Policies meet the same
trials and, attempt by attempt, the same palm errors (common random numbers), so their rates
differ by what they decide alone. Policies: `open_loop` lifts the first grasp that touches;
`assess_hmm`, `assess_oneshot` and `assess_klr` lift what a calibrated classifier trusts.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from schemas.errors import InputError
from schemas.tables import TABLES
from stages.common.parquet_io import read_table, write_table
from stages.grasp.calibration import load_judge
from stages.grasp.episode import resting_pose
from stages.grasp.execution import Uncertainty, draw_truth, executed_grasp
from stages.grasp.features import held_grasp
from stages.grasp.objects import grasp_object, object_label
from stages.grasp.operation import operate, rank_hypotheses
from stages.grasp.planner import OFFSETS, object_boxes, plan_hypotheses
from stages.grasp.simulate import attempt_seed, settings_from
from stages.grasp.strategies import offset_pose
from stages.grasp.world import GraspWorld

POLICIES = {"open_loop": None, "assess_hmm": ("hmm_lr", "tactile+joints"),
            "assess_oneshot": ("adaboost", "tactile+joints"), "assess_klr": ("klr", "tactile")}
"""Policy name → the classifier and feature set it asks (None: it asks nothing). KLR judges touch
alone: the tested objects are held out from calibration, and its pose kernel compares grasps of
one object only (the IROS paper: pose does not carry across objects)."""


def closed_loop_trials(out_dir: Path, inputs: dict, *, object: str, policies: list[str], trials: int,
                       max_attempts: int, seed: int, preshape: str, offsets: list[float], max_boxes: int,
                       uncertainty: dict, world: dict, tactile: dict, shake: dict, setup: dict) -> dict:
    """`parts/closed_loop_results-OBJECT.parquet`: one row per policy and trial.

    Args:
        inputs: `planned` (the object's planned_grasps part, for the planner's ranking) and `models`
            (the calibrated classifiers, `models/stability-CLASSIFIER-FEATURES.joblib`).
        preshape, offsets, max_boxes: the planner's, as for `simulate-planned`.
    """
    unknown = [p for p in policies if p not in POLICIES]
    if unknown:
        raise InputError(f"unknown policy '{unknown[0]}' (known: {', '.join(POLICIES)})", source="config",
                         field="policies")
    judges = {policy: _judge(policy, inputs.get("models", [])) for policy in policies}
    params, pads, shaking, grasp_setup = settings_from(world, tactile, shake, setup)
    errors = Uncertainty(**uncertainty)
    model = grasp_object(object)
    T_nominal = resting_pose(model, "standing")
    boxes = object_boxes(model, max_boxes, seed=seed)
    hypotheses = {h.name: h for h in plan_hypotheses(boxes, T_nominal, preshape, tuple(offsets or OFFSETS))}
    [planned] = inputs["planned"]
    ranked = [name for name in rank_hypotheses(read_table(planned, "planned_grasps")) if name in hypotheses]
    rows = []
    for trial in range(trials):
        T_true, true_params = draw_truth(T_nominal, params, np.random.default_rng(
            attempt_seed(seed, object, "trial", trial, 0)), errors)
        with GraspWorld(model, true_params, pads) as scene:
            for policy in policies:
                attempts, touched, held = 0, False, False  # so far in this trial: each attempt draws its own errors
                started = time.perf_counter()

                def attempt(name: str):
                    nonlocal attempts, touched, held
                    attempts += 1
                    rng = np.random.default_rng(attempt_seed(seed, object, "attempt", trial, attempts))
                    if held:  # the last grasp was rejected: the hand opens where it is
                        scene.release()
                    if not touched:  # the object as placed, the plan for its nominal pose
                        episode = executed_grasp(scene, hypotheses[name], T_true, rng, errors, grasp_setup, shaking,
                                                 T_nominal)
                    else:  # look again, and plan for what is seen
                        T_seen = offset_pose(scene.object_pose(), rng, errors.position_sd, errors.yaw_sd_deg)
                        replanned = {h.name: h for h in plan_hypotheses(boxes, T_seen, preshape,
                                                                        tuple(offsets or OFFSETS))}
                        episode = None if name not in replanned else executed_grasp(
                            scene, replanned[name], None, rng, errors, grasp_setup, shaking, T_seen)
                    held = episode is not None
                    touched = touched or held
                    return episode

                judge = judges[policy]
                log_odds = None if judge is None else (
                    lambda episode: judge(held_grasp(episode.samples, episode.T_world_perceived,
                                                     episode.plan.angle_to_gravity(), object)))
                result = operate(ranked, attempt, log_odds, max_attempts)
                seconds = time.perf_counter() - started
                rows.append({"policy": policy, "object": object, "trial": trial, "attempts": result.attempts,
                             "success": result.success, "dropped": result.dropped, "outcome": result.outcome,
                             "tried": " ".join(result.hypotheses),
                             "seconds_per_attempt": seconds / max(1, result.attempts)})
    table = pd.DataFrame(rows, columns=TABLES["closed_loop_results"].names)
    write_table(table, out_dir / "parts" / f"closed_loop_results-{object_label(object)}.parquet", "closed_loop_results")
    return {policy: float(table.loc[table["policy"] == policy, "success"].mean()) for policy in policies}


def _judge(policy: str, models: list[Path]):
    """The policy's classifier from the calibrated `models`, or None for open loop."""
    if POLICIES[policy] is None:
        return None
    classifier, features = POLICIES[policy]
    name = f"stability-{classifier}-{features.replace('+', '_')}.joblib"
    found = [path for path in models if Path(path).name == name]
    if not found:
        raise InputError(f"policy '{policy}' needs the calibrated classifier {name}", source="models", field="policies")
    return load_judge(found[0])
