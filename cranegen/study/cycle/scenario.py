"""The work cycle and run settings as data: the default scenario and TOML files.

A scenario holds the five phase windows, the drive strokes, the profile law,
the integration settings, the load mass and any override of a generated
runtime parameter.  Every field is validated (type, unit, range: the checks
of each section are :mod:`.scenario_checks`); unknown keys are rejected with
the closest valid name.  A scenario file need only
name what it changes — everything else keeps its default::

    [load]
    mass_kg = 2000.0

    [cycle]
    law = "cycloidal"
    lifting = [0.0, 2.1]          # phase window [start, end] in s
    ...

    [strokes]
    d2_cylinder1_m = [0.38, 0.68]  # [start, end] of each drive

    [integration]
    step_box_s = 1e-4

    [parameters]
    outrigger_kz = 3.0e6           # any runtime parameter, SI units

    [initial]                      # optional: a start other than rest, applied after the statics
    load_x = { offset = 0.087, velocity = 0.0 }   # SI: m and m/s (rad and rad/s for a rotation)

``cranegen scenario --print-default`` writes the full default to start from.

A scenario is made for one machine (:class:`~cranegen.study.cycle.machine.Machine`:
its phases, drives, laws and parameters) and holds it; every function here
takes that machine explicitly (the command line passes the built-in crane's
where it means it).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

from ...errors import UserError
from ...files import read_toml
from .machine import Machine
from .motion import default_motion, motion_overrides, validate_motion
from .scenario_checks import (check_sections, checked_step, number, suggest, validate_cycle, validate_drive_limits,
                              validate_initial, validate_integration, validate_load, validate_parameters,
                              validate_strokes)
from .wind import check_variant_has_wind, gust_schedule, resolve_gusts, validate_wind, wind_overrides

@dataclass(frozen=True)
class RunSettings:
    """What one run of a variant takes from its scenario, read at once (:meth:`Scenario.run_settings`; SI)."""

    step: float  # RK4 step h (s)
    record_interval: float  # spacing of the recorded samples (s)
    t_end: float  # end of the last phase (s)
    max_residual: float  # the constraint residual that stops a run as diverged (m or rad)
    overrides: dict  # runtime parameters the scenario sets, by name (every variant's: the caller keeps its own)
    initial: dict  # {coordinate of the variant: (offset, velocity)} applied to the equilibrium
    wind_pieces: list | None  # a gust series' pieces (first recording interval, wind parameters); None: steady


def _default_dict(machine: Machine) -> dict:
    # the phase windows are the calibrated ones the generated code declares (docs/calibration.md)
    return {
        "load": {"mass_kg": machine.default_load_mass},
        "cycle": {"law": machine.default_law, **{k: list(v) for k, v in machine.default_windows.items()}},
        "strokes": {rec["key"]: [rec["display_start"], rec["display_end"]] for rec in machine.drives.values()},
        "motion": default_motion(machine),
        "integration": {**{f"step_{v}_s": machine.default_step(v) for v in machine.variants},
                        "record_interval_s": 1e-3, "max_constraint_residual": 1e-6},
        "parameters": {},
    }


@dataclass
class Scenario:
    """A validated scenario (SI units inside) for ``machine``: made by :func:`validate`,
    :func:`default_scenario` or :func:`load_scenario`."""

    data: dict
    source: str
    machine: Machine = field(repr=False)
    #: True once a file, --mass or a change has set [load] mass_kg; until then every variant
    #: runs at its own load_mass default (a package's loads may differ in mass)
    mass_given: bool = False

    # -- views ----------------------------------------------------------------
    @property
    def mass(self) -> float:
        """The scenario's load mass (kg): the one set, or the first variant's default."""
        return float(self.data["load"]["mass_kg"])

    def mass_of(self, variant: str | None) -> float:
        """The load mass ``variant`` runs at (kg): the scenario's if it sets one, else the variant's own."""
        if self.mass_given or variant is None or variant not in self.machine.variants:
            return self.mass
        return self._mass_for(self.machine.module(variant))

    def _mass_for(self, module) -> float:
        """The load mass the generated ``module`` runs at (kg): the scenario's if set, else its own default."""
        return self.mass if self.mass_given else float(module.PARAMETERS["load_mass"][0])

    @property
    def windows(self) -> list[tuple[str, float, float]]:
        return [(name, float(self.data["cycle"][name][0]), float(self.data["cycle"][name][1]))
                for name in self.machine.phase_names]

    @property
    def t_end(self) -> float:
        return self.windows[-1][2]

    @property
    def record_interval(self) -> float:
        return float(self.data["integration"]["record_interval_s"])

    @property
    def max_residual(self) -> float:
        return float(self.data["integration"]["max_constraint_residual"])

    def step(self, variant: str) -> float:
        return float(self.data["integration"][f"step_{variant}_s"])

    def checked_step(self, step: float, where: str = "--step") -> float:
        """``step`` (s) checked like the scenario's own steps: finite, > 0, shorter than every
        phase, dividing the recording interval; a UserError names ``where`` otherwise."""
        return checked_step(step, where, self.data["cycle"], self.record_interval, self.machine.phase_names)

    def initial_for(self, variant: str) -> dict:
        """``[initial]`` of the coordinates ``variant`` has: {coordinate: (offset, velocity)} (SI)."""
        return self._initial_among(self.machine.module(variant).COORDINATES)

    def _initial_among(self, coordinates) -> dict:
        """``[initial]`` of those of ``coordinates`` it names: {coordinate: (offset, velocity)} (SI)."""
        have = set(coordinates)
        return {c: (v["offset"], v["velocity"]) for c, v in self.data.get("initial", {}).items() if c in have}

    def check_parameters_for(self, variant: str) -> None:
        """Raise a UserError if [parameters] or [initial] names a parameter or coordinate ``variant`` does not have.

        A report or a calibration applies one scenario to every variant, so
        validation accepts the parameters (and coordinates) of any variant; a
        run of one variant must not silently ignore one meant for it.
        """
        coords = self.machine.coordinate_table()
        for name in self.data.get("initial", {}):
            owners = coords.get(name, (None, ()))[1]
            if variant not in owners:
                raise UserError(f"{self.source}: initial.{name}: coordinate {name!r} belongs to the "
                                f"{' and '.join(owners) or 'no'} variant{'s' if len(owners) > 1 else ''}, "
                                f"not to {variant!r}")
        table = self.machine.parameter_table()
        if "wind" in self.data:
            check_variant_has_wind([n for n, (_u, owners) in table.items() if variant in owners], variant,
                                   self.source)
        for name in self.data["parameters"]:
            owners = table.get(name, (None, ()))[1]
            if not owners:  # a Scenario built from unvalidated data
                raise UserError(f"{self.source}: unknown parameter {name!r}{suggest(name, table)}")
            if variant not in owners:
                raise UserError(f"{self.source}: parameter {name!r} belongs to the {' and '.join(owners)} "
                                f"variant{'s' if len(owners) > 1 else ''}, not to {variant!r}")

    def run_settings(self, module, step: float | None = None) -> RunSettings:
        """Everything a run of ``module`` (a generated module of this scenario's machine) takes from the
        scenario, in one call: the step (``step`` checked as :meth:`checked_step` checks it, else the
        scenario's for the variant), the recording and stop settings, the parameter overrides at the
        variant's load mass (:meth:`mass_of`), the ``[initial]`` of the variant's coordinates
        (:meth:`initial_for`) and the gust series' pieces (:meth:`wind_pieces`)."""
        variant = module.VARIANT
        h = self.checked_step(step, "step") if step is not None else self.step(variant)
        return RunSettings(step=h, record_interval=self.record_interval, t_end=self.t_end,
                           max_residual=self.max_residual, overrides=self._overrides(self._mass_for(module)),
                           initial=self._initial_among(module.COORDINATES), wind_pieces=self.wind_pieces())

    def parameter_overrides(self, variant: str | None = None) -> dict:
        """Runtime parameters this scenario sets for ``variant``, by name (SI)."""
        return self._overrides(self.mass_of(variant))

    def _overrides(self, mass: float) -> dict:
        """Runtime parameters this scenario sets at load mass ``mass`` (kg), by name (SI)."""
        m = self.machine
        out = {"load_mass": mass, "drive_law": float(m.drive_laws.index(self.data["cycle"]["law"]))}
        win = {name: (a, b) for name, a, b in self.windows}
        for key, drive in m.strokes.items():
            rec = m.drives[drive]
            a, b = self.data["strokes"][key]
            out[f"{drive}_start"] = a * rec["display_factor"]
            out[f"{drive}_end"] = b * rec["display_factor"]
            t0, t1 = win[rec["phase"]]
            out[f"{drive}_t_start"] = t0
            out[f"{drive}_t_end"] = t1
        out.update(motion_overrides(self.data["motion"], win, m))
        out.update({k: float(v) for k, v in self.data["parameters"].items()})
        if "wind" in self.data:
            out.update(wind_overrides(self.data["wind"], self.record_interval, self.t_end))
        return out

    def wind_pieces(self) -> list[tuple[int, dict]] | None:
        """A gust series' pieces ``(first recording interval, wind parameters)`` (SI); None for a steady wind.

        The first piece's parameters are :meth:`parameter_overrides`'s; the
        runtime sets each later one from its recording interval on.
        """
        wind = self.data.get("wind") or {}
        return gust_schedule(wind, self.record_interval, self.t_end) if "gusts" in wind else None

    def drive_limits(self, drive: str) -> tuple[float, float] | None:
        """``[drive_limits]`` of ``drive`` in SI (max |ṙ|, max |r̈|), or None where the scenario sets none."""
        rec = self.machine.drives[drive]
        value = self.data.get("drive_limits", {}).get(rec["key"])
        return None if value is None else (value[0] * rec["display_factor"], value[1] * rec["display_factor"])

    def with_changes(self, changes: dict, where: str = "command line") -> "Scenario":
        """A new scenario with ``changes`` (same layout as the TOML) merged and validated."""
        data = copy.deepcopy(self.data)
        _merge(data, changes, where)
        given = self.mass_given or "mass_kg" in (changes.get("load") or {})
        return validate(data, where if self.source == "built-in default" else f"{self.source} + {where}",
                        self.machine, mass_given=given)

    def to_toml(self) -> str:
        return to_toml(self.data, self.machine, mass_given=self.mass_given)


