import json
import math
from dataclasses import asdict

import numpy as np
import pandas as pd

from stages.common.mcap_io import RecordingWriter
from stages.grasp.episode import resting_pose
from stages.grasp.execution import (AnalyticThresholds, Uncertainty, analytic_grasp, analytic_stable, draw_truth,
                                    executed_grasp)
from stages.grasp.extract import extract_grasps
from stages.grasp.features import grasp_data, held_grasp
from stages.grasp.objects import grasp_object
from stages.grasp.planner import object_boxes, plan_hypotheses
from stages.grasp.simulate import record_grasp
from stages.grasp.world import GraspWorld, GraspWorldParams


def test_the_analytic_label_needs_both_epsilons_above_their_minima_and_the_centroid_near_the_mass():
    good = {"epsilon_force": 0.3, "epsilon_torque": 0.02, "epsilon_cmc": 0.01}
    assert analytic_stable(good)
    assert not analytic_stable({**good, "epsilon_force": 0.0})  # no force closure
    assert not analytic_stable({**good, "epsilon_cmc": math.nan})  # no contacts
    assert not analytic_stable(good, AnalyticThresholds(epsilon_torque=0.05))
    assert not analytic_stable(good, AnalyticThresholds(epsilon_cmc=0.005))
    assert not analytic_stable({**good, "epsilon_cmc": 0.05})  # off the centre of mass by the default


def test_a_planned_top_grasp_of_a_cylinder_is_force_closure_and_an_exact_execution_matches_it():
    cylinder = grasp_object("cylinder")
    T = resting_pose(cylinder, "standing")
    [top] = [h for h in plan_hypotheses(object_boxes(cylinder), T) if h.plan.approach[2] < -0.99 and h.offset == 0.0][:1]
    with GraspWorld(cylinder) as world:
        nominal = analytic_grasp(world, top, T)
    assert nominal is not None and analytic_stable(nominal.qualities)
    certain = Uncertainty(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    rng = np.random.default_rng(0)
    T_true, params = draw_truth(T, GraspWorldParams(), rng, certain)
    assert np.allclose(T_true, T) and params == GraspWorldParams()
    with GraspWorld(cylinder, params) as world:
        exact = executed_grasp(world, top, T_true, rng, certain)
    assert exact is not None and exact.outcome.level == nominal.outcome.level
    assert np.allclose(exact.T_world_hand[:3, 3], nominal.T_world_hand[:3, 3], atol=2e-3)


def _cylinder_off_its_perceived_pose():
    """The cylinder, where the robot perceives it, its first side hypothesis, and its true pose 1.3 cm off."""
    cylinder = grasp_object("cylinder")
    T = resting_pose(cylinder, "standing")
    T_true = T.copy()
    T_true[:2, 3] += (0.01, -0.008)
    return cylinder, T, plan_hypotheses(object_boxes(cylinder), T)[0], T_true


def test_a_held_grasp_is_seen_as_its_recording_would_be_after_extraction(tmp_path):
    """The percept the closed loop asks about is the one calibration learnt from: both relative to
    where the robot perceived the object, not to its true pose."""
    cylinder, T, side, T_true = _cylinder_off_its_perceived_pose()
    with GraspWorld(cylinder) as world:
        episode = executed_grasp(world, side, T_true, np.random.default_rng(3), T_perceived=T)
    path = tmp_path / "episodes" / "grasps-cylinder-planner-00.mcap"
    path.parent.mkdir()
    with RecordingWriter(path) as rec:
        rec.metadata("grasps", {"object": "cylinder", "strategy": "planner", "tactile": json.dumps(asdict(world.tactile_params))})
        rec.metadata("attempts", {"attempts": "1", "misses": "0"})
        record_grasp(rec, 0, "g", "cylinder", 1.0, episode)
    extract_grasps(tmp_path, {"episodes": [path]}, rerun_grasps=0)
    recorded = grasp_data(pd.read_parquet(tmp_path / "tables" / "grasp_sequences.parquet"),
                          pd.read_parquet(tmp_path / "tables" / "grasps.parquet"))
    held = held_grasp(episode.samples, episode.T_world_perceived, episode.plan.angle_to_gravity(), "cylinder")
    assert np.allclose(held.sequences[0], recorded.sequences[0])
    assert np.allclose(held.touch_and_pose(), recorded.touch_and_pose(), atol=1e-9)


def test_a_rejected_grasp_leaves_the_object_where_the_attempt_left_it():
    cylinder, T, side, T_true = _cylinder_off_its_perceived_pose()
    with GraspWorld(cylinder) as world:
        first = executed_grasp(world, side, T_true, np.random.default_rng(3), T_perceived=T)
        assert first is not None
        world.release()  # the grasp was judged unstable: never lifted
        left = world.object_pose()
        assert not world.hand_touches("object")
        assert np.linalg.norm(left[:3, 3] - first.T_world_object[:3, 3]) < 0.01  # as the closing left it
        assert abs(left[2, 3] - T_true[2, 3]) < 0.005  # on the table, not where the physical test took it
        moved = left.copy()
        moved[:2, 3] += (0.03, 0.02)  # wherever the attempts have put it
        world.place_object(moved)
        world.step(0.2)
        again = executed_grasp(world, plan_hypotheses(object_boxes(cylinder), moved)[0], None,
                               np.random.default_rng(6), T_perceived=moved)
    assert again is not None
    start = again.samples[0].T_world_object[:3, 3]
    assert np.linalg.norm(start - moved[:3, 3]) < 0.01 < np.linalg.norm(start - T_true[:3, 3])  # not put back
    np.testing.assert_allclose(again.T_world_perceived, moved)
