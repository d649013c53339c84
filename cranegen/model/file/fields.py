"""Reading one field of a model file: the context every section reader is given, and the file's constants.

:class:`FileContext` is what the section readers share, passed to each of
them explicitly: the file's name and path, the typed checks of one field
(a table's keys, a name, a number, an array, an expression in parameter
names), each failing with one line — the file, the field, what is wrong and
what is allowed — and :class:`Seen`, what the machine's sections read so far
tell the later ones (the sections' materials, the links in segments and
their springs).  The section readers are free functions in
:mod:`.machine_sections`, :mod:`.body_sections`, :mod:`.inertia_sections`,
:mod:`.flex_sections`, :mod:`.wind_sections` and :mod:`.load_sections`;
:mod:`.reader` composes them into the whole file.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field as _field
from pathlib import Path

from ...errors import UserError, did_you_mean
from .. import expressions
from ..elements import Body, JointSpring, Point

FORMAT = 1
MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
# The default machine everywhere: the paper's crane with the cycle calibrated to the paper's lumped rows
# (made from the nominal "paper-crane" by spec/calibrated.py; docs/calibration.md).  "paper-crane" is the
# spec's nominal machine and cycle, available by name.
BUILTIN_MODEL = "paper-crane-calibrated"
NOMINAL_MODEL = "paper-crane"

JOINT_KINDS = ("Tx", "Ty", "Tz", "Rx", "Ry", "Rz")
CONSTANT_OPS = ("Tr", "Rx", "Ry", "Rz")
SECTION_SHAPES = {"rhs": ("b", "h", "t"), "chs": ("d", "t"), "cs": ("d",)}
# Display units of a drive's stroke: factor to the coordinate's SI unit.
STROKE_UNITS = {"rad": {"rad": 1.0, "deg": math.pi / 180.0}, "m": {"m": 1.0, "mm": 1e-3}}
SECTION_INERTIA = "section inertia"  # a [parameters] entry that places a body's section parameters
# Parameters the generated code refers to by name (docs/spec.md §5–7).
REQUIRED_MACHINE_PARAMETERS = ("gravity", "baumgarte_alpha", "baumgarte_beta", "drive_law")
REQUIRED_LOAD_PARAMETERS = ("load_mass",)
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_RESERVED = {"t", "world", "pi", "E", "I"}  # time, the inertial frame, SymPy's constants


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

@dataclass
class Seen:
    """What the machine's sections read so far tell the later ones (fresh for each reading of a machine).

    Attributes
    ----------
    materials : section name -> ``{"E", "G", "J_t"}`` (Pa, Pa, m^4) of the ``[sections]`` that give ``E``
    segmented : link name -> ``(Division, axis index)`` of the bodies in ``segments``
    segment_springs : the spring-dampers joining the elements of the links in segments
    """

    materials: dict = _field(default_factory=dict)
    segmented: dict = _field(default_factory=dict)
    segment_springs: list[JointSpring] = _field(default_factory=list)


class FileContext:
    """The reading of one model file, given to every section reader: its name, its path, the typed checks
    of one field and what the sections read so far have seen; every ``fail`` is one line: file, field,
    what is wrong and what is allowed."""

    def __init__(self, shown: str, path: Path):
        self.shown = shown  # the name errors give: a shipped model's file name, else the path as given
        self.path = path
        self.seen = Seen()

    def begin_machine(self) -> None:
        """Forget what an earlier reading of a machine saw (a base file's machine is read twice: extends)."""
        self.seen = Seen()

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
                          f"unknown key{did_you_mean(key, allowed)} (allowed: {', '.join(allowed)})")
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
            self.fail(field, f"unknown {what} {value!r}{did_you_mean(value, allowed)} (allowed: {allowed_text})")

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
                    self.fail(field, f"undefined parameter {n!r} in {value!r}{did_you_mean(n, parameters)}")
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


def _evaluate(value, values: dict) -> float:
    """A checked expression at the parameter defaults, in double precision."""
    if not isinstance(value, str):
        return float(value)
    code = compile(value.strip(), "<model expression>", "eval")  # checked: arithmetic of names only
    return float(eval(code, {"__builtins__": {}}, dict(values)))  # noqa: S307
