"""How each drive moves inside its phase: a rest before and after the move, its own law and ramp.

A phase window ``[a, b]`` (the scenario's ``[cycle]``) is where the
indicators of that phase are taken; the drive of the phase moves inside it,
over ``[a + rest_before, b − rest_after)``, and holds still for the rests —
the operator's pause between two moves, which the load's energy in the
phase includes.  The scenario's ``[motion]`` section gives, per drive
(by its stroke key)::

    [motion]
    d2_cylinder1_m = { rest_before = 0.0, rest_after = 0.2, law = "ramped", ramp = 0.45 }

``law`` and ``ramp`` exist only for a drive whose model declares the
runtime parameters ``<drive>_law`` and ``<drive>_ramp`` (a drive without
them follows the scenario's shared ``cycle.law``).  ``ramp`` is the
fraction of the move spent accelerating (and again decelerating) under the
``ramped`` law, in (0, ½]; ½ is the cycloidal law.  Defaults come from the
generated code: the rests that its ``<drive>_t_start``/``_t_end`` defaults
leave inside the default phase windows, its laws and ramps.
"""

from __future__ import annotations

import math

from ...errors import UserError

KEYS = ("rest_before", "rest_after", "law", "ramp")


def _crane_parameters(machine) -> dict:
    return machine.module(machine.variants[0]).PARAMETERS


def own_law(machine, drive: str) -> bool:
    """Whether ``drive`` has its own law and ramp parameters (``<drive>_law``, ``<drive>_ramp``)."""
    p = _crane_parameters(machine)
    return f"{drive}_law" in p and f"{drive}_ramp" in p


def managed_parameters(machine) -> set[str]:
    """The runtime parameters that [motion] sets."""
    return {f"{d}_{k}" for d in machine.drives for k in ("law", "ramp") if own_law(machine, d)}


def default_motion(machine) -> dict:
    """The [motion] section the generated code's defaults describe, by stroke key."""
    p = _crane_parameters(machine)
    out = {}
    for key, drive in machine.strokes.items():
        a, b = machine.default_windows[machine.drives[drive]["phase"]]
        entry = {"rest_before": round(float(p[f"{drive}_t_start"][0]) - a, 9),
                 "rest_after": round(b - float(p[f"{drive}_t_end"][0]), 9)}
        if own_law(machine, drive):
            entry["law"] = machine.drive_laws[int(round(p[f"{drive}_law"][0]))]
            entry["ramp"] = float(p[f"{drive}_ramp"][0])
        out[key] = entry
    return out


def validate_motion(motion: dict, cycle: dict, where: str, machine, number) -> None:
    """Check every entry of ``motion`` in place: known keys, rests ≥ 0 leaving a move, law and ramp allowed.

    ``number(value, where, **bounds)`` is the scenario's number check.
    """
    for key, entry in motion.items():
        drive = machine.strokes[key]
        label = f"{where}: motion.{key}"
        if not isinstance(entry, dict):
            raise UserError(f"{label} must be an inline table such as "
                            f"{{ rest_before = 0.0, rest_after = 0.0 }}, got {entry!r}")
        allowed = KEYS if own_law(machine, drive) else KEYS[:2]
        for k in entry:
            if k not in allowed:
                why = (f" ({drive} has no law of its own: its model declares no {drive}_law and {drive}_ramp)"
                       if k in KEYS else "")
                raise UserError(f"{label}: unknown key {k!r}{why} (allowed: {', '.join(allowed)})")
        for k in ("rest_before", "rest_after"):
            entry[k] = number(entry[k], f"{label}.{k} (s)", positive=True)
        phase = machine.drives[drive]["phase"]
        a, b = cycle[phase]
        if not entry["rest_before"] + entry["rest_after"] < b - a:
            raise UserError(f"{label}: rests {entry['rest_before']:g} + {entry['rest_after']:g} s leave no move "
                            f"in the {phase} window [{a:g}, {b:g}] s (allowed: rests that add up to less "
                            f"than {b - a:g} s)")
        if "law" in entry:
            laws = machine.drive_laws
            if not isinstance(entry["law"], str) or entry["law"] not in laws:
                raise UserError(f"{label}.law = {entry['law']!r} is not a profile law (allowed: {', '.join(laws)})")
            r = number(entry["ramp"], f"{label}.ramp (-)")
            if not 0 < r <= 0.5 or not math.isfinite(r):
                raise UserError(f"{label}.ramp = {r:g}: the ramped law accelerates over a fraction of the move "
                                f"(allowed: 0 < ramp <= 0.5; 0.5 is the cycloidal law)")
            entry["ramp"] = r


def motion_overrides(motion: dict, windows: dict, machine) -> dict:
    """Runtime parameters of the drives' moves: ``<drive>_t_start``, ``_t_end`` (s), and law index and ramp."""
    out = {}
    for key, drive in machine.strokes.items():
        entry = motion[key]
        a, b = windows[machine.drives[drive]["phase"]]
        out[f"{drive}_t_start"] = a + entry["rest_before"]
        out[f"{drive}_t_end"] = b - entry["rest_after"]
        if "law" in entry:
            out[f"{drive}_law"] = float(machine.drive_laws.index(entry["law"]))
            out[f"{drive}_ramp"] = float(entry["ramp"])
    return out
