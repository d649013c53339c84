"""The sweep file: which runs a sweep makes, each named by a hash of what it computes.

A sweep file is TOML::

    variants = ["lumped", "sphere"]     # required
    scenario = "base.toml"              # optional base scenario, relative to this file

    [grid]                              # the Cartesian product of these lists
    load_mass = [1000.0, 2000.0]        # kg
    rope_length = [4.0, 5.0]            # any runtime parameter, SI
    lifting = [[0.0, 2.0], [0.0, 2.5]]  # a phase window [start, end], s
    law = ["cycloidal", "harmonic"]

    [sample]                            # a Latin hypercube of n points
    n = 20
    seed = 1
    outrigger_kz = [1e6, 5e6]           # [low, high]

    [[runs]]                            # runs listed one by one
    load_mass = 1500.0
    lifting_duration = 2.2              # a phase duration, s: later phases shift with it

The blocks present (``grid``, ``sample``, ``runs``) multiply: every grid point
with every sample point with every listed run, and each with every variant
(a listed run may name one ``variant``).  A name appears in one block only.

What may be varied (see :data:`KINDS`): a runtime parameter of a variant
(the generated module's ``PARAMETERS``), ``load_mass``, a phase window
``lifting`` … ``swinging`` or a duration ``<phase>_duration`` (one or the
other in a sweep), ``law``, a drive stroke (``d2_cylinder1_m`` …) as a pair,
and ``step``, the RK4 step.  A runtime parameter that only some of the
sweep's variants have applies to those only: the other variants' runs do not
vary it, their rows hold no value for it, and the runs this makes identical
are one run.

Every mistake of the file itself — a name, a type, a shape — is a
:class:`~cranegen.errors.UserError` that names the file, the field and what
is allowed.  A value the scenario rejects (a negative mass, overlapping
windows, a step that does not divide the recording interval) makes that one
run ``bad_input``: its row says why, and the other runs go on.

``run_id`` is the SHA-256 of the canonical JSON of the run's complete
specification — variant, resolved scenario data, the runtime parameters it
passes to the generated code, and the step — so a result on disk belongs to
one computation, whichever sweep file asked for it.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import UserError, did_you_mean
from ...files import read_toml
from ..cycle.machine import Machine
from ..cycle.scenario import Scenario, default_scenario, load_scenario

TOP_LEVEL = ("variants", "scenario", "grid", "sample", "runs")
BLOCKS = ("grid", "sample", "runs")

#: what a varied name sets, and the shape of one value
KINDS = {
    "parameter": "a number (SI)",          # a runtime parameter of the generated code
    "load_mass": "a number (kg)",          # scenario load.mass_kg
    "window": "a pair [start, end] (s)",   # scenario cycle.<phase>
    "duration": "a number (s)",            # the phase's length; later phases shift with it
    "law": "a string",                     # scenario cycle.law
    "stroke": "a pair [start, end]",       # scenario strokes.<key>
    "step": "a number (s)",                # the RK4 step
}
SCALAR_KINDS = ("parameter", "load_mass", "duration", "step")
SAMPLED_KINDS = ("parameter", "load_mass", "duration")  # a step must divide 1 ms, a law is a name

#: a sweep this large is a typo (a grid of grids), not a study
MAX_RUNS = 1_000_000
# windows built from durations are rounded to this many digits (s): 1.999 + 2.128 must be 4.127
_TIME_DIGITS = 9


@dataclass(frozen=True)
class Quantity:
    """One varied name of the sweep file."""

    name: str
    kind: str  # a key of KINDS
    variants: tuple[str, ...]  # the sweep's variants it applies to
    choices: tuple[str, ...] = ()  # the names a "law" may take


@dataclass
class RunSpec:
    """One run of the sweep, fully resolved on the client.

    ``scenario_data`` is the validated scenario; it is None for a run whose
    scenario the validation rejected (``status == "bad_input"``, ``message``
    says why), which is a result without being computed.
    """

    run_id: str
    variant: str
    values: dict  # varied name -> value, only the names that apply to the variant
    scenario_data: dict | None
    source: str
    step: float | None
    status: str | None = None
    message: str = ""

    def task(self) -> tuple:
        """What a worker needs (plain data, cheap to send)."""
        return (self.run_id, self.variant, self.values, self.scenario_data, self.source, self.step)


@dataclass
class SweepPlan:
    """A read sweep file: its varied quantities and its unique runs, in expansion order."""

    path: Path
    variants: tuple[str, ...]
    base: Scenario
    quantities: list[Quantity]
    runs: list[RunSpec]
    expanded: int  # runs before the identical ones were merged
    notes: list[str] = field(default_factory=list)  # decisions worth telling the user


# -- run identity ------------------------------------------------------------------

def canonical_json(obj) -> str:
    """Sorted keys, no spaces, shortest round-trip floats: one text per value."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)


