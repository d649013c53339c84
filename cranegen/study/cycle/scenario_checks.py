"""The checks of a scenario's fields: each section's types, units and ranges (:func:`.scenario.validate`).

Every check names the field's location (the file and the key) and what is
allowed in the :class:`~cranegen.errors.UserError` it raises; unknown names
get the closest valid one.  The checks read the machine a scenario is for
(:class:`~cranegen.study.cycle.machine.Machine`: its phases, drives, laws,
parameters and coordinates); :mod:`.scenario` composes them.
"""

from __future__ import annotations

import math

from ...errors import UserError, did_you_mean
from .machine import Machine
from .motion import managed_parameters

# A sanity bound on the load mass, relative to the model: a scenario's mass may be up to this many
# times the largest default load mass of the machine's variants (1000 kg -> 100 t for the paper's
# crane).  It catches a slip of units (g for kg is a factor 1000) without a limit the model does not imply.
MASS_BOUND_FACTOR = 100.0


def max_load_kg(machine: Machine) -> float:
    """The largest load mass a scenario may set (kg): :data:`MASS_BOUND_FACTOR` x the largest default."""
    return MASS_BOUND_FACTOR * max(machine.load_mass(v) for v in machine.variants)


def suggest(name: str, allowed) -> str:
    # a scenario's names are short (section and key names): a looser match than elsewhere still helps
    return did_you_mean(name, allowed, cutoff=0.5)