def _merge(base: dict, changes: dict, where: str, path: str = "") -> None:
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict) and key != "parameters":
            _merge(base[key], value, where, f"{path}{key}.")
        elif key == "parameters" and isinstance(value, dict):
            base.setdefault("parameters", {}).update(value)
        else:
            base[key] = value


def validate(data: dict, where: str, machine: Machine, mass_given: bool | None = None) -> Scenario:
    """Check every field of ``data`` and return the scenario it describes.

    Parameters
    ----------
    data : scenario in the TOML layout; missing sections and keys keep their defaults
    where : location named in every message (a file name, "--set", ...)
    machine : the machine it is for
    mass_given : whether the load mass is the user's (default: whether ``data`` has ``load.mass_kg``);
        if not, each variant runs at its own default load mass

    Raises
    ------
    UserError
        The first field that is wrong: its location, the value, and what is allowed.
    """
    default = _default_dict(machine)
    check_sections(data, where, default)
    out = _default_dict(machine)
    _merge(out, data, where)
    validate_load(out["load"], where, machine)
    validate_cycle(out["cycle"], where, machine)
    validate_motion(out["motion"], out["cycle"], where, machine, number)
    validate_strokes(out["strokes"], where, machine)
    validate_integration(out["integration"], out["cycle"], where, machine)
    validate_parameters(out["parameters"], where, machine)
    if "drive_limits" in out:
        validate_drive_limits(out["drive_limits"], where, machine)
    if "initial" in out:
        validate_initial(out["initial"], where, machine)
    if "wind" in out:
        out["wind"] = validate_wind(out["wind"], where, float(out["integration"]["record_interval_s"]),
                                    float(out["cycle"][machine.phase_names[-1]][1]))
    if mass_given is None:
        mass_given = isinstance(data.get("load"), dict) and "mass_kg" in data["load"]
    return Scenario(out, where, machine, mass_given)


