"""The planner's calibration and operation modes (TRO paper, Algorithms 1 and 2).

Operation mode goes down the planner's ranked hypotheses: it preshapes, approaches and closes the
hand, asks the stability classifier about the grasp's percept, and lifts only if it judges the
grasp more likely stable than not (positive log-odds); otherwise it opens the hand and takes the next hypothesis, up
to an attempt limit, after which it reports failure instead of trying on. Open-loop execution
lifts the first grasp that touches the object, whatever it feels like.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from schemas.errors import InputError
from stages.grasp.episode import GraspEpisode


OUTCOMES = ("success", "dropped", "gave_up", "no_grasp")


@dataclass(frozen=True)
class TrialResult:
    """One attempt sequence on one object: how it ended, and the hypotheses it tried in order."""

    outcome: str  # success (lifted and held), dropped (lifted, failed the test), gave_up, no_grasp
    hypotheses: tuple[str, ...]

    @property
    def attempts(self) -> int:
        return len(self.hypotheses)

    @property
    def success(self) -> bool:
        return self.outcome == "success"

    @property
    def dropped(self) -> bool:
        return self.outcome == "dropped"


def rank_hypotheses(planned: pd.DataFrame) -> list[str]:
    """The planner's order: analytically stable hypotheses first, then by ε_f, then ε_τ, higher first.

    Args:
        planned: a `planned_grasps` table of one object (one analytic verdict per hypothesis).
    """
    verdicts = planned.drop_duplicates("hypothesis")
    ordered = verdicts.sort_values(["analytic_stable", "analytic_epsilon_force", "analytic_epsilon_torque",
                                    "hypothesis"], ascending=[False, False, False, True], kind="stable")
    return list(ordered["hypothesis"])


def operate(hypotheses: list[str], attempt: Callable[[str], GraspEpisode | None],
            log_odds: Callable[[GraspEpisode], float] | None, max_attempts: int) -> TrialResult:
    """Algorithm 2 (or open loop, when `log_odds` is None) on one object.

    Args:
        hypotheses: in the planner's order.
        attempt: carries one hypothesis out up to the static state (None: no contact).
        log_odds: the classifier's log P(stable | percept) / P(unstable | percept) of a closed
            grasp (an HMM pair's: its log-likelihood ratio less its threshold); it lifts above 0.
        max_attempts: grasps at most.

    Returns:
        The trial; `no_grasp` when the planner had no hypothesis.

    Raises:
        InputError: an attempt limit below one.
    """
    if max_attempts < 1:
        raise InputError("must be at least 1", source="config", field="max_attempts")
    tried = []
    for name in hypotheses[:max_attempts]:
        tried.append(name)
        episode = attempt(name)
        if episode is None:
            continue  # nothing in the hand: open and try the next
        if log_odds is None or log_odds(episode) > 0.0:
            return TrialResult("success" if episode.outcome.stable else "dropped", tuple(tried))
    return TrialResult("gave_up" if hypotheses else "no_grasp", tuple(tried))


def trial_rates(results: list[TrialResult]) -> dict[str, float]:
    """Success, drop and give-up rates of trials, and re-grasps per success."""
    n = len(results)
    successes = sum(r.success for r in results)
    return {"trials": n, "success": successes / n, "dropped": sum(r.dropped for r in results) / n,
            "gave_up": sum(r.outcome == "gave_up" for r in results) / n,
            "regrasps_per_success": float(np.sum([r.attempts - 1 for r in results])) / successes if successes
            else float("nan")}