def run_id(spec: dict) -> str:
    """SHA-256 (hex) of the canonical JSON of a run's complete specification."""
    return hashlib.sha256(canonical_json(spec).encode()).hexdigest()


# -- reading the file ----------------------------------------------------------------

def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_pair(v) -> bool:
    return isinstance(v, list) and len(v) == 2 and all(_is_number(x) for x in v)


def _allowed_names(variants, machine: Machine) -> str:
    return (f"a runtime parameter of {' or '.join(variants)} (`cranegen describe VARIANT --json` lists them), "
            f"load_mass, a phase window {' '.join(machine.phase_names)} or <phase>_duration, law, a stroke "
            f"{' '.join(machine.strokes)}, step")


def classify(name: str, variants: tuple[str, ...], where: str, machine: Machine) -> Quantity:
    """The :class:`Quantity` that ``name`` varies for a sweep of ``variants`` of ``machine``, or a UserError."""
    phase_names, strokes = machine.phase_names, machine.strokes
    if name in ("variant", "variants"):
        raise UserError(f"{where}: the variants are not varied here: list them at the top, variants = "
                        f"[{', '.join(repr(v) for v in variants)}] (a [[runs]] table may name one variant)")
    if name == "load_mass":
        return Quantity(name, "load_mass", variants)
    if name in phase_names:
        return Quantity(name, "window", variants)
    if name.endswith("_duration") and name[: -len("_duration")] in phase_names:
        return Quantity(name, "duration", variants)
    if name == "law":
        return Quantity(name, "law", variants, machine.drive_laws)
    if name in strokes:
        return Quantity(name, "stroke", variants)
    if name == "step":
        return Quantity(name, "step", variants)
    table = machine.parameter_table()
    if name in table:
        managed = default_scenario(machine).parameter_overrides()  # what the scenario's own sections set
        if name in managed:
            raise UserError(f"{where}: {name!r} is set by the scenario's own fields: vary law, a phase window "
                            f"({', '.join(phase_names)}) or a stroke ({', '.join(strokes)}) instead")
        owners = table[name][1]
        applies = tuple(v for v in variants if v in owners)
        if not applies:
            raise UserError(f"{where}: parameter {name!r} belongs to {' and '.join(owners)}, none of the sweep's "
                            f"variants ({', '.join(variants)}); add one of them to variants or drop {name!r}")
        return Quantity(name, "parameter", applies)
    candidates = ["load_mass", "law", "step", *phase_names, *(f"{p}_duration" for p in phase_names),
                  *strokes, *table]
    raise UserError(f"{where}: unknown name {name!r}{did_you_mean(name, candidates)} "
                    f"(allowed: {_allowed_names(variants, machine)})")


def _check_value(q: Quantity, value, where: str):
    """``value`` as the sweep stores it (float, str or [float, float]), or a UserError on its shape."""
    if q.kind in SCALAR_KINDS:
        if not _is_number(value):
            raise UserError(f"{where}: expected {KINDS[q.kind]}, got {value!r}")
        return float(value)
    if q.kind == "law":
        if not isinstance(value, str):
            raise UserError(f"{where}: expected a law name ({', '.join(q.choices)}), got {value!r}")
        return value
    if not _is_pair(value):
        raise UserError(f"{where}: expected {KINDS[q.kind]}, got {value!r}")
    return [float(value[0]), float(value[1])]


def _variants(data: dict, f: str, machine: Machine) -> tuple[str, ...]:
    allowed = machine.variants
    value = data.get("variants")
    if value is None:
        raise UserError(f"{f}: variants is missing; write e.g. variants = [\"lumped\", \"sphere\"] "
                        f"(allowed: {', '.join(allowed)})")
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise UserError(f"{f}: variants must be a non-empty list of variant names (allowed: {', '.join(allowed)}), "
                        f"got {value!r}")
    for v in value:
        if v not in allowed:
            raise UserError(f"{f}: variants: unknown variant {v!r}{did_you_mean(v, allowed)} "
                            f"(allowed: {', '.join(allowed)})")
    if len(set(value)) != len(value):
        raise UserError(f"{f}: variants names a variant twice: {value!r}")
    return tuple(value)


