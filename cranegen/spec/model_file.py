"""Model files: a crane and its loads written in TOML, read into :class:`~.model.Model` s.

``docs/model-format.md`` documents every field with its unit; the paper's
crane ships as ``cranegen/spec/models/paper-crane.toml`` and is the default
everywhere.  :func:`read_model_file` reads and checks a file and returns a
:class:`ModelFile`; ``ModelFile.model(variant)`` assembles the machine with
one of its loads.

Everything is checked before anything is derived, and a mistake is a
:class:`~cranegen.errors.UserError` with one line naming the file, the field
and what is allowed: unknown keys (with the closest valid name), wrong types,
missing units, duplicate names, unknown or cyclic parents, undefined
parameters in expressions, unknown joint kinds, cut joints within one body,
drives on unknown coordinates, overlapping phases, negative masses or
lengths, unphysical inertia.

Order matters and is kept: parameters, bodies, points, drives and loads are
used in the order the file lists them (TOML tables keep their order), so
the same file always gives the same generated code.
"""

from __future__ import annotations

import difflib
import keyword
import math
import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserError
from ..files import read_toml
from . import expressions, sections
from .model import (DRIVE_LAWS, Body, CutJoint, Drive, Inertia, Joint, Model, Parameter, Phase, Point, Rope,
                    Support)

FORMAT = 1
MODELS_DIR = Path(__file__).resolve().parent / "models"
BUILTIN_MODEL = "paper-crane"  # the default machine everywhere

JOINT_KINDS = ("Tx", "Ty", "Tz", "Rx", "Ry", "Rz")
CONSTANT_OPS = ("Tr", "Rx", "Ry", "Rz")
SECTION_SHAPES = {"rhs": ("b", "h", "t"), "chs": ("d", "t"), "cs": ("d",)}
# Display units of a drive's stroke: factor to the coordinate's SI unit.
STROKE_UNITS = {"rad": {"rad": 1.0, "deg": math.pi / 180.0}, "m": {"m": 1.0, "mm": 1e-3}}
SECTION_INERTIA = "section inertia"  # a [parameters] entry that places a body's section parameters
# Parameters the generated code refers to by name (spec sections 5–7).
REQUIRED_MACHINE_PARAMETERS = ("gravity", "baumgarte_alpha", "baumgarte_beta", "drive_law")
REQUIRED_LOAD_PARAMETERS = ("load_mass",)
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_RESERVED = {"t", "world", "pi", "E", "I"}  # time, the inertial frame, SymPy's constants


@dataclass(frozen=True)
class ModelFile:
    """A checked model file: the machine, its loads and how to assemble one variant."""

    path: str
    name: str
    variants: tuple[str, ...]
    _models: dict

    def model(self, variant: str) -> Model:
        """The machine with load ``variant`` (a UserError names the allowed ones)."""
        if variant not in self._models:
            raise UserError(f"{self.path}: no load variant {variant!r} (allowed: {', '.join(self.variants)})")
        return self._models[variant]


def builtin_path(name: str = BUILTIN_MODEL) -> Path:
    """The path of a model file shipped with cranegen."""
    return MODELS_DIR / f"{name}.toml"


#: the model file a generated package was built from, copied into it (unless it is the built-in one)
MODEL_COPY = "model.toml"


def package_model(directory: str | Path) -> Path:
    """The model file a generated package was built from: its ``model.toml``, else the built-in one."""
    copy = Path(directory) / MODEL_COPY
    return copy if copy.is_file() else builtin_path()


def builtin_names() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in MODELS_DIR.glob("*.toml")))


def build_model(variant: str, path: str | Path | None = None) -> Model:
    """The machine of model file ``path`` (default: the paper's crane) with load ``variant``."""
    return read_model_file(path).model(variant)


def _extends_path(path: Path, ref: str) -> Path | None:
    """The file ``extends = ref`` names: a built-in model, or a sibling file (no folders, not model.toml)."""
    if ref in builtin_names():
        return builtin_path(ref)
    if "/" in ref or "\\" in ref or ref == "model.toml" or not ref.endswith(".toml"):
        return None
    sibling = path.parent / ref
    return sibling if sibling.is_file() else None


def extended_file(path: str | Path) -> Path | None:
    """The model file that ``path`` extends (None if it extends none); ``path`` must be readable TOML."""
    data = read_toml(path, "model file")
    ref = data.get("extends")
    return _extends_path(Path(path), ref) if isinstance(ref, str) else None


def read_model_file(path: str | Path | None = None) -> ModelFile:
    """Read and check a model file (default: the paper's crane); a UserError says what is wrong."""
    path = Path(path) if path is not None else builtin_path()
    data = read_toml(path, "model file")
    shown = path.name if path.parent == MODELS_DIR else str(path)
    return _Reader(shown, path).read(data)


# ---------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------

def _suggest(name, allowed) -> str:
    close = difflib.get_close_matches(str(name), [str(a) for a in allowed], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _known(value, allowed) -> bool:
    """``value`` is one of the names ``allowed`` (a list or table in the file is never one: no TypeError)."""
    return isinstance(value, str) and value in allowed


def _why(err: Exception) -> str:
    """Why arithmetic of numbers failed: x/0, 10**1000 (overflow), or a complex result such as (-1)**0.5."""
    if isinstance(err, TypeError):
        return "the result is a complex number"
    return str(err.args[-1]) if err.args else type(err).__name__


def _kind(value) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "a table"}.get(type(value), type(value).__name__)


