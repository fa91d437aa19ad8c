"""The physical range of a config value, declared in its type: `Annotated[float, Range(gt=0)]`.

The config resolver (`pipeline.config`) checks every value a user gives against its field's
ranges, and every float given must be finite, so that a negative mass or a NaN friction is
refused naming its key instead of running a world that does nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated


@dataclass(frozen=True)
class Range:
    """Bounds of a number: `ge`/`gt` below, `le`/`lt` above (None: unbounded)."""

    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None

    def problem(self, value: float) -> str | None:
        """What is wrong with `value` (e.g. "must be > 0"), or None when it is in range."""
        for bound, broken, words in ((self.ge, lambda b: value < b, ">="), (self.gt, lambda b: value <= b, ">"),
                                     (self.le, lambda b: value > b, "<="), (self.lt, lambda b: value >= b, "<")):
            if bound is not None and broken(bound):
                return f"must be {words} {bound:g}, got {value!r}"
        return None


Positive = Annotated[float, Range(gt=0)]
NonNegative = Annotated[float, Range(ge=0)]
Fraction = Annotated[float, Range(ge=0, le=1)]
PositiveInt = Annotated[int, Range(ge=1)]
# A Coulomb friction coefficient: no pair of materials a robot handles has one above 10 (rubber on
# rubber is about 1–2), and far above it the solver's contacts stop meaning anything.
Friction = Annotated[float, Range(ge=0, le=10)]
NonNegativeInt = Annotated[int, Range(ge=0)]