def _base_scenario(data: dict, path: Path, f: str, machine: Machine) -> Scenario:
    if "scenario" not in data:
        return default_scenario(machine)
    value = data["scenario"]
    if not isinstance(value, str) or not value:
        raise UserError(f"{f}: scenario must be the path of a scenario file (relative to the sweep file), "
                        f"got {value!r}")
    target = Path(value) if Path(value).is_absolute() else path.parent / value
    try:
        return load_scenario(target, machine)
    except UserError as err:
        raise UserError(f"{f}: scenario = {value!r}: {err}") from None


def _grid(table, f: str, quantity, n_variants: int = 1) -> list[dict]:
    if not isinstance(table, dict):
        raise UserError(f"{f}: [grid] must be a table of name = [values] lines, got {table!r}")
    axes = []
    for name, values in table.items():
        q = quantity(name, f"{f}: grid.{name}")
        example = {"window": "[[0.0, 2.0], [0.0, 2.5]]", "stroke": "[[0.38, 0.68], [0.38, 0.6]]",
                   "law": '["cycloidal", "harmonic"]'}.get(q.kind, "[1000.0, 2000.0]")
        if not isinstance(values, list) or not values or (q.kind in ("window", "stroke") and _is_pair(values)):
            raise UserError(f"{f}: grid.{name}: expected a non-empty list of values, each {KINDS[q.kind]} "
                            f"(e.g. {name} = {example}), got {values!r}")
        axes.append((name, [_check_value(q, v, f"{f}: grid.{name}[{i}]") for i, v in enumerate(values)]))
    # the size before the product: a grid of grids must fail in a moment, not run out of memory building it
    size = n_variants * math.prod(len(v) for _, v in axes)
    if size > MAX_RUNS:
        raise UserError(f"{f}: [grid] alone expands to {size} runs with the variants (allowed: at most {MAX_RUNS}); "
                        f"use fewer values or a [sample]")
    return [dict(zip([a for a, _ in axes], combo)) for combo in itertools.product(*[v for _, v in axes])]


def latin_hypercube(ranges: dict[str, tuple[float, float]], n: int, seed: int) -> list[dict]:
    """``n`` points of a Latin hypercube over ``ranges`` (name -> (low, high)), reproducible by ``seed``.

    Each range is cut into ``n`` equal strata; every stratum holds exactly one
    point, at a uniform position inside it, and the strata are paired at
    random across names (:class:`scipy.stats.qmc.LatinHypercube`).  The names
    are the sampler's axes in sorted order, so the points do not depend on the
    order of the lines in the file.
    """
    from scipy.stats import qmc  # only when sampling: scipy.stats takes a while to import

    names = sorted(ranges)
    if not names:
        return [{} for _ in range(n)]
    u = qmc.LatinHypercube(d=len(names), rng=np.random.default_rng(seed)).random(n)
    return [{name: float(ranges[name][0] + u[i, k] * (ranges[name][1] - ranges[name][0]))
             for k, name in enumerate(names)} for i in range(n)]


def _sample(table, f: str, quantity) -> list[dict]:
    if not isinstance(table, dict):
        raise UserError(f"{f}: [sample] must be a table with n, seed and name = [low, high] lines, got {table!r}")
    n = table.get("n")
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_RUNS:
        raise UserError(f"{f}: sample.n: expected the number of points, an integer in [1, {MAX_RUNS}], got {n!r}")
    seed = table.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise UserError(f"{f}: sample.seed: expected an integer >= 0, got {seed!r}")
    ranges = {}
    for name, value in table.items():
        if name in ("n", "seed"):
            continue
        q = quantity(name, f"{f}: sample.{name}")
        if q.kind not in SAMPLED_KINDS:
            raise UserError(f"{f}: sample.{name}: a {q.kind} cannot be sampled (allowed in [sample]: runtime "
                            f"parameters, load_mass, <phase>_duration); list its values in [grid] instead")
        if not _is_pair(value) or not value[0] < value[1]:
            raise UserError(f"{f}: sample.{name}: expected a range [low, high] with low < high, got {value!r}")
        ranges[name] = (float(value[0]), float(value[1]))
    if not ranges:
        raise UserError(f"{f}: [sample] names nothing to sample; add name = [low, high] lines "
                        f"(allowed: runtime parameters, load_mass, <phase>_duration)")
    return latin_hypercube(ranges, n, seed)


