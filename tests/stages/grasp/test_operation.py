import math
from types import SimpleNamespace

import pandas as pd
import pytest

from schemas.errors import InputError
from stages.grasp.operation import operate, rank_hypotheses, trial_rates


def grasp(stable):
    return SimpleNamespace(outcome=SimpleNamespace(stable=stable))


def test_operation_mode_stops_at_its_attempt_limit_and_reports_failure():
    calls = []
    result = operate([f"h{i}" for i in range(10)], lambda name: calls.append(name) or grasp(True),
                     log_odds=lambda episode: -1.0, max_attempts=4)
    assert result.outcome == "gave_up" and not result.success and not result.dropped
    assert result.attempts == 4 and calls == ["h0", "h1", "h2", "h3"]


def test_operation_mode_regrasps_until_the_classifier_trusts_a_grasp_and_open_loop_lifts_the_first():
    grasps = {"a": None, "b": grasp(False), "c": grasp(True)}
    judged = {"b": -0.8, "c": 2.2}
    closed = operate(list(grasps), grasps.get, lambda episode: judged["b" if episode is grasps["b"] else "c"], 5)
    assert closed.outcome == "success" and closed.hypotheses == ("a", "b", "c")
    open_loop = operate(list(grasps), grasps.get, None, 5)
    assert open_loop.outcome == "dropped" and open_loop.hypotheses == ("a", "b")  # "a" never touched


def test_no_hypothesis_is_an_explicit_no_grasp_and_a_zero_limit_an_error():
    assert operate([], lambda name: grasp(True), None, 3).outcome == "no_grasp"
    with pytest.raises(InputError, match="field 'max_attempts'"):
        operate(["h"], lambda name: grasp(True), None, 0)


def test_the_planner_tries_analytically_stable_grasps_first_best_epsilon_first():
    planned = pd.DataFrame({"hypothesis": ["u", "s1", "s1", "s2"], "analytic_stable": [False, True, True, True],
                            "analytic_epsilon_force": [0.9, 0.3, 0.3, 0.5], "analytic_epsilon_torque": [0.1] * 4})
    assert rank_hypotheses(planned) == ["s2", "s1", "u"]


def test_trial_rates_count_regrasps_per_success():
    results = [operate(["a", "b"], {"a": None, "b": grasp(True)}.get, None, 2),
               operate(["a"], lambda name: grasp(False), None, 1)]
    rates = trial_rates(results)
    assert rates["success"] == 0.5 and rates["dropped"] == 0.5 and rates["regrasps_per_success"] == 1.0
    assert math.isnan(trial_rates(results[1:])["regrasps_per_success"])
