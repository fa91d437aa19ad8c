"""The closed-loop flow's tables in the ICRA layout, on hand-made rows."""

import pandas as pd

from stages.grasp.closed_loop_summary import closed_loop_summary, planned_levels, repeated_levels


def execution(hypothesis, analytic_stable, analytic_level, level, stable):
    return {"object": "jug", "hypothesis": hypothesis, "analytic_stable": analytic_stable,
            "analytic_level": analytic_level, "level": level, "stable": stable}


def test_table_one_counts_levels_per_analytic_label_and_the_nominal_grasps_that_held():
    planned = pd.DataFrame([
        execution("b0+x@0mm/0", True, "pushed", "pushed", True),
        execution("b0+x@15mm/0", True, "pushed", "reached", False),  # held nominally: the uncertainty broke it
        execution("b0-y@0mm/0", True, "transported", "transported", False),  # never held: the dynamics
        execution("b0-z@0mm/0", False, "reached", "rotated", True),
    ])
    levels = planned_levels(planned).set_index("analytic")
    stable = levels.loc["s"]
    assert (stable["planned"], stable["with_offsets"]) == (2, 3)  # b0+x at two offsets is one planned grasp
    assert (stable["pushed"], stable["reached"], stable["transported"], stable["rotated"]) == (1, 1, 1, 0)
    assert (stable["stable"], stable["unstable"], stable["nominal_stable"]) == (1, 2, 2)
    assert (levels.loc["u", "rotated"], levels.loc["u", "nominal_stable"]) == (1, 0)
    assert planned_levels(planned, stable_level="transported").set_index("analytic").loc["s", "nominal_stable"] == 3


def test_table_two_spreads_each_repeated_grasp_and_an_empty_one_stays_a_table():
    repeated = pd.DataFrame([execution("g", True, "pushed", level, level == "pushed")
                             for level in ("pushed", "pushed", "lifted")])
    [row] = repeated_levels(repeated).to_dict("records")
    assert (row["analytic"], row["executions"], row["pushed"], row["lifted"], row["reached"]) == ("S", 3, 2, 1, 0)
    assert repeated_levels(repeated.iloc[:0]).empty


def test_summary_rates_per_policy_and_over_all_objects():
    rows = [{"policy": "open_loop", "object": o, "trial": t, "attempts": 1, "success": s, "dropped": not s,
             "outcome": "success" if s else "dropped", "tried": "a", "seconds_per_attempt": 2.0}
            for o, t, s in (("jug", 0, True), ("jug", 1, False), ("mug", 0, True), ("mug", 1, True))]
    rows.append({"policy": "assess_oneshot", "object": "jug", "trial": 0, "attempts": 3, "success": True,
                 "dropped": False, "outcome": "success", "tried": "a b c", "seconds_per_attempt": 1.0})
    summary = closed_loop_summary(pd.DataFrame(rows)).set_index(["object", "policy"])
    assert summary.loc[("jug", "open_loop"), "success"] == 0.5 and summary.loc[("all", "open_loop"), "success"] == 0.75
    assert summary.loc[("all", "open_loop"), "dropped"] == 0.25
    assert summary.loc[("jug", "assess_oneshot"), "regrasps_per_success"] == 2.0
    # Trial 0 of the jug: open loop held, so the re-grasping policy avoided no drop there.
    assert summary.loc[("jug", "assess_oneshot"), ["drops_avoided", "drops_added"]].tolist() == [0, 0]


def test_paired_drops_count_only_the_trials_where_the_policies_differ():
    def trial(policy, t, dropped):
        return {"policy": policy, "object": "jug", "trial": t, "attempts": 1, "success": not dropped,
                "dropped": dropped, "outcome": "dropped" if dropped else "success", "tried": "a",
                "seconds_per_attempt": 1.0}
    open_drops = [True] * 8 + [False] * 4
    assessed = [False] * 7 + [True] + [True] + [False] * 3  # avoids 7 of open loop's drops, adds one
    rows = [trial("open_loop", t, d) for t, d in enumerate(open_drops)]
    rows += [trial("assess_hmm", t, d) for t, d in enumerate(assessed)]
    summary = closed_loop_summary(pd.DataFrame(rows)).set_index(["object", "policy"])
    hmm = summary.loc[("jug", "assess_hmm")]
    assert (hmm["drops_avoided"], hmm["drops_added"]) == (7, 1)
    assert abs(hmm["drop_p_value"] - 9 / 256) < 1e-12  # P(at least 7 of 8 heads)
    assert summary.loc[("jug", "open_loop"), ["drops_avoided", "drops_added"]].tolist() == [0, 0]
