"""Confidence intervals and paired tests for the tables' comparisons (scipy.stats).

A table that says one method beats another shows how sure it is: a Student-t interval of a mean
over independent units (folds, or test pushes), and for two methods judged on the same units the
interval of their paired difference with the Wilcoxon signed-rank test's p-value.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

LEVEL = 0.95


def half_width(values, level: float = LEVEL) -> float:
    """Half the width of the Student-t interval of the mean of `values`, leaving out NaNs (as
    pandas' means do: a push too short to normalise by); NaN for fewer than 2."""
    values = np.asarray(values, dtype=np.float64)
    values = values[~np.isnan(values)]
    if len(values) < 2:
        return float("nan")
    return float(stats.t.ppf(0.5 + level / 2, len(values) - 1) * values.std(ddof=1) / np.sqrt(len(values)))


def paired_difference(a, b, level: float = LEVEL) -> dict[str, float]:
    """`a` − `b` on the same units: the mean difference, its interval and the Wilcoxon signed-rank
    test's two-sided p-value (1 when every difference is 0)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired values need one shape, got {a.shape} and {b.shape}")
    difference = a - b
    mean, half = float(difference.mean()), half_width(difference, level)
    p_value = float(stats.wilcoxon(difference).pvalue) if np.any(difference != 0) and len(a) >= 2 else 1.0
    return {"difference": mean, "low": mean - half, "high": mean + half, "p_value": p_value}
