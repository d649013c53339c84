"""What the calibration may move: the cycle's timing, the drive strokes and the hang depth, with their ranges.

The paper states the masses, the link sections (Table 1), the initial load
position (0, 5.80, 0.75) m and the RK4 steps; those never move.  It does
not state — or states only through figures we do not have — the phase
timing, how each drive accelerates, how far each stroke moves the hook in
its machine, or how deep the load hangs below the hook.  Those are the
unknowns, one :class:`Unknown` each, with the range defended in
``docs/calibration.md``:

per driven phase (lifting, telescoping, lowering, rotation)
    ``<phase>_move_s``         duration of the drive's move (s)
    ``<phase>_rest_before_s``  rest inside the phase window before the move (s)
    ``<phase>_rest_after_s``   rest inside the phase window after it (s)
    ``<phase>_ramp``           fraction of the move spent accelerating, ramped law (½: cycloidal)
    ``<phase>_stroke_scale``   the drive's stroke as a multiple of the paper's (only for the
                               cylinders, which move the hook through a lever geometry we assume;
                               the column's rotation and the telescope keep the paper's strokes)
the free swing
    ``swinging_s``             length of the swinging window (s)
the suspension, where the machine declares ``hang_depth``
    ``hang_depth_m``           depth of the load's centre below the hook (m); the
                               column's mount follows, so the load starts where the paper puts it

The phase windows follow each other from t = 0 without gaps: every pause is
a rest inside a phase, where the paper's indicators see it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import UserError
from ..cycle.hang_depth import sling_reach

#: the paper's drive strokes (start, end) in each drive's display unit: what ``<phase>_stroke_scale`` multiplies
PAPER_STROKES = {"d1_column_deg": (90.0, 0.0), "d2_cylinder1_m": (0.38, 0.68),
                 "d3_cylinder2_m": (1.12, 0.42), "d4_telescope_m": (1.42, 0.92)}

#: move durations (s) per phase: about 0.4 to 2 times the spec's first-guess windows (2.1, 2.5, 3.9, 8.3 s)
MOVE_RANGES = {"lifting": (1.0, 5.0), "telescoping": (0.8, 6.0), "lowering": (1.5, 8.0), "rotation": (3.0, 14.0)}
REST_RANGE = (0.0, 2.0)
#: the ramped law's ramp fraction: 0.5 is cycloidal; 0.2 of the shortest moves (1.5-2.5 s) is a 0.3-0.5 s
#: ramp, about what a crane's proportional valves with their ramp settings and the oil column allow
#: (docs/calibration.md); below that a drive would start as if by a step
RAMP_RANGE = (0.2, 0.5)
STROKE_SCALE_RANGE = (0.85, 1.15)
#: drives that act on their coordinate directly (the column's rotation, the telescope): the paper's stroke is
#: the stroke, with no lever geometry of ours between, so it is not an unknown
DIRECT_STROKES = ("d1_column_deg", "d4_telescope_m")
SWING_RANGE = (1.0, 12.0)
HANG_DEPTH_RANGE = (1.2, 2.4)


@dataclass(frozen=True)
class Unknown:
    """One quantity the calibration may move, inside ``[low, high]`` (``unit``), and why that range."""

    name: str
    low: float
    high: float
    unit: str
    why: str

    def to_unit(self, value: float) -> float:
        return (value - self.low) / (self.high - self.low)

    def from_unit(self, u: float) -> float:
        return self.low + (self.high - self.low) * u


class Space:
    """The ordered unknowns of a machine's cycle, and how a point of them becomes a scenario.

    Parameters
    ----------
    machine : the :class:`~cranegen.study.cycle.machine.Machine` calibrated; its drives must have their
        own law and ramp parameters (``<drive>_law``, ``<drive>_ramp``), and its ``hang_depth`` parameter,
        where it has one, joins the unknowns
    parameters : the base scenario's parameter overrides (SI, by name): the box's sling length that follows
        a hang depth is the reach at the scenario's ``hang_offset`` and box sizes where it sets them, else
        at the model's
    """

    def __init__(self, machine, parameters: dict | None = None):
        from ..cycle.motion import own_law

        self.machine = machine
        self.overrides = dict(parameters or {})
        drives = {rec["phase"]: name for name, rec in machine.drives.items()}
        self.driven = tuple(p for p in machine.phase_names if p in drives)
        self.free = tuple(p for p in machine.phase_names if p not in drives)
        if len(self.free) != 1 or machine.phase_names[-1] != self.free[0]:
            raise UserError(f"calibrate: {machine.name} must end its cycle with one phase without a drive "
                            f"(the free swing); its phases are {', '.join(machine.phase_names)}")
        missing = [drives[p] for p in self.driven if not own_law(machine, drives[p])]
        if missing:
            raise UserError(f"calibrate: drives {', '.join(missing)} of {machine.name} have no law of their own "
                            f"(the model declares no <drive>_law and <drive>_ramp parameters); calibrate the "
                            f"calibrated paper crane, whose drives have them")
        self.drive_of = drives
        items: list[Unknown] = []
        for phase in self.driven:
            low, high = MOVE_RANGES.get(phase, (0.5, 15.0))
            items += [
                Unknown(f"{phase}_move_s", low, high, "s", "0.4-2 x the spec's first guess of the window"),
                Unknown(f"{phase}_rest_before_s", *REST_RANGE, "s", "an operator's pause between two moves"),
                Unknown(f"{phase}_rest_after_s", *REST_RANGE, "s", "an operator's pause between two moves"),
                Unknown(f"{phase}_ramp", *RAMP_RANGE, "-", "cycloidal (0.5) to a flow-limited move with short ramps"),
            ]
            if machine.drives[drives[phase]]["key"] not in DIRECT_STROKES:
                items.append(Unknown(f"{phase}_stroke_scale", *STROKE_SCALE_RANGE, "-",
                                     "the paper's stroke moves the hook through its own lever geometry, which we assume"))
        items.append(Unknown(f"{self.free[0]}_s", *SWING_RANGE, "s", "the observed free swing: a few periods"))
        self.hang = "hang_depth" in machine.parameter_table()
        if self.hang:
            items.append(Unknown("hang_depth_m", *HANG_DEPTH_RANGE, "m",
                                 "hook height above the load is set by the paper's Fig. 2, which we do not have"))
        self.unknowns: tuple[Unknown, ...] = tuple(items)
        self.names = tuple(u.name for u in items)

    def __len__(self) -> int:
        return len(self.unknowns)

    # -- points ----------------------------------------------------------------------------------------
    def from_unit(self, u) -> dict:
        """The point of the unit cube ``u`` (in the unknowns' order) as values by name, rounded to 1 µs / 1e-6."""
        return {k.name: round(k.from_unit(float(x)), 6) for k, x in zip(self.unknowns, u)}

    def to_unit(self, values: dict) -> np.ndarray:
        return np.array([k.to_unit(values[k.name]) for k in self.unknowns])

    def clip(self, values: dict) -> dict:
        return {k.name: min(max(values[k.name], k.low), k.high) for k in self.unknowns}

    def phase_of(self, name: str) -> int:
        """1-based phase number an unknown belongs to (0 for the hang depth, which acts on every phase)."""
        for k, phase in enumerate(self.machine.phase_names, 1):
            if name.startswith(phase + "_"):
                return k
        return 0

    def changes(self, values: dict) -> dict:
        """The scenario changes (TOML layout, for ``Scenario.with_changes``) that ``values`` describe."""
        m = self.machine
        cycle, motion, strokes, t = {}, {}, {}, 0.0
        for phase in self.driven:
            key = m.drives[self.drive_of[phase]]["key"]
            before, move, after = (values[f"{phase}_{k}"] for k in ("rest_before_s", "move_s", "rest_after_s"))
            cycle[phase] = [round(t, 6), round(t + before + move + after, 6)]
            t = cycle[phase][1]
            motion[key] = {"rest_before": before, "rest_after": after, "law": "ramped",
                           "ramp": values[f"{phase}_ramp"]}
            s0, s1 = PAPER_STROKES[key]
            strokes[key] = [s0, round(s0 + values.get(f"{phase}_stroke_scale", 1.0) * (s1 - s0), 9)]
        free = self.free[0]
        cycle[free] = [round(t, 6), round(t + values[f"{free}_s"], 6)]
        out = {"cycle": cycle, "motion": motion, "strokes": strokes}
        if self.hang:
            # the box's slings reach its top corners from the hook (its sizes as the scenario has them)
            D = values["hang_depth_m"]
            out["parameters"] = {"hang_depth": D, **self._sling(D)}
        return out

    def _sling(self, depth: float) -> dict:
        table = self.machine.parameter_table()
        if "sling_length" not in table:
            return {}
        p = self.machine.module(table["sling_length"][1][0]).PARAMETERS
        value = lambda name: float(self.overrides.get(name, p[name][0]) if name in p else 0.0)  # noqa: E731
        a, b, c = (value(f"box_size_{k}") for k in "xyz")
        return {"sling_length": round(sling_reach(depth, a, b, c, value("hang_offset")), 12)}

    def values_of(self, scenario) -> dict:
        """The unknowns a scenario of this machine realises (the inverse of :meth:`changes`)."""
        d = scenario.data
        out = {}
        for phase in self.driven:
            key = self.machine.drives[self.drive_of[phase]]["key"]
            a, b = d["cycle"][phase]
            mo = d["motion"][key]
            out[f"{phase}_move_s"] = round(b - a - mo["rest_before"] - mo["rest_after"], 6)
            out[f"{phase}_rest_before_s"] = mo["rest_before"]
            out[f"{phase}_rest_after_s"] = mo["rest_after"]
            out[f"{phase}_ramp"] = mo.get("ramp", 0.5)
            s0, s1 = PAPER_STROKES[key]
            out[f"{phase}_stroke_scale"] = round((d["strokes"][key][1] - s0) / (s1 - s0), 9)
        a, b = d["cycle"][self.free[0]]
        out[f"{self.free[0]}_s"] = round(b - a, 6)
        if self.hang:
            out["hang_depth_m"] = float(d["parameters"].get("hang_depth", self._default_hang()))
        return {k.name: out[k.name] for k in self.unknowns}

    def _default_hang(self) -> float:
        return float(self.machine.module(self.machine.variants[0]).PARAMETERS["hang_depth"][0])
