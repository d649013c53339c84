"""Sensitivity curves (residual against hang depth and load mass) and insensitivity widths."""

from __future__ import annotations

import math

import numpy as np

from ...engine.driven import DrivenStepper
from ..cycle.scenario import Scenario
from ..cycle.run_inputs import run_parameters
from .design import DESIGN_STEP
from .phase import phase_setup, residual_energy


# -- sensitivity curves --------------------------------------------------------------

HANG_RANGE = (0.7, 1.3)  # hang depth, factor of the nominal
MASS_RANGE = (0.5, 2.0)  # load mass, factor of the nominal
WIDTH_LEVEL = 0.05  # the insensitivity width: where the residual stays within this fraction of the cycloid's
# ... measured on the residual energy, and on the amplitude (energy ∝ amplitude²: 5 % of the amplitude is
# 0.25 % of the energy), the measure of the shaping literature
WIDTH_LEVELS = {"energy": WIDTH_LEVEL, "amplitude": WIDTH_LEVEL**2}


def sensitivity_grid(points: int) -> dict[str, np.ndarray]:
    """Factors of the nominal value: hang depth evenly over :data:`HANG_RANGE` (``points``, odd so that the
    nominal is on it), load mass geometrically over :data:`MASS_RANGE` (``points`` too)."""
    n = max(3, int(points) | 1)
    return {"hang_depth": np.linspace(*HANG_RANGE, n),
            "load_mass": np.geomspace(*MASS_RANGE, n) if n > 1 else np.ones(1)}


def sensitivity_curves(phase: str, profiles: dict, models, scenario: Scenario, points: int,
                       step: float = DESIGN_STEP, log=lambda text: None, done=lambda: None) -> list[dict]:
    """Residual energy of every profile on every model, against hang depth and load mass.

    One parameter at a time is scaled by a factor of the grid
    (:func:`sensitivity_grid`), the others nominal; the machine starts from
    the equilibrium of that parameter vector and each profile runs as
    designed (its design knows the nominal only).  Rows: ``profile, phase,
    model, parameter, factor, residual_energy_J, cycloid_J`` (the cycloid's
    at the same point) and ``ratio_to_cycloidal``.  The runs use RK4 step
    ``step`` (s) and one compiled call each (:func:`residual_energy`).  ``done()`` is called after each
    point (every profile run there: a progress bar's update).
    """
    out = []
    machine = scenario.machine
    for variant in models:
        module = machine.module(variant)
        stepper = DrivenStepper(module)
        nominal = dict(zip(module.PARAMETERS, run_parameters(module, scenario)))
        for parameter, factors in sensitivity_grid(points).items():
            for f in factors:
                setup = phase_setup(variant, phase, scenario, parameters={parameter: nominal[parameter] * f},
                                    step=step)
                res = {name: residual_energy(setup, prof, stepper) for name, prof in profiles.items()}
                for name, J in res.items():
                    out.append({"profile": name, "phase": phase, "model": variant, "parameter": parameter,
                                "factor": float(f), "residual_energy_J": J, "cycloid_J": res["cycloidal"],
                                "ratio_to_cycloidal": J / res["cycloidal"]})
                done()
        log(f"  sensitivity of {phase} on {variant}: {sum(len(v) for v in sensitivity_grid(points).values())} "
            f"points x {len(profiles)} profiles")
    return out


def insensitivity_width(factors: np.ndarray, ratios: np.ndarray, level: float = WIDTH_LEVEL) -> dict:
    """The interval of factors around 1 where ``ratio ≤ level``, by linear interpolation of ``log ratio``
    between grid points: ``{"low", "high", "width"}`` (factors; ``width = high − low``), ``low``/``high``
    at the grid's end where the curve stays below there (``censored``), all 0 where the nominal itself is
    above ``level``."""
    x, y = np.asarray(factors, float), np.log(np.maximum(np.asarray(ratios, float), 1e-300))
    i0 = int(np.argmin(np.abs(x - 1.0)))
    L = math.log(level)
    if not y[i0] <= L:
        return {"low": 1.0, "high": 1.0, "width": 0.0, "censored": False}

    def edge(direction):
        i = i0
        while 0 <= i + direction < x.size and y[i + direction] <= L:
            i += direction
        j = i + direction
        if not 0 <= j < x.size:
            return float(x[i]), True
        a = (L - y[i]) / (y[j] - y[i])
        return float(x[i] + a * (x[j] - x[i])), False

    lo, c1 = edge(-1)
    hi, c2 = edge(+1)
    return {"low": lo, "high": hi, "width": hi - lo, "censored": c1 or c2}


def insensitivity_widths(rows: list[dict], levels: dict = WIDTH_LEVELS) -> list[dict]:
    """:func:`insensitivity_width` of every (phase, profile, model, parameter) curve of ``rows`` at every
    level of ``levels`` ({measure: level of the energy ratio}): rows with ``measure`` and ``level``."""
    out = []
    keys = dict.fromkeys((r["phase"], r["profile"], r["model"], r["parameter"]) for r in rows)
    for ph, prof, model, par in keys:
        curve = sorted(((r["factor"], r["ratio_to_cycloidal"]) for r in rows
                        if (r["phase"], r["profile"], r["model"], r["parameter"]) == (ph, prof, model, par)))
        for measure, level in levels.items():
            w = insensitivity_width(np.array([c[0] for c in curve]), np.array([c[1] for c in curve]), level)
            out.append({"phase": ph, "profile": prof, "model": model, "parameter": par, "measure": measure,
                        "level": level, **w})
    return out