def _listed_run(entry: dict, f: str, where: str, quantity, variants) -> dict:
    point = {}
    for name, value in entry.items():
        if name == "variant":
            if not isinstance(value, str) or value not in variants:
                raise UserError(f"{where}.variant: expected one of the sweep's variants ({', '.join(variants)}), "
                                f"got {value!r}")
            point["variant"] = value
            continue
        q = quantity(name, f"{where}.{name}")
        point[name] = _check_value(q, value, f"{where}.{name}")
    return point


def _runs(value, f: str, quantity, variants) -> list[dict]:
    if isinstance(value, list):  # [[runs]]: one table per run
        if not value or not all(isinstance(e, dict) for e in value):
            raise UserError(f"{f}: [[runs]] must be tables of name = value lines, got {value!r}")
        return [_listed_run(e, f, f"{f}: runs[{i}]", quantity, variants) for i, e in enumerate(value)]
    if isinstance(value, dict):  # [runs]: columns of equal length, one run per position
        lengths = {k: len(v) for k, v in value.items() if isinstance(v, list)}
        bad = [k for k, v in value.items() if not isinstance(v, list) or not v]
        if bad:
            raise UserError(f"{f}: runs.{bad[0]}: in a [runs] table every name holds a non-empty list, one value "
                            f"per run (or write one [[runs]] table per run), got {value[bad[0]]!r}")
        if len(set(lengths.values())) > 1:
            raise UserError(f"{f}: [runs]: the lists must have one length, one value per run; got "
                            + ", ".join(f"{k}: {n}" for k, n in lengths.items()))
        n = next(iter(lengths.values()), 0)
        return [_listed_run({k: v[i] for k, v in value.items()}, f, f"{f}: runs[{i}]", quantity, variants)
                for i in range(n)]
    raise UserError(f"{f}: runs must be [runs] (name = [one value per run]) or [[runs]] tables, got {value!r}")


def load_sweep(path: str | Path, machine: Machine) -> SweepPlan:
    """Read and check a sweep file of ``machine`` and expand it into its runs.

    Raises
    ------
    UserError
        The file is missing, not TOML, or a field is wrong: the file, the
        field, and what is allowed.
    """
    path = Path(path)
    f = str(path)
    data = read_toml(path, "sweep file")
    for key in data:
        if key not in TOP_LEVEL:
            home = "[grid]" if not isinstance(data[key], dict) else None
            hint = f"; to vary it, write it under {home}" if home else ""
            raise UserError(f"{f}: unknown key {key!r}{did_you_mean(key, TOP_LEVEL)}{hint} "
                            f"(allowed at the top: {', '.join(TOP_LEVEL)})")
    variants = _variants(data, f, machine)
    base = _base_scenario(data, path, f, machine)

    quantities: dict[str, Quantity] = {}
    block_of: dict[str, str] = {}

    def quantity_in(block):
        def quantity(name, where):
            if name in block_of and block_of[name] != block:
                raise UserError(f"{where}: {name!r} is already varied in [{block_of[name]}]; a name may appear "
                                f"in one of [grid], [sample], [runs] only")
            block_of[name] = block
            if name not in quantities:
                quantities[name] = classify(name, variants, where, machine)
            return quantities[name]
        return quantity

    blocks = []
    if "grid" in data:
        blocks.append(_grid(data["grid"], f, quantity_in("grid"), len(variants)))
    if "sample" in data:
        blocks.append(_sample(data["sample"], f, quantity_in("sample")))
    if "runs" in data:
        blocks.append(_runs(data["runs"], f, quantity_in("runs"), variants))
    kinds = {q.kind for q in quantities.values()}
    if {"window", "duration"} <= kinds:
        windows = [q.name for q in quantities.values() if q.kind == "window"]
        durations = [q.name for q in quantities.values() if q.kind == "duration"]
        raise UserError(f"{f}: {windows[0]} (a window) and {durations[0]} (a duration) are both varied; vary the "
                        f"phases either by windows or by durations")
    size = len(variants)
    for b in blocks:
        size *= len(b)
    if size > MAX_RUNS:
        raise UserError(f"{f}: the sweep expands to {size} runs (allowed: at most {MAX_RUNS})")

    points = [dict(itertools.chain.from_iterable(p.items() for p in combo)) for combo in itertools.product(*blocks)]
    plan = SweepPlan(path, variants, base, list(quantities.values()), [], 0)
    seen = set()
    dropped: dict[str, list[str]] = {}  # name -> variants whose runs were given it and do not have it
    for point in points:
        for variant in variants:
            if point.get("variant", variant) != variant:
                continue
            for name in point:
                if name in quantities and variant not in quantities[name].variants:
                    dropped.setdefault(name, [])
                    if variant not in dropped[name]:
                        dropped[name].append(variant)
            run = build_run(plan, variant, point)
            plan.expanded += 1
            if run.run_id not in seen:
                seen.add(run.run_id)
                plan.runs.append(run)
    for name, others in dropped.items():
        plan.notes.append(f"{name} is a parameter of {' and '.join(quantities[name].variants)} only: the "
                          f"{' and '.join(others)} runs do not vary it (no value in their rows)")
    if plan.expanded != len(plan.runs):
        plan.notes.append(f"{plan.expanded - len(plan.runs)} of {plan.expanded} runs are identical to another "
                          f"(same run_id) and run once")
    return plan


