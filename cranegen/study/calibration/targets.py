"""The paper's reference numbers: the lumped-mass rows of its Tables 2–4, the calibration's targets.

Urbaś, Augustynek and Stadnicki (Materials 2022, 15, 8156) tabulate the load's
kinetic-energy indicators per phase for the lumped-mass model at 1000 and
2000 kg — ``E_max`` (Table 2), the integral mean ``E_mean`` (Table 3) and the
mean absolute deviation from it ``E_dev`` (Table 4): 30 numbers, shipped as
``paper-lumped.csv`` (kJ, as printed).  They describe the reference model
only, so they are what the cycle's unknowns may be fitted to; the sphere and
box rows of the same tables are the study's predictions and are not here.

A *subset* of the targets is chosen by filters (:func:`select`): every
filter names an indicator (``E_max``), a mass (``1000``) or a phase
(``p3`` or a phase name); a target is kept when it matches some filter of
each kind given.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

from ...errors import UserError, did_you_mean

CSV = Path(__file__).resolve().parent / "paper-lumped.csv"
INDICATORS = ("E_max", "E_mean", "E_dev")
#: the paper's two load masses (kg): its tables' cases, and every study's default; defined here only
MASSES = (1000.0, 2000.0)


@dataclass(frozen=True)
class Target:
    """One number of the paper: ``indicator`` of phase ``phase`` (1-based) at ``mass`` kg, ``value`` in J."""

    indicator: str
    mass: float
    phase: int
    value: float

    @property
    def key(self) -> str:
        """``E_mean_p3_1000kg``: how tables and files name the target."""
        return f"{self.indicator}_p{self.phase}_{self.mass:g}kg"


def all_targets() -> tuple[Target, ...]:
    """The 30 numbers, in the order indicator, mass, phase (values in J)."""
    with CSV.open(newline="") as fh:
        rows = [Target(r["indicator"], float(r["mass_kg"]), int(r["phase"]), float(r["value_kJ"]) * 1e3)
                for r in csv.DictReader(fh)]
    order = {name: k for k, name in enumerate(INDICATORS)}
    return tuple(sorted(rows, key=lambda t: (order[t.indicator], t.mass, t.phase)))


def select(filters: str | None, phase_names: tuple[str, ...]) -> tuple[Target, ...]:
    """The targets that ``filters`` keep (None or ``"all"``: all 30).

    ``filters`` is a comma-separated list such as ``"E_max,1000"`` (the
    1000 kg maxima) or ``"E_mean,E_dev,p2,telescoping"``.  Raises a
    UserError naming a filter that is none of the allowed ones, or filters
    that keep nothing.
    """
    targets = all_targets()
    if filters is None or filters.strip() == "all":
        return targets
    kinds: dict[str, set] = {"indicator": set(), "mass": set(), "phase": set()}
    allowed = [*INDICATORS, *(f"{m:g}" for m in MASSES), *(f"p{k}" for k in range(1, 6)), *phase_names]
    for raw in filters.split(","):
        f = raw.strip()
        if f in INDICATORS:
            kinds["indicator"].add(f)
        elif f in {f"{m:g}" for m in MASSES}:
            kinds["mass"].add(float(f))
        elif f in {f"p{k}" for k in range(1, 6)}:
            kinds["phase"].add(int(f[1:]))
        elif f in phase_names:
            kinds["phase"].add(phase_names.index(f) + 1)
        else:
            raise UserError(f"--targets: {f!r} is not a target filter{did_you_mean(f, allowed, 0.5)} "
                            f"(allowed: {', '.join(allowed)}, comma-separated, or 'all')")
    kept = tuple(t for t in targets
                 if (not kinds["indicator"] or t.indicator in kinds["indicator"])
                 and (not kinds["mass"] or t.mass in kinds["mass"])
                 and (not kinds["phase"] or t.phase in kinds["phase"]))
    if not kept:
        raise UserError(f"--targets {filters!r} keeps none of the paper's 30 numbers")
    return kept