def default_scenario(machine: Machine) -> Scenario:
    """The default scenario of ``machine`` (its package's calibrated cycle)."""
    return Scenario(_default_dict(machine), "built-in default", machine)


def load_scenario(path: str | Path, machine: Machine) -> Scenario:
    """Read and validate a TOML scenario file for ``machine``.

    Raises
    ------
    UserError
        The file is missing or unreadable, is not TOML (with line and column),
        or a field is wrong (named with the file).
    """
    data = read_toml(path, "scenario file")
    resolve_gusts(data, path)  # a gust file is named relative to the scenario file
    return validate(data, str(path), machine)


def _toml_value(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, float):
        return repr(v)
    return str(v)


_COMMENTS = {
    "load": "load mass in kg (same geometry, the density changes)",
    "cycle": "phase windows [start, end] in s, ordered, not overlapping; law: {laws}",
    "strokes": "each drive's [start, end] in its stroke unit: {strokes}",
    "motion": "each drive's rests (s) inside its phase window before and after its move; where the drive has "
              "its own law: law ({laws}) and ramp (fraction of the move accelerating, 0 < ramp <= 0.5)",
    "integration": "RK4 step per variant (s), divides the recording interval; a run stops with exit code 3 "
                   "if |Phi| exceeds max_constraint_residual",
    "wind": "wind on a load with wind: speed_m_s (>= 0), direction_deg (towards, about +z from +x), or gusts = a CSV "
            "time_s, speed_m_s[, direction_deg] (relative to the scenario file), linear in time, held outside it",
    "parameters": "any runtime parameter of the generated code, by name, SI units "
                  "(`cranegen describe <variant> --json`), e.g. outrigger_kz = 3.0e6",
    "initial": "a start other than rest, added to the static equilibrium: coordinate = {{ offset, velocity }} "
               "in SI (m, m/s; rad, rad/s)",
    "drive_limits": "per stroke key: [max |velocity|, max |acceleration|] in its unit per s and per s^2",
}