# -- one run ---------------------------------------------------------------------------

def windows_with_durations(cycle: dict, durations: dict[str, float], phase_names) -> dict:
    """The phase windows of ``cycle`` with some phases' lengths changed (s).

    A phase keeps its start; every later phase shifts by the change, so the
    gaps between phases (none in the default cycle) are kept.
    """
    out, shift = {}, 0.0
    for name in phase_names:
        a, b = (float(x) + shift for x in cycle[name])
        if name in durations:
            new_b = a + durations[name]
            shift += new_b - b
            b = new_b
        out[name] = [round(a, _TIME_DIGITS), round(b, _TIME_DIGITS)]
    return out


def _label(values: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in values.items())


def build_run(plan: SweepPlan, variant: str, point: dict) -> RunSpec:
    """The resolved run of ``variant`` at ``point`` (name -> value); ``bad_input`` if the scenario rejects it."""
    applies = {q.name for q in plan.quantities if variant in q.variants}
    kind = {q.name: q.kind for q in plan.quantities}
    values = {name: point[name] for name in point if name in applies}
    changes: dict = {}
    durations: dict = {}
    step = None
    for name, value in values.items():
        k = kind[name]
        if k == "parameter":
            changes.setdefault("parameters", {})[name] = value
        elif k == "load_mass":
            changes["load"] = {"mass_kg": value}
        elif k == "window":
            changes.setdefault("cycle", {})[name] = list(value)
        elif k == "law":
            changes.setdefault("cycle", {})["law"] = value
        elif k == "stroke":
            changes.setdefault("strokes", {})[name] = list(value)
        elif k == "duration":
            durations[name[: -len("_duration")]] = value
        elif k == "step":
            step = value
    if durations:
        changes.setdefault("cycle", {}).update(windows_with_durations(plan.base.data["cycle"], durations,
                                                                          plan.base.machine.phase_names))
    where = f"{plan.path} run [{variant}{', ' + _label(values) if values else ''}]"
    try:
        scenario = plan.base.with_changes(changes, where) if changes else plan.base
        h = scenario.checked_step(step, f"{where}: step") if step is not None else scenario.step(variant)
    except UserError as err:
        spec = {"variant": variant, "base": plan.base.data, "changes": changes, "step": step}
        return RunSpec(run_id(spec), variant, values, None, where, step, "bad_input", str(err))
    module = plan.base.machine.module(variant)
    parameters = {k: v for k, v in scenario.parameter_overrides(variant).items() if k in module.PARAMETERS}
    data = copy.deepcopy(scenario.data)
    data["load"]["mass_kg"] = scenario.mass_of(variant)  # the worker's scenario sets the mass it runs at
    spec = {"variant": variant, "scenario": data, "parameters": parameters, "step": h}
    return RunSpec(run_id(spec), variant, values, data, scenario.source, h)
