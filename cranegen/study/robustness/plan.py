"""What the robustness study varies and how a varied point becomes each load model's runs.

The uncertain parameters (:data:`UNCERTAIN`, each within ±:data:`SPREAD`), the
load models' lengths that keep every load hanging at one depth
(:func:`lengths`, :func:`variant_point`), and :func:`plan_of_points`: explicit
points ``(key, variant, {name: value})`` as a sweep plan with the key of each
run.  The Sobol study (:mod:`cranegen.study.sensitivity`) builds its design on
these too.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..cycle.hang_depth import scaled_sling_length, sling_reach
from ..cycle.machine import Machine
from ..cycle.scenario import Scenario
from ..sweep.plan import SweepPlan, build_run, classify

#: the assumed numbers varied, where a variant has them (docs/spec.md §3–4).  ``hang_depth``
#: stands for the rope and sling lengths together (see :func:`lengths`).
UNCERTAIN = ("hang_depth", "rope_EA", "rope_damping", "sling_EA", "sling_damping",
             "sphere_radius", "box_size_x", "box_size_y", "box_size_z",
             "outrigger_kxy", "outrigger_kz", "outrigger_cxy", "outrigger_cz",
             "wheel_kxy", "wheel_kz", "wheel_cxy", "wheel_cz")

SPREAD = 0.20  # ±20 % of the default
REFERENCE = "lumped"
TABLES = {2: "E_max", 3: "E_mean", 4: "E_dev"}


@dataclass
class Study:
    """A sweep plan and what each of its keys means: key -> run_id."""

    name: str
    plan: SweepPlan
    ids: dict  # (sample, variant, mass) -> run_id
    machine: Machine  # the machine of the plan's base scenario


def uncertain_parameters(machine: Machine) -> list[str]:
    """The names of :data:`UNCERTAIN` that some variant of ``machine`` has."""
    table = machine.parameter_table()
    return [n for n in UNCERTAIN if n in table or (n == "hang_depth" and "rope_length" in table)]


def lengths(variant: str, values: dict, defaults: dict) -> dict:
    """The rope or sling lengths that hang ``variant``'s centre of mass ``hang_depth`` below the hook.

    The paper's three loads hang their centres equally deep (the lumped rope's
    length, 1.615 m), so the load models are compared at one geometry; an
    uncertain length moves all three together, and a changed load size keeps
    the depth: the lumped rope is the depth, the sphere's rope the depth less
    its radius, and each of the box's slings reaches a top corner,
    ``ℓ = √((D − c/2)² + (a/2)² + (b/2)²)``.  Depth and sizes come from
    ``values`` where sampled, else the defaults (for which these formulas give
    the defaults: 1.615, 1.215 and, scaled to the spec's rounded value, 1.4997 m).
    Other variants keep their lengths.
    """
    geometry = ("hang_depth", "sphere_radius", "box_size_x", "box_size_y", "box_size_z")
    if not any(n in values for n in geometry) or "hang_depth" not in defaults:
        return {}
    get = lambda n: values.get(n, defaults.get(n))  # noqa: E731
    D = get("hang_depth")
    if variant == "lumped":
        return {"rope_length": D}
    if variant == "sphere" and get("sphere_radius") is not None:
        return {"rope_length": D - get("sphere_radius")}
    if variant == "box" and get("box_size_x") is not None:
        # scaled so that the defaults give the model's own sling length exactly (1.4997 m, rounded in the spec)
        return {"sling_length": scaled_sling_length(values, defaults)}
    return {}


def variant_point(variant: str, point: dict, defaults: dict) -> dict:
    """``point`` with ``hang_depth`` turned into ``variant``'s own lengths (unless the machine has
    ``hang_depth`` as a parameter, as the calibrated crane does: its ropes take their lengths from it)."""
    if defaults.get("_hang_is_parameter"):
        # the machine moves its ropes and column with hang_depth itself; the box's slings are set to reach
        # the top corners at the depth and sizes of the point
        out = dict(point)
        if variant == "box" and "sling_length" in defaults and any(
                n in point for n in ("hang_depth", "box_size_x", "box_size_y", "box_size_z")):
            get = lambda n: point.get(n, defaults[n])  # noqa: E731
            out["sling_length"] = sling_reach(get("hang_depth"), get("box_size_x"), get("box_size_y"),
                                              get("box_size_z"), defaults.get("hang_offset", 0.0))
        return out
    out = {k: v for k, v in point.items() if k != "hang_depth"}
    out.update(lengths(variant, point, defaults))
    return out


def parameter_defaults(machine: Machine) -> dict:
    """Every parameter's default (SI) by name, and ``hang_depth``: the machine's, or the lumped rope's
    length where the machine has none (``_hang_is_parameter`` says which)."""
    out = machine.parameter_defaults()
    out["_hang_is_parameter"] = "hang_depth" in out
    if not out["_hang_is_parameter"] and REFERENCE in machine.variants and \
            "rope_length" in machine.module(REFERENCE).PARAMETERS:
        out["hang_depth"] = float(machine.module(REFERENCE).PARAMETERS["rope_length"][0])
    return out


def plan_of_points(name: str, base: Scenario, variants, points) -> Study:
    """A sweep plan of explicit points ``(key, variant, {varied name: value})``."""
    names = []
    for _key, _variant, point in points:
        names += [n for n in point if n not in names]
    quantities = [classify(n, tuple(variants), f"robustness {name}", base.machine) for n in names]
    plan = SweepPlan(Path(f"robustness-{name}"), tuple(variants), base, quantities, [], 0)
    ids, seen = {}, set()
    for key, variant, point in points:
        run = build_run(plan, variant, point)
        plan.expanded += 1
        ids[key] = run.run_id
        if run.run_id not in seen:
            seen.add(run.run_id)
            plan.runs.append(run)
    return Study(name, plan, ids, base.machine)
