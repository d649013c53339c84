"""What the paper's Discussion states about the rigid loads, and how a table of δ meets it.

Each statement is a deviation of eq. (7), ``δ = (X_variant − X_lumped)/X_variant · 100 %``, of one
indicator in one phase, as the paper's Discussion words it (its Tables 2–4 hold the same numbers); one
more says that the load mass does not change the deviations.  Met: the sign agrees and the value is
within :data:`WITHIN` points (the goal: :data:`GOAL`).  The mass statement is met when δ at 1000 and
2000 kg differ by at most :data:`MASS_POINTS` points in every cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: points (of %) within which a stated deviation counts as reproduced; the goal
WITHIN, GOAL = 5.0, 2.0
#: largest difference of δ between the two load masses, in every cell, for "the mass does not matter"
MASS_POINTS = 1.5


@dataclass(frozen=True)
class Statement:
    """``variant``'s ``indicator`` (E_max, E_mean, E_dev) in ``phase`` deviates by ``paper`` % (eq. (7))."""

    variant: str
    indicator: str
    phase: str
    paper: float
    words: str

    @property
    def key(self) -> str:
        return f"{self.variant} {self.indicator} {self.phase}"


STATEMENTS: tuple[Statement, ...] = (
    Statement("box", "E_max", "lowering", 23.0, "box, E_max, lowering: +23.0 %"),
    Statement("box", "E_mean", "telescoping", 24.3, "box, Ē, telescoping: +24.3 %"),
    Statement("box", "E_dev", "lowering", 18.9, "box, Ê, lowering: +18.9 %"),
    Statement("sphere", "E_max", "rotation", -10.0, "sphere, E_max, rotation: lower by 10 %"),
    Statement("sphere", "E_max", "swinging", 22.3, "sphere, E_max, swinging: +22.3 %"),
    Statement("sphere", "E_mean", "swinging", 22.5, "sphere, Ē, swinging: +22.5 %"),
    Statement("sphere", "E_dev", "swinging", 23.0, "sphere, Ê, swinging: +23 %"),
)
MASS_STATEMENT = "the mass of the load does not affect the percentage deviations"


def score(statement: Statement, delta: float) -> dict:
    """How ``delta`` (%) meets ``statement``: same sign, distance in points, within 5 (and 2) points."""
    if not math.isfinite(delta):
        return {"delta": delta, "sign": False, "points": math.nan, "within": False, "goal": False}
    points = abs(delta - statement.paper)
    sign = math.copysign(1.0, delta) == math.copysign(1.0, statement.paper)
    return {"delta": delta, "sign": sign, "points": points, "within": sign and points <= WITHIN,
            "goal": sign and points <= GOAL}


def mass_spread(deltas: dict, masses) -> tuple[float, tuple]:
    """The largest ``|δ(m1) − δ(m2)|`` (points) over the cells of ``deltas`` ``{(variant, indicator, phase,
    mass): δ}``, and the cell ``(variant, indicator, phase)`` where it is."""
    worst, where = 0.0, ()
    m1, m2 = masses
    for (variant, indicator, phase, mass), d in deltas.items():
        if mass != m1:
            continue
        other = deltas.get((variant, indicator, phase, m2), math.nan)
        spread = abs(d - other)
        if math.isfinite(spread) and spread > worst:
            worst, where = spread, (variant, indicator, phase)
    return worst, where