def number(value, where: str, low=None, high=None, positive=False, allow_zero=True) -> float:
    """``value`` as a finite float, or a UserError that names ``where`` and what is allowed.

    ``positive`` asks for ``>= 0`` (``> 0`` without ``allow_zero``); ``low`` and
    ``high`` bound it inclusively.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise UserError(f"{where}: expected a number, got {type(value).__name__} {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise UserError(f"{where}: {value!r} is not a finite number (allowed: finite numbers"
                        f"{' > 0' if positive and not allow_zero else ' >= 0' if positive else ''})")
    if positive and (v < 0 or (v == 0 and not allow_zero)):
        raise UserError(f"{where}: must be {'> 0' if not allow_zero else '>= 0'}, got {v:g}")
    if (low is not None and v < low) or (high is not None and v > high):
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        raise UserError(f"{where}: {v:g} is outside the allowed range [{lo}, {hi}]")
    return v


def pair(value, where: str) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise UserError(f"{where}: expected a pair [start, end], got {value!r}")
    return [number(value[0], f"{where}[0]"), number(value[1], f"{where}[1]")]


def managed_names(machine: Machine) -> set[str]:
    """Parameters a scenario sets through its own sections, not [parameters]."""
    return ({"load_mass", "drive_law"} | {f"{d}_{s}" for d in machine.drives for s in ("start", "end", "t_start", "t_end")}
            | managed_parameters(machine))


def parameter_lower_bound(name: str, unit: str) -> tuple[str, str] | None:
    """The sign rule of a runtime parameter: ``(">" or ">=", why)``, or None for any sign.

    Positions (unit m: centres of mass) may be negative; lengths, masses,
    gravity and rope stiffness must be positive because the statics and the
    rope law divide by them or need them to hold the load; every other
    physical constant (inertia, stiffness, damping, gains) must not be negative.
    """
    if name == "gravity":
        return ">", "the statics are scaled by the weight"
    if name.endswith("_mass"):
        return ">", "every body has mass"
    if name.endswith(("_length", "_radius", "_depth")) or name.startswith("box_size_"):
        return ">", "it is a length"
    if name.endswith("_EA"):
        return ">", "a rope with no axial stiffness cannot hold the load"
    if unit in ("m", "-"):
        return None
    return ">=", "a negative inertia, stiffness, damping or gain is unphysical"


def check_step(h: float, label: str, cycle: dict, rec: float, phase_names) -> float:
    """Check an RK4 step ``h`` against the phases and the recording interval ``rec``.

    The step must be shorter than every phase (a phase must contain whole
    steps to be resolved at all) and divide ``rec`` exactly, because the
    compiled loop records after a whole number of steps.
    """
    shortest = min(phase_names, key=lambda n: cycle[n][1] - cycle[n][0])
    length = cycle[shortest][1] - cycle[shortest][0]
    if h > length:
        raise UserError(f"{label} = {h:g} s is longer than the shortest phase, {shortest} ({length:g} s); "
                        f"allowed: a step that divides the recording interval {rec:g} s, e.g. {rec:g}, "
                        f"{rec / 2:g}, {rec / 10:g}")
    ratio = rec / h
    if h > rec * (1 + 1e-12) or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise UserError(f"{label} = {h:g} s must divide the recording interval {rec:g} s into a whole number of "
                        f"steps (allowed e.g. {rec:g}, {rec / 2:g}, {rec / 4:g}, {rec / 10:g})")
    return h


def checked_step(value, label: str, cycle: dict, rec: float, phase_names) -> float:
    """``value`` as an RK4 step (s): a finite number > 0 (:func:`number`), then :func:`check_step`."""
    return check_step(number(value, f"{label} (s)", positive=True, allow_zero=False), label, cycle, rec, phase_names)


def check_sections(data: dict, where: str, default: dict) -> None:
    """Reject anything that is not a known section holding known keys, with the closest valid name."""
    for section, table in data.items():
        if section in OPTIONAL:
            continue  # optional, checked by validate_drive_limits, validate_initial and validate_wind
        if section not in default:
            # a key written above every [section] header lands at the top level
            home = [s for s, keys in default.items() if isinstance(keys, dict) and section in keys]
            if home and not isinstance(table, dict):
                raise UserError(f"{where}: {section!r} must be inside its section: write it under [{home[0]}]")
            raise UserError(f"{where}: unknown section [{section}]{suggest(section, [*default, *OPTIONAL])} "
                            f"(allowed: {', '.join(f'[{s}]' for s in [*default, *OPTIONAL])})")
        if not isinstance(table, dict):
            raise UserError(f"{where}: [{section}] must be a table of key = value lines, got {table!r}")
        if section == "parameters":
            continue  # checked by name against the generated parameters, below
        for key in table:
            if key not in default[section]:
                raise UserError(f"{where}: unknown key {section}.{key}{suggest(key, default[section])} "
                                f"(allowed in [{section}]: {', '.join(default[section])})")


def validate_load(load: dict, where: str, machine: Machine) -> None:
    load["mass_kg"] = number(load["mass_kg"], f"{where}: load.mass_kg (kg)", positive=True, allow_zero=False)
    bound = max_load_kg(machine)
    if load["mass_kg"] > bound:
        raise UserError(f"{where}: load.mass_kg = {load['mass_kg']:g} kg is beyond this crane "
                        f"(allowed: (0, {bound:g}] kg, {MASS_BOUND_FACTOR:g} x its largest default load mass)")


def validate_cycle(cycle: dict, where: str, machine: Machine) -> None:
    """The profile law, and the phase windows: each [start, end] with 0 <= start < end, in order, no overlap."""
    laws = machine.drive_laws
    if not isinstance(cycle["law"], str) or cycle["law"] not in laws:
        raise UserError(f"{where}: cycle.law = {cycle['law']!r} is not a profile law"
                        f"{suggest(str(cycle['law']), laws)} (allowed: {', '.join(laws)})")
    prev = None
    for name in machine.phase_names:
        a, b = pair(cycle[name], f"{where}: cycle.{name} (s)")
        if a < 0:
            raise UserError(f"{where}: cycle.{name} starts at {a:g} s (allowed: phases start at t >= 0)")
        if not b > a:
            raise UserError(f"{where}: cycle.{name} = [{a:g}, {b:g}] s: the end must be after the start")
        if prev is not None:
            p_name, p_a, p_b = prev
            order = ", ".join(machine.phase_names)
            if a < p_a:
                raise UserError(f"{where}: cycle.{name} = [{a:g}, {b:g}] s starts before cycle.{p_name} = "
                                f"[{p_a:g}, {p_b:g}] s; the phases run in the order {order}")
            if a < p_b - 1e-12:
                raise UserError(f"{where}: cycle.{name} = [{a:g}, {b:g}] s overlaps cycle.{p_name} = "
                                f"[{p_a:g}, {p_b:g}] s; a phase may start at the earliest when the previous "
                                f"one ends ({p_b:g} s)")
        prev = (name, a, b)
        cycle[name] = [a, b]


def validate_strokes(strokes: dict, where: str, machine: Machine) -> None:
    """Each drive's [start, end] in its display unit, inside the drive's limits where it has any."""
    for key, drive in machine.strokes.items():
        rec = machine.drives[drive]
        coord, unit = rec["coordinate"], rec["display_unit"]
        a, b = pair(strokes[key], f"{where}: strokes.{key} ({unit})")
        if rec["limits"] is not None:
            lo, hi = (x / rec["display_factor"] for x in rec["limits"])
            for v, which in ((a, "start"), (b, "end")):
                if not lo <= v <= hi:
                    raise UserError(f"{where}: strokes.{key} {which} {v:g} {unit} is beyond the stroke of {coord} "
                                    f"(allowed: [{lo:g}, {hi:g}] {unit})")
        strokes[key] = [a, b]


def validate_drive_limits(limits, where: str, machine: Machine) -> None:
    """``[drive_limits]``: stroke key -> [max |velocity|, max |acceleration|] in its display unit per s, per s²."""
    if not isinstance(limits, dict):
        raise UserError(f"{where}: [drive_limits] must be a table of key = [velocity, acceleration] lines")
    strokes = machine.strokes
    for key, value in limits.items():
        if key not in strokes:
            raise UserError(f"{where}: unknown key drive_limits.{key}{suggest(key, strokes)} "
                            f"(allowed in [drive_limits]: {', '.join(strokes)})")
        unit = machine.drives[strokes[key]]["display_unit"]
        v, a = pair(value, f"{where}: drive_limits.{key} ([{unit}/s, {unit}/s^2])")
        if not (v > 0 and a > 0):
            raise UserError(f"{where}: drive_limits.{key} = [{v:g}, {a:g}]: both limits must be > 0 "
                            f"({unit}/s and {unit}/s^2)")
        limits[key] = [v, a]


# sections a scenario may add to the default's
OPTIONAL = ("drive_limits", "initial", "wind")


def validate_initial(initial, where: str, machine: Machine) -> None:
    """``[initial]``: coordinate -> { offset, velocity } (SI), coordinates of some variant that no drive moves.

    Whether a closed loop involves the coordinate is known only to the
    generated code: the run checks it (:func:`cranegen.engine.initial.initial_state`).
    """
    if not isinstance(initial, dict):
        raise UserError(f"{where}: [initial] must be a table of coordinate = {{ offset = ..., velocity = ... }} lines")
    coords = machine.coordinate_table()
    driven = {rec["coordinate"]: name for name, rec in machine.drives.items()}
    for name, entry in initial.items():
        label = f"{where}: initial.{name}"
        if name not in coords:
            raise UserError(f"{label}: unknown coordinate {name!r}{suggest(name, coords)} "
                            f"(allowed: the coordinates of the variants, `cranegen describe <variant>` lists them)")
        if name in driven:
            raise UserError(f"{label}: coordinate {name!r} is prescribed by drive {driven[name]} (allowed: "
                            f"coordinates no drive moves; change its stroke in [strokes] instead)")
        unit = coords[name][0]
        if not isinstance(entry, dict) or not entry:
            raise UserError(f"{label}: expected a table {{ offset = ..., velocity = ... }} ({unit}, {unit}/s), "
                            f"got {entry!r}")
        for key in entry:
            if key not in ("offset", "velocity"):
                raise UserError(f"{label}.{key}: unknown key{suggest(key, ('offset', 'velocity'))} "
                                f"(allowed: offset ({unit}), velocity ({unit}/s))")
        initial[name] = {"offset": number(entry.get("offset", 0.0), f"{label}.offset ({unit})"),
                         "velocity": number(entry.get("velocity", 0.0), f"{label}.velocity ({unit}/s)")}


def validate_integration(integ: dict, cycle: dict, where: str, machine: Machine) -> None:
    rec = number(integ["record_interval_s"], f"{where}: integration.record_interval_s (s)", positive=True,
                  allow_zero=False)
    for v in machine.variants:
        key = f"step_{v}_s"
        h = number(integ[key], f"{where}: integration.{key} (s)", positive=True, allow_zero=False)
        integ[key] = check_step(h, f"{where}: integration.{key}", cycle, rec, machine.phase_names)
    integ["record_interval_s"] = rec
    integ["max_constraint_residual"] = number(integ["max_constraint_residual"],
                                               f"{where}: integration.max_constraint_residual (m or rad)",
                                               positive=True, allow_zero=False)


def validate_parameters(parameters: dict, where: str, machine: Machine) -> None:
    """Known runtime parameters only, not those the sections manage, finite, with the sign their unit allows."""
    table = machine.parameter_table()
    managed = managed_names(machine)
    for name, value in parameters.items():
        if name not in table:
            raise UserError(f"{where}: unknown parameter {name!r}{suggest(name, table)} "
                            f"(`cranegen describe <variant> --json` lists them)")
        if name in managed:
            raise UserError(f"{where}: parameter {name!r} is set by the scenario's own sections "
                            f"([load], [cycle], [strokes]); set it there")
        unit = table[name][0]
        rule = parameter_lower_bound(name, unit)
        allowed = f"finite numbers {rule[0]} 0; {rule[1]}" if rule else "finite numbers"
        label = f"{where}: parameters.{name} ({unit})"
        if isinstance(value, (int, float)) and not isinstance(value, bool) and not math.isfinite(value):
            raise UserError(f"{label}: {value!r} is not a finite number (allowed: {allowed})")
        v = number(value, label)
        if rule and (v <= 0 if rule[0] == ">" else v < 0):
            raise UserError(f"{where}: parameters.{name} = {v:g} {unit} (allowed: {allowed})")
        parameters[name] = v