class _Reader:
    """Reads one file; every ``fail`` is one line: file, field, what is wrong and what is allowed."""

    def __init__(self, shown: str, path: Path):
        self.shown = shown
        self.path = path

    def fail(self, field: str, message: str):
        raise UserError(f"{self.shown}: {field}: {message}")

    # -- small typed readers ---------------------------------------------------
    def keys(self, table, field: str, required: tuple, optional: tuple = ()) -> dict:
        if not isinstance(table, dict):
            self.fail(field, f"expected a table, got {_kind(table)} {table!r}")
        allowed = required + optional
        for key in table:
            if key not in allowed:
                self.fail(f"{field}.{key}" if field else key,
                          f"unknown key{_suggest(key, allowed)} (allowed: {', '.join(allowed)})")
        for key in required:
            if key not in table:
                self.fail(f"{field}.{key}" if field else key, "missing (required)")
        return table

    def mapping(self, table, field: str) -> dict:
        """A table whose keys are names the file chooses (parameters, points, loads)."""
        if not isinstance(table, dict):
            self.fail(field, f"expected a table, got {_kind(table)} {table!r}")
        return table

    def known(self, value, allowed, field: str, what: str, allowed_text: str) -> None:
        """``value`` must be one of the names ``allowed``; else "unknown <what> ..." with the closest name."""
        if not _known(value, allowed):
            self.fail(field, f"unknown {what} {value!r}{_suggest(value, allowed)} (allowed: {allowed_text})")

    def string(self, value, field: str) -> str:
        if not isinstance(value, str) or not value.strip():
            self.fail(field, f"expected a non-empty string, got {_kind(value)} {value!r}")
        return value

    def name(self, value, field: str) -> str:
        self.string(value, field)
        if not _NAME.match(value) or value in _RESERVED:
            self.fail(field, f"{value!r} is not a usable name (allowed: a letter, then letters, digits or _; "
                             f"not {', '.join(sorted(_RESERVED))})")
        return value

    def model_name_of(self, value) -> str:
        self.string(value, "name")
        if not re.match(r"^[A-Za-z][A-Za-z0-9_-]*$", value):
            self.fail("name", f"{value!r} is not a usable model name (allowed: a letter, then letters, digits, _ or -)")
        return value

    def number(self, value, field: str, positive: bool = False, nonnegative: bool = False) -> float | int:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(field, f"expected a number, got {_kind(value)} {value!r}")
        if not math.isfinite(value):
            self.fail(field, f"{value!r} is not a finite number")
        if positive and value <= 0:
            self.fail(field, f"must be > 0, got {value:g}")
        if nonnegative and value < 0:
            self.fail(field, f"must be >= 0, got {value:g}")
        return value

    def array(self, value, field: str, length: int | None = None) -> list:
        if not isinstance(value, list):
            self.fail(field, f"expected a list, got {_kind(value)} {value!r}")
        if length is not None and len(value) != length:
            self.fail(field, f"expected {length} entries, got {len(value)}")
        return value

    def expression(self, value, field: str, parameters) -> float | int | str:
        """A number, or a string of arithmetic whose names are all in ``parameters``."""
        if isinstance(value, str):
            try:
                used = expressions.names(value)
            except expressions.ExpressionError as err:
                self.fail(field, str(err))
            for n in used:
                if n not in parameters:
                    self.fail(field, f"undefined parameter {n!r} in {value!r}{_suggest(n, parameters)}")
            return value
        return self.number(value, field)

    def value(self, value, values: dict, field: str) -> float:
        """A checked expression at the parameter defaults; it must have a finite real value there."""
        try:
            v = _evaluate(value, values)
        except (ArithmeticError, TypeError, ValueError) as err:  # x/0, 10**1000, (-1)**0.5
            self.fail(field, f"{value!r} has no finite real value at the parameter defaults ({_why(err)})")
        if not math.isfinite(v):
            self.fail(field, f"{value!r} is {v:g} at the parameter defaults (allowed: a finite value)")
        return v

    def values_at_defaults(self, bodies: list[Body], points: list[Point], values: dict, field: str,
                           points_field: str, single: bool = False) -> None:
        """Every entry of B, every centre of mass and point position has a finite value at the defaults."""
        for i, b in enumerate(bodies):
            where = field if single else f"{field}[{i}]"
            for k, op in enumerate(b.constant):
                for m, v in enumerate(op[1:], 1):
                    self.value(v, values, f"{where}.B[{k}][{m}]")
            for k, v in enumerate(b.inertia.com if b.inertia is not None else ()):
                self.value(v, values, f"{where}.inertia.com[{k}]")
        for p in points:
            for k, v in enumerate(p.position):
                self.value(v, values, f"{points_field}.{p.name}.position[{k}]")

    def unique(self, names: list[str], field: str, what: str) -> None:
        seen = set()
        for n in names:
            if n in seen:
                self.fail(field, f"duplicate {what} name {n!r}")
            seen.add(n)

    # -- the file ----------------------------------------------------------------
    def read(self, data: dict) -> ModelFile:
        if "extends" in data:
            return self._read_extension(data)
        self.keys(data, "", ("format", "name", "parameters", "bodies", "phases", "loads"),
                  ("title", "sections", "points", "cut_joints", "drives", "supports", "variants"))
        self._format(data["format"])
        name = self.model_name_of(data["name"])
        self.string(data.get("title", "-"), "title")
        machine = self._machine(data)
        loads = self.mapping(data["loads"], "loads")  # any names
        if not loads:
            self.fail("loads", "no load variants (allowed: one or more [loads.<name>] tables)")
        return self._assemble(name, machine, loads, data.get("variants"))

    def _format(self, value) -> None:
        if value != FORMAT:
            self.fail("format", f"unsupported format {value!r} (allowed: {FORMAT})")

    def _read_extension(self, data: dict) -> ModelFile:
        """A file that adds loads to another model file (``extends = "paper-crane"`` or a path)."""
        self.keys(data, "", ("format", "name", "extends", "loads"), ("title", "variants"))
        self._format(data["format"])
        self.string(data.get("title", "-"), "title")
        base_ref = self.string(data["extends"], "extends")
        base_path = _extends_path(self.path, base_ref)
        if base_path is None:
            self.fail("extends", f"no model file {base_ref!r} (allowed: a built-in model "
                                 f"{', '.join(builtin_names())}, or the file name of a model file in the same "
                                 f"folder, not model.toml)")
        base_data = read_toml(base_path, "model file")
        if "extends" in base_data:
            self.fail("extends", f"{base_ref!r} extends another file itself (allowed: one level)")
        base_reader = _Reader(base_path.name if base_path.parent == MODELS_DIR else str(base_path), base_path)
        base_reader.read(base_data)  # the base must be a valid file on its own
        machine = base_reader._machine(base_data)
        loads = dict(self.mapping(base_data["loads"], "loads"))
        own = self.mapping(data["loads"], "loads")
        for key in own:
            if key in loads:
                self.fail(f"loads.{key}", f"{base_ref!r} already has a load {key!r} (allowed: new names)")
        loads.update(own)
        return self._assemble(self.model_name_of(data["name"]), machine, loads, data.get("variants"))

    # -- the machine ---------------------------------------------------------------
    def _machine(self, data: dict) -> dict:
        secs = self._sections(data.get("sections", {}))
        params, placed = self._parameters(data["parameters"], "parameters")
        phases = self._phases(data["phases"])
        bodies, section_params = self._bodies(data["bodies"], params, secs, "bodies", set())
        # A body's section parameters go where [parameters] places them, else after the file's own.
        ordered: list[Parameter] = []
        with_section = list(section_params)  # before the placed ones are taken out
        for item in placed:
            if isinstance(item, Parameter):
                ordered.append(item)
            else:
                if item not in section_params:
                    self.fail(f"parameters.{item}", f"{SECTION_INERTIA!r} names no body with a section inertia "
                                                    f"(bodies with one: {', '.join(with_section) or 'none'})")
                ordered += section_params.pop(item)
        for rest in section_params.values():
            ordered += rest
        names = {p.name for p in ordered}
        for req in REQUIRED_MACHINE_PARAMETERS:
            if req not in names:
                self.fail("parameters", f"missing parameter {req!r} (the generated code needs "
                                        f"{', '.join(REQUIRED_MACHINE_PARAMETERS)})")
        self._check_expressions_late(bodies, names, "bodies")
        self._check_inertia_values(bodies, {p.name: p.default for p in ordered}, "bodies")
        coords = [j.coordinate for b in bodies for j in b.joints]
        self.unique(coords, "bodies", "coordinate")
        for c in coords:
            if c in names:
                self.fail("bodies", f"coordinate {c!r} has the name of a parameter (allowed: distinct names)")
        body_names = [b.name for b in bodies]
        points = self._points(data.get("points", {}), "points", body_names, names)
        self.values_at_defaults(bodies, points, {p.name: p.default for p in ordered}, "bodies", "points")
        cut_joints = self._cut_joints(data.get("cut_joints", []), points, bodies)
        drives, drive_params = self._drives(data.get("drives", []), bodies, phases)
        for k, p in enumerate(drive_params):  # four per drive: <name>_start, _end, _t_start, _t_end
            if p.name in names or p.name in coords:
                self.fail(f"drives[{k // 4}].name", f"drive {drives[k // 4].name!r} defines parameter {p.name!r}, "
                                                    f"which the machine already has as a "
                                                    f"{'parameter' if p.name in names else 'coordinate'} "
                                                    f"(allowed: distinct names)")
        supports = self._supports(data.get("supports", []), body_names, names)
        return {"bodies": bodies, "points": points, "cut_joints": cut_joints, "drives": drives,
                "supports": supports, "phases": phases, "parameters": ordered + drive_params}

    def _sections(self, table) -> dict:
        out = {}
        for name, entry in self.mapping(table, "sections").items():
            field = f"sections.{name}"
            shape = self.keys(entry, field, ("shape",), ("b", "h", "t", "d", "density"))["shape"]
            if not _known(shape, SECTION_SHAPES):
                self.fail(f"{field}.shape", f"unknown shape {shape!r}{_suggest(shape, SECTION_SHAPES)} "
                                            f"(allowed: {', '.join(SECTION_SHAPES)})")
            dims = SECTION_SHAPES[shape]
            self.keys(entry, field, ("shape",) + dims, ("density",))
            values = [self.number(entry[k], f"{field}.{k}", positive=True) for k in dims]
            if "t" in dims and shape == "rhs" and 2 * entry["t"] >= min(entry["b"], entry["h"]):
                self.fail(f"{field}.t", f"wall {entry['t']:g} m is too thick for {entry['b']:g} x {entry['h']:g} m "
                                        f"(allowed: t < min(b, h)/2)")
            if shape == "chs" and 2 * entry["t"] >= entry["d"]:
                self.fail(f"{field}.t", f"wall {entry['t']:g} m is too thick for d = {entry['d']:g} m "
                                        f"(allowed: t < d/2)")
            density = self.number(entry.get("density", sections.STEEL_DENSITY), f"{field}.density", positive=True)
            out[name] = (getattr(sections, shape)(*values), float(density))
        return out

    def _parameters(self, table, field: str, taken=()) -> tuple[dict, list]:
        """Parameters in file order; ``placed`` also holds the names of bodies placed by 'section inertia'."""
        params: dict[str, Parameter] = {}
        placed: list = []
        for name, entry in self.mapping(table, field).items():
            where = f"{field}.{name}"
            if entry == SECTION_INERTIA:
                placed.append(name)
                continue
            self.name(name, where)
            if keyword.iskeyword(name):  # expressions are read as Python arithmetic
                self.fail(where, f"{name!r} is a Python keyword and cannot appear in an expression (allowed: "
                                 f"another name, e.g. {name + '_'!r})")
            if name in taken:
                self.fail(where, f"duplicate parameter name {name!r} (the machine has it)")
            if not isinstance(entry, dict):
                self.fail(where, f"expected a table {{ default = ..., unit = \"...\" }} or {SECTION_INERTIA!r}, "
                                 f"got {_kind(entry)} {entry!r}")
            if "unit" not in entry:
                self.fail(f"{where}.unit", "missing: every parameter needs its unit (SI, e.g. \"kg\", \"N/m\", "
                                           "\"-\" for a pure number)")
            self.keys(entry, where, ("default", "unit"), ("description",))
            default = entry["default"]
            if isinstance(default, str):
                try:
                    default = expressions.constant(default)
                except expressions.ExpressionError as err:
                    self.fail(f"{where}.default", str(err))
                except (ArithmeticError, TypeError) as err:  # 10**1000, 0**-1, (-8)**0.5
                    self.fail(f"{where}.default", f"{entry['default']!r} has no finite real value ({_why(err)})")
            default = float(self.number(default, f"{where}.default"))
            unit = self.string(entry["unit"], f"{where}.unit")
            if unit == "kg" and default <= 0:
                self.fail(f"{where}.default", f"a mass must be > 0 kg, got {default:g}")
            description = entry.get("description", "")
            if not isinstance(description, str):
                self.fail(f"{where}.description", f"expected a string, got {_kind(description)}")
            params[name] = Parameter(name, default, unit, description)
            placed.append(params[name])
        return params, placed

    def _phases(self, table) -> tuple[Phase, ...]:
        out: list[Phase] = []
        for name, window in self.mapping(table, "phases").items():
            where = f"phases.{name}"
            self.name(name, where)
            a, b = (self.number(v, f"{where}[{i}]", nonnegative=True)
                    for i, v in enumerate(self.array(window, where, 2)))
            if b <= a:
                self.fail(where, f"ends at {b:g} s, not after its start {a:g} s (allowed: [start, end], end > start)")
            if out and a < out[-1].end:
                self.fail(where, f"starts at {a:g} s, before {out[-1].name!r} ends at {out[-1].end:g} s "
                                 f"(phases are listed in order and must not overlap)")
            out.append(Phase(name, float(a), float(b)))
        if not out:
            self.fail("phases", "no phases (allowed: one or more name = [start, end] in s)")
        return tuple(out)

    # -- bodies --------------------------------------------------------------------
    def _bodies(self, entries, params: dict, secs: dict, field: str, taken: set,
                parent_default: str | None = None, single: bool = False) -> tuple[list[Body], dict]:
        entries = self.array(entries, field)
        raw = []
        for i, entry in enumerate(entries):
            where = field if single else f"{field}[{i}]"  # single: a load's one [loads.<name>.body] table
            self.keys(entry, where, ("name",), ("label", "parent", "B", "joints", "inertia"))
            raw.append((where, self.name(entry["name"], f"{where}.name"), entry))
        names = [n for _w, n, _e in raw]
        self.unique(names, field, "body")
        for where, name, _e in raw:
            if name in taken:
                self.fail(f"{where}.name", f"duplicate body name {name!r} (the machine has it)")
        parents = {}
        for where, name, entry in raw:
            parent = entry.get("parent", parent_default)
            if parent is None:
                self.fail(f"{where}.parent", "missing (required: \"world\" or the name of another body)")
            self.string(parent, f"{where}.parent")
            if parent != "world" and parent not in names:
                self.fail(f"{where}.parent", f"unknown parent {parent!r}{_suggest(parent, names)} "
                                             f"(allowed: {', '.join(['world'] + [n for n in names if n != name])})")
            parents[name] = parent
        for where, name, _e in raw:  # a cycle never reaches the world
            chain, node = [name], parents[name]
            while node != "world":
                if node in chain:
                    loop = chain[chain.index(node):] + [node]
                    self.fail(f"{where}.parent", f"cycle in the kinematic tree: {' -> '.join(loop)}")
                chain.append(node)
                node = parents[node]
        seen = set()
        bodies, section_params = [], {}
        for where, name, entry in raw:
            if parents[name] != "world" and parents[name] not in seen:
                self.fail(f"{where}.parent", f"body {name!r} is listed before its parent {parents[name]!r} "
                                             f"(allowed: parents first)")
            seen.add(name)
            label = self.string(entry.get("label", name), f"{where}.label")
            B = self._constant(entry.get("B", []), f"{where}.B")
            joints = self._joints(entry.get("joints", []), f"{where}.joints")
            inertia, extra = None, []
            if "inertia" in entry:
                inertia, extra = self._inertia(entry["inertia"], f"{where}.inertia", name, label, params, secs,
                                               joints)
            if extra:
                section_params[name] = extra
            bodies.append(Body(name, label, parents[name], B, joints, inertia))
        return bodies, section_params

    def _constant(self, ops, field: str) -> tuple[tuple, ...]:
        out = []
        for i, op in enumerate(self.array(ops, field)):
            where = f"{field}[{i}]"
            if not isinstance(op, list) or not op or op[0] not in CONSTANT_OPS:
                self.fail(where, f"expected [\"Tr\", x, y, z] (m) or [\"Rx\"|\"Ry\"|\"Rz\", degrees], got {op!r}")
            want = 4 if op[0] == "Tr" else 2
            if len(op) != want:
                self.fail(where, f"{op[0]} takes {want - 1} value{'s' if want > 2 else ''}, got {len(op) - 1}")
            # checked against the parameters once they are all known (_check_expressions_late)
            for k, v in enumerate(op[1:], 1):
                if not isinstance(v, str):
                    self.number(v, f"{where}[{k}]")
            out.append(tuple(op))
        return tuple(out)

    def _joints(self, joints, field: str) -> tuple[Joint, ...]:
        if isinstance(joints, dict):  # six free coordinates Tr(x,y,z)·Rz(ψ)·Ry(θ)·Rx(φ)
            self.keys(joints, field, ("free",), ("position", "angles_deg"))
            prefix = self.name(joints["free"], f"{field}.free")
            pos = [self.number(v, f"{field}.position[{i}]")
                   for i, v in enumerate(self.array(joints.get("position", [0.0, 0.0, 0.0]), f"{field}.position", 3))]
            ang = [self.number(v, f"{field}.angles_deg[{i}]")
                   for i, v in enumerate(self.array(joints.get("angles_deg", [0.0, 0.0, 0.0]),
                                                    f"{field}.angles_deg", 3))]
            initial = [float(v) for v in pos] + [math.radians(v) for v in ang]
            kinds = ("Tx", "Ty", "Tz", "Rz", "Ry", "Rx")
            suffixes = ("x", "y", "z", "psi", "theta", "phi")
            units = ("m", "m", "m", "rad", "rad", "rad")
            return tuple(Joint(k, f"{prefix}_{s}", v, u) for k, s, v, u in zip(kinds, suffixes, initial, units))
        out = []
        for i, j in enumerate(self.array(joints, field)):
            where = f"{field}[{i}]"
            self.keys(j, where, ("kind", "coordinate"), ("initial", "initial_deg", "unit"))
            kind = j["kind"]
            if kind not in JOINT_KINDS:
                self.fail(f"{where}.kind", f"unknown joint kind {kind!r}{_suggest(kind, JOINT_KINDS)} "
                                           f"(allowed: {', '.join(JOINT_KINDS)})")
            si = "rad" if kind[0] == "R" else "m"
            if "unit" not in j:
                self.fail(f"{where}.unit", f"missing: the unit of coordinate {j['coordinate']!r} (allowed: {si} "
                                           f"for a {kind} joint)")
            if j["unit"] != si:
                self.fail(f"{where}.unit", f"{j['unit']!r} for a {kind} joint (allowed: {si})")
            coord = self.name(j["coordinate"], f"{where}.coordinate")
            if "initial" in j and "initial_deg" in j:
                self.fail(where, "give initial or initial_deg, not both")
            if "initial_deg" in j:
                if si != "rad":
                    self.fail(f"{where}.initial_deg", f"a {kind} joint slides (allowed: initial, in m)")
                initial = math.radians(self.number(j["initial_deg"], f"{where}.initial_deg"))
            else:
                initial = float(self.number(j.get("initial", 0.0), f"{where}.initial"))
            out.append(Joint(kind, coord, initial, si))
        return tuple(out)

    def _inertia(self, entry, field: str, body: str, label: str, params: dict, secs: dict, joints):
        """Given mass properties, or a prism of a named section: ``(Inertia, new parameters)``."""
        if isinstance(entry, dict) and "section" in entry:
            self.keys(entry, field, ("section", "length", "axis", "in_plane"))
            sec = entry["section"]
            if not _known(sec, secs):
                self.fail(f"{field}.section", f"unknown section {sec!r}{_suggest(sec, secs)} "
                                              f"(allowed: {', '.join(secs) or 'none defined in [sections]'})")
            length = self.number(entry["length"], f"{field}.length", positive=True)
            axis, in_plane = entry["axis"], entry["in_plane"]
            for key, v in (("axis", axis), ("in_plane", in_plane)):
                if v not in ("x", "y", "z"):
                    self.fail(f"{field}.{key}", f"{v!r} is not an axis (allowed: x, y, z)")
            if axis == in_plane:
                self.fail(f"{field}.in_plane", f"must differ from the link axis {axis!r}")
            section, density = secs[sec]
            pi = sections.prism_inertia(section, length, density)
            new = [
                Parameter(f"{body}_mass", pi.mass, "kg", f"mass of the {label} ({section.label}, L = {length} m)"),
                Parameter(f"{body}_com", pi.com, "m", f"centre of mass of the {label} along its axis"),
                Parameter(f"{body}_I_axial", pi.I_axial, "kg*m^2", f"central moment of the {label} about its axis"),
                Parameter(f"{body}_I_u", pi.I_u, "kg*m^2",
                          f"central moment of the {label} about its in-plane normal"),
                Parameter(f"{body}_I_v", pi.I_v, "kg*m^2",
                          f"central moment of the {label} about the joint-axis direction"),
            ]
            for p in new:
                if p.name in params:
                    self.fail(field, f"the section inertia defines parameter {p.name!r}, which [parameters] "
                                     f"already has (allowed: distinct names)")
            a, u = "xyz".index(axis), "xyz".index(in_plane)
            v = 3 - a - u
            com: list = [0, 0, 0]
            com[a] = f"{body}_com"
            moments: list = [None, None, None]
            moments[a], moments[u], moments[v] = f"{body}_I_axial", f"{body}_I_u", f"{body}_I_v"
            return Inertia(f"{body}_mass", tuple(com), tuple(moments)), new
        self.keys(entry, field, ("mass",), ("com", "principal"))
        mass = entry["mass"]
        com = tuple(self.array(entry.get("com", [0, 0, 0]), f"{field}.com", 3))
        principal = tuple(self.array(entry.get("principal", [0, 0, 0]), f"{field}.principal", 3))
        return Inertia(mass, com, principal), []

    def _check_expressions_late(self, bodies: list[Body], names, field: str, single: bool = False) -> None:
        for i, b in enumerate(bodies):
            where = field if single else f"{field}[{i}]"
            for k, op in enumerate(b.constant):
                for m, v in enumerate(op[1:], 1):
                    self.expression(v, f"{where}.B[{k}][{m}]", names)
            if b.inertia is not None:
                self.expression(b.inertia.mass, f"{where}.inertia.mass", names)
                for k, v in enumerate(b.inertia.com):
                    self.expression(v, f"{where}.inertia.com[{k}]", names)
                for k, v in enumerate(b.inertia.principal):
                    self.expression(v, f"{where}.inertia.principal[{k}]", names)

    def _check_inertia_values(self, bodies: list[Body], values: dict, field: str, single: bool = False) -> None:
        """Mass > 0; central moments >= 0 and physical (each <= the sum of the others)."""
        for i, b in enumerate(bodies):
            if b.inertia is None:
                continue
            where = f"{field}.inertia" if single else f"{field}[{i}].inertia"
            m = self.value(b.inertia.mass, values, f"{where}.mass")
            if not m > 0:
                self.fail(f"{where}.mass", f"the mass of body {b.name!r} is {m:g} kg at the defaults "
                                           f"(allowed: > 0)")
            I = [self.value(v, values, f"{where}.principal[{k}]") for k, v in enumerate(b.inertia.principal)]
            tol = 1e-12 * max(1.0, *(abs(x) for x in I))
            if min(I) < 0 or any(I[k] > I[(k + 1) % 3] + I[(k + 2) % 3] + tol for k in range(3)):
                self.fail(f"{where}.principal", f"the central moments {I} kg*m^2 of body {b.name!r} are not a "
                                                f"positive semi-definite physical inertia (allowed: each >= 0 "
                                                f"and no more than the sum of the other two)")
            # a rotation of a body that carries nothing else needs a moment about the joint axis,
            # which passes through the body frame's origin: I_c,a + m (c_b² + c_c²) (parallel axes)
            if any(other.parent == b.name for other in bodies):
                continue
            c = [self.value(v, values, f"{where}.com[{k}]") for k, v in enumerate(b.inertia.com)]
            for a in sorted({j.kind[1].lower() for j in b.joints if j.kind[0] == "R"}):
                k = "xyz".index(a)
                about = I[k] + m * sum(c[o] ** 2 for o in range(3) if o != k)
                if not about > 0:
                    self.fail(f"{where}.principal", f"body {b.name!r} turns about its {a} axis but has no moment "
                                                    f"of inertia about it ({about:g} kg*m^2; allowed: > 0, from a "
                                                    f"central moment or a centre of mass off the axis)")

    # -- points, cut joints, drives, supports ------------------------------------------
    def _points(self, table, field: str, bodies, names, default_body: str | None = None) -> list[Point]:
        out = []
        for name, entry in self.mapping(table, field).items():
            where = f"{field}.{name}"
            self.name(name, where)
            self.keys(entry, where, ("position",) if default_body else ("body", "position"),
                      ("body",) if default_body else ())
            body = entry.get("body", default_body)
            if body not in bodies:
                self.fail(f"{where}.body", f"unknown body {body!r}{_suggest(body, bodies)} "
                                           f"(allowed: {', '.join(bodies)})")
            pos = tuple(self.expression(v, f"{where}.position[{i}]", names)
                        for i, v in enumerate(self.array(entry["position"], f"{where}.position", 3)))
            out.append(Point(name, body, pos))
        return out

    def _cut_joints(self, entries, points: list[Point], bodies: list[Body]) -> list[CutJoint]:
        by_point = {p.name: p for p in points}
        parents = {b.name: b.parent for b in bodies}
        out = []
        for i, entry in enumerate(self.array(entries, "cut_joints")):
            where = f"cut_joints[{i}]"
            self.keys(entry, where, ("name", "points", "frame", "components"))
            name = self.name(entry["name"], f"{where}.name")
            pa, pb = self.array(entry["points"], f"{where}.points", 2)
            for k, p in enumerate((pa, pb)):
                self.known(p, by_point, f"{where}.points[{k}]", "point", f"the machine's points {', '.join(by_point)}")
            ba, bb = by_point[pa].body, by_point[pb].body
            if ba == bb:
                self.fail(f"{where}.points", f"both points are on body {ba!r}: a cut joint closes a loop "
                                             f"between two bodies (allowed: points on different bodies)")
            frame = entry["frame"]
            self.known(frame, parents, f"{where}.frame", "body", "a common ancestor of the two points' bodies")
            for body in (ba, bb):
                node = body
                while node not in (frame, "world"):
                    node = parents[node]
                if node != frame:
                    self.fail(f"{where}.frame", f"body {body!r} is not below {frame!r} in the tree (allowed: a "
                                                f"common ancestor of {ba!r} and {bb!r})")
            comps = self.array(entry["components"], f"{where}.components")
            if not comps or any(c not in ("x", "y", "z") for c in comps) or len(set(comps)) != len(comps):
                self.fail(f"{where}.components", f"{comps!r} (allowed: distinct axes among \"x\", \"y\", \"z\")")
            out.append(CutJoint(name, pa, pb, frame, tuple("xyz".index(c) for c in comps)))
        self.unique([c.name for c in out], "cut_joints", "cut joint")
        return out

    def _drives(self, entries, bodies: list[Body], phases) -> tuple[list[Drive], list[Parameter]]:
        joints = {j.coordinate: j for b in bodies for j in b.joints}
        phase = {ph.name: ph for ph in phases}
        out, params = [], []
        for i, entry in enumerate(self.array(entries, "drives")):
            where = f"drives[{i}]"
            self.keys(entry, where, ("name", "coordinate", "phase", "stroke"),
                      ("label", "key", "stroke_unit", "limits"))
            name = self.name(entry["name"], f"{where}.name")
            coord = entry["coordinate"]
            self.known(coord, joints, f"{where}.coordinate", "coordinate",
                       f"the machine's coordinates {', '.join(joints)}")
            ph = entry["phase"]
            self.known(ph, phase, f"{where}.phase", "phase", ", ".join(phase))
            si = joints[coord].unit
            unit = entry.get("stroke_unit", si)
            if not _known(unit, STROKE_UNITS[si]):
                self.fail(f"{where}.stroke_unit", f"{unit!r} for a coordinate in {si} "
                                                  f"(allowed: {', '.join(STROKE_UNITS[si])})")
            factor = STROKE_UNITS[si][unit]
            a, b = (float(self.number(v, f"{where}.stroke[{k}]"))
                    for k, v in enumerate(self.array(entry["stroke"], f"{where}.stroke", 2)))
            limits = None
            if "limits" in entry:
                lo, hi = (float(self.number(v, f"{where}.limits[{k}]"))
                          for k, v in enumerate(self.array(entry["limits"], f"{where}.limits", 2)))
                if hi <= lo:
                    self.fail(f"{where}.limits", f"[{lo:g}, {hi:g}] is empty (allowed: [low, high], high > low)")
                for v in (a * factor, b * factor):
                    if not lo <= v <= hi:
                        self.fail(f"{where}.stroke", f"{v:g} {si} is outside the limits [{lo:g}, {hi:g}] {si}")
                limits = (lo, hi)
            label = self.string(entry.get("label", f"drive {name} ({coord})"), f"{where}.label")
            key = self.name(entry.get("key", f"{name}_{coord}_{unit}"), f"{where}.key")
            d = Drive(name, coord, ph, si, label, key, unit, factor, a, b, limits)
            out.append(d)
            params += [
                Parameter(f"{name}_start", d.start, si, f"drive {name} ({coord}) value before its phase"),
                Parameter(f"{name}_end", d.end, si, f"drive {name} ({coord}) value after its phase"),
                Parameter(f"{name}_t_start", phase[ph].start, "s", f"drive {name} starts moving ({ph})"),
                Parameter(f"{name}_t_end", phase[ph].end, "s", f"drive {name} stops moving ({ph})"),
            ]
        self.unique([d.name for d in out], "drives", "drive")
        self.unique([d.coordinate for d in out], "drives", "driven coordinate")
        self.unique([d.key for d in out], "drives", "drive key")
        return out, params

    def _supports(self, entries, bodies, names) -> list[Support]:
        out = []
        for i, entry in enumerate(self.array(entries, "supports")):
            where = f"supports[{i}]"
            self.keys(entry, where, ("name", "body", "position", "stiffness", "damping"))
            name = self.name(entry["name"], f"{where}.name")
            body = entry["body"]
            if body not in bodies:
                self.fail(f"{where}.body", f"unknown body {body!r}{_suggest(body, bodies)}")
            pos = tuple(self.number(v, f"{where}.position[{k}]")
                        for k, v in enumerate(self.array(entry["position"], f"{where}.position", 3)))
            refs = []
            for key in ("stiffness", "damping"):
                row = self.array(entry[key], f"{where}.{key}", 3)
                for k, v in enumerate(row):
                    if not _known(v, names):
                        self.fail(f"{where}.{key}[{k}]", f"undefined parameter {v!r}{_suggest(v, names)} "
                                                         f"(allowed: a parameter name, N/m or N*s/m)")
                refs.append(tuple(row))
            out.append(Support(name, body, pos, refs[0], refs[1]))
        self.unique([s.name for s in out], "supports", "support")
        return out

    # -- loads and variants --------------------------------------------------------------
    def _load(self, name: str, entry, machine: dict) -> Model:
        field = f"loads.{name}"
        self.keys(entry, field, ("label", "step", "parameters", "body", "ropes"), ("points", "neutral"))
        label = self.string(entry["label"], f"{field}.label")
        step = self.number(entry["step"], f"{field}.step", positive=True)
        machine_names = {p.name for p in machine["parameters"]}
        own, _placed = self._parameters(entry["parameters"], f"{field}.parameters", taken=machine_names)
        if _placed and any(not isinstance(x, Parameter) for x in _placed):
            self.fail(f"{field}.parameters", f"{SECTION_INERTIA!r} is for the machine's bodies")
        for req in REQUIRED_LOAD_PARAMETERS:
            if req not in own:
                self.fail(f"{field}.parameters", f"missing parameter {req!r} (a scenario's load mass sets it)")
        coords = [j.coordinate for b in machine["bodies"] for j in b.joints]
        for n in own:
            if n in coords:
                self.fail(f"{field}.parameters.{n}", f"parameter {n!r} has the name of a coordinate of the machine "
                                                     f"(allowed: distinct names)")
        params = machine["parameters"] + list(own.values())
        names = {p.name for p in params}
        body_entry = dict(self.keys(entry["body"], f"{field}.body", ("joints", "inertia"), ("name", "label")))
        body_entry.setdefault("name", "load")
        crane_bodies = [b.name for b in machine["bodies"]]
        (body,), _none = self._bodies([body_entry], own, {}, f"{field}.body", set(crane_bodies),
                                      parent_default="world", single=True)
        if body.inertia is None:
            self.fail(f"{field}.body.inertia", "missing: a load needs its mass properties")
        self._check_expressions_late([body], names, f"{field}.body", single=True)
        for j in body.joints:
            if j.coordinate in coords:
                self.fail(f"{field}.body.joints", f"duplicate coordinate name {j.coordinate!r} (the machine has it)")
            if j.coordinate in names:
                self.fail(f"{field}.body.joints", f"coordinate {j.coordinate!r} has the name of a parameter")
        self.unique([j.coordinate for j in body.joints], f"{field}.body.joints", "coordinate")
        if not body.joints:
            self.fail(f"{field}.body.joints", "a load needs coordinates (allowed: joints Tx..Rz or {free = ...})")
        every = coords + [j.coordinate for j in body.joints]
        for c in every:  # the derivation names the velocity of coordinate c "c_dot"
            v = f"{c}_dot"
            if v in names or v in every:
                where = (f"{field}.parameters.{v}" if v in own else f"parameters.{v}" if v in names
                         else "bodies" if v in coords else f"{field}.body.joints")
                self.fail(where, f"{v!r} is the name of the velocity of coordinate {c!r} (allowed: a name other "
                                 f"than a coordinate's name followed by _dot)")
        values = {p.name: p.default for p in params}
        self._check_inertia_values([body], values, f"{field}.body", single=True)
        points = self._points(entry.get("points", {}), f"{field}.points", [body.name], names,
                              default_body=body.name)
        machine_points = {p.name for p in machine["points"]}
        for p in points:
            if p.name in machine_points:
                self.fail(f"{field}.points.{p.name}", f"duplicate point name {p.name!r} (the machine has it)")
        self.values_at_defaults([body], points, values, f"{field}.body", f"{field}.points", single=True)
        all_points = {p.name: p for p in machine["points"] + points}
        ropes = self._ropes(entry["ropes"], f"{field}.ropes", all_points, body.name, names, values)
        neutral = tuple(self.array(entry.get("neutral", []), f"{field}.neutral"))
        for k, c in enumerate(neutral):
            if c not in [j.coordinate for j in body.joints]:
                self.fail(f"{field}.neutral[{k}]", f"{c!r} is not a coordinate of the load "
                                                   f"(allowed: {', '.join(j.coordinate for j in body.joints)})")
        bodies = tuple(machine["bodies"]) + (body,)
        return Model(
            name=self.model_name, variant=name, variant_label=label, default_step=float(step),
            drive_laws=DRIVE_LAWS, bodies=bodies, points=tuple(machine["points"] + points),
            cut_joints=tuple(machine["cut_joints"]), drives=tuple(machine["drives"]),
            supports=tuple(machine["supports"]), ropes=tuple(ropes), parameters=tuple(params),
            phases=machine["phases"], crane_bodies=tuple(crane_bodies), load_body=body.name,
            crane_parameters=tuple(p.name for p in machine["parameters"]), neutral_coordinates=neutral,
        )

    def _ropes(self, entries, field: str, points: dict, load_body: str, names, values) -> list[Rope]:
        out = []
        entries = self.array(entries, field)
        if not entries:
            self.fail(field, "no ropes: the load would fall (allowed: one or more ropes or slings)")
        for i, entry in enumerate(entries):
            where = f"{field}[{i}]"
            self.keys(entry, where, ("name", "from", "to", "EA", "damping", "length"))
            name = self.name(entry["name"], f"{where}.name")
            ends = []
            for key in ("from", "to"):
                p = entry[key]
                if not _known(p, points):
                    self.fail(f"{where}.{key}", f"unknown point {p!r}{_suggest(p, points)} "
                                                f"(allowed: {', '.join(points)})")
                ends.append(p)
            if (points[ends[0]].body == load_body) == (points[ends[1]].body == load_body):
                self.fail(where, "a rope runs from a point of the machine to a point of the load")
            for key in ("EA", "damping"):
                if not _known(entry[key], names):
                    self.fail(f"{where}.{key}", f"undefined parameter {entry[key]!r}{_suggest(entry[key], names)} "
                                                f"(allowed: the name of a parameter, "
                                                f"{'N' if key == 'EA' else 'N*s/m'})")
            length = self.expression(entry["length"], f"{where}.length", names)
            if not self.value(length, values, f"{where}.length") > 0:
                self.fail(f"{where}.length", f"the unstretched length is {_evaluate(length, values):g} m at the "
                                             f"defaults (allowed: > 0)")
            out.append(Rope(name, ends[0], ends[1], entry["EA"], entry["damping"], length))
        self.unique([r.name for r in out], field, "rope")
        return out

    def _assemble(self, name: str, machine: dict, loads: dict, variants) -> ModelFile:
        self.model_name = name
        models = {}
        for key, entry in loads.items():
            self.name(key, f"loads.{key}")
            if key.endswith(("_statics", "_inspect")):  # the names of a variant's other C units
                self.fail(f"loads.{key}", f"{key!r} ends like a generated C unit (allowed: a name not ending "
                                          f"in _statics or _inspect)")
            models[key] = self._load(key, entry, machine)
        order = tuple(models)
        if variants is not None:
            variants = self.array(variants, "variants")
            for v in variants:
                if not _known(v, models):
                    self.fail("variants", f"no load {v!r}{_suggest(v, models)} (allowed: {', '.join(models)})")
            self.unique(list(variants), "variants", "variant")
            order = tuple(variants)
        return ModelFile(self.shown, name, order, {v: models[v] for v in order})


def _evaluate(value, values: dict) -> float:
    """A checked expression at the parameter defaults, in double precision."""
    if not isinstance(value, str):
        return float(value)
    code = compile(value.strip(), "<model expression>", "eval")  # checked: arithmetic of names only
    return float(eval(code, {"__builtins__": {}}, dict(values)))  # noqa: S307