def to_toml(data: dict, machine: Machine, mass_given: bool = True) -> str:
    """``data`` as a scenario file; the comments name ``machine``'s laws and drives.  An unset load mass is written as a comment when the variants' defaults differ (written
    out, it would make every variant run at the first one's mass)."""
    laws = ", ".join(machine.drive_laws)
    # the units are the model's: each drive's stroke unit, named with the drive and its coordinate
    strokes = ", ".join(f"{name} ({rec['coordinate']}) in {rec['display_unit']}" for name, rec in machine.drives.items())
    own = {v: machine.load_mass(v) for v in machine.variants}
    lines = ["# cranegen scenario; values in SI unless the key names a unit", ""]
    for section, table in data.items():
        lines.append(f"# {_COMMENTS[section].format(laws=laws, strokes=strokes)}")
        lines.append(f"[{section}]")
        for key, value in table.items():
            if section == "load" and key == "mass_kg" and not mass_given and len(set(own.values())) > 1:
                lines.append("# unset: each variant runs at its own load mass ("
                             + ", ".join(f"{v} {m:g} kg" for v, m in own.items()) + "); set one for all:")
                lines.append(f"# {key} = {_toml_value(value)}")
                continue
            lines.append(f"{key} = {_toml_value(value)}")
        lines.append("")
    return "\n".join(lines)
