"""The machine's sections of a model file, each read and checked into the model's vocabulary.

``[sections]``, ``[parameters]``, ``[phases]``, ``[points]``,
``[[cut_joints]]``, ``[[drives]]``, ``[[supports]]``: one reader function per
section, each given the file's :class:`~.fields.FileContext`;
``[[bodies]]`` are read by :mod:`.body_sections`, the flexible links and
``[[springs]]`` by :mod:`.flex_sections`.  :func:`read_machine` composes
them in the order the checks need (the parameters and bodies before the
points, the drives and the springs that name them).  The loads:
:mod:`.load_sections`; the whole file: :mod:`.reader`.
"""

from __future__ import annotations

import keyword

from ...errors import did_you_mean
from .. import expressions, sections
from ..elements import Body, CutJoint, Drive, Parameter, Phase, Point, Support
from .body_sections import check_expressions_late, read_bodies
from .fields import (REQUIRED_MACHINE_PARAMETERS, SECTION_INERTIA, SECTION_SHAPES, STROKE_UNITS, FileContext,
                     _kind, _known, _why)
from .flex_sections import on_segment, read_joint_springs, read_material
from .inertia_sections import check_inertia_values


#: the contact laws of a support: pushes and pulls (the spec's), or a pad that only pushes (issue 31)
SUPPORT_CONTACTS = ("two-sided", "one-sided")


def read_machine(ctx: FileContext, data: dict) -> dict:
    """The machine of a model file's table ``data``: its sections read in order and checked across.

    Returns the model's pieces by name: ``bodies``, ``points``, ``cut_joints``, ``drives``, ``supports``,
    ``phases``, ``parameters`` (the file's, the section inertias' and the drives', in that order) and
    ``joint_springs``.
    """
    ctx.begin_machine()  # a base file's machine may be read twice (extends)
    secs = read_sections(ctx, data.get("sections", {}))
    params, placed = read_parameters(ctx, data["parameters"], "parameters")
    phases = read_phases(ctx, data["phases"])
    bodies, section_params = read_bodies(ctx, data["bodies"], params, secs, "bodies", set())
    ordered = _ordered_parameters(ctx, placed, section_params)
    names = {p.name for p in ordered}
    values = {p.name: p.default for p in ordered}
    for req in REQUIRED_MACHINE_PARAMETERS:
        if req not in names:
            ctx.fail("parameters", f"missing parameter {req!r} (the generated code needs "
                                   f"{', '.join(REQUIRED_MACHINE_PARAMETERS)})")
    check_expressions_late(ctx, bodies, names, "bodies")
    check_inertia_values(ctx, bodies, values, "bodies")
    coords = _coordinates(ctx, bodies, names)
    body_names = [b.name for b in bodies]
    points = read_points(ctx, data.get("points", {}), "points", body_names, names)
    ctx.values_at_defaults(bodies, points, values, "bodies", "points")
    cut_joints = read_cut_joints(ctx, data.get("cut_joints", []), points, bodies)
    drives, drive_params = read_drives(ctx, data.get("drives", []), bodies, phases)
    _check_constrained(ctx, drives, cut_joints)
    _check_drive_parameters(ctx, drives, drive_params, names, coords)
    supports = read_supports(ctx, data.get("supports", []), body_names, names)
    springs = read_joint_springs(ctx, data.get("springs", []), bodies, names, values)
    return {"bodies": bodies, "points": points, "cut_joints": cut_joints, "drives": drives,
            "supports": supports, "phases": phases, "parameters": ordered + drive_params,
            "joint_springs": springs}


def _ordered_parameters(ctx: FileContext, placed: list, section_params: dict) -> list[Parameter]:
    """The machine's parameters in order: a body's section parameters where [parameters] places them
    (``<body> = "section inertia"``), else after the file's own."""
    ordered: list[Parameter] = []
    with_section = list(section_params)  # before the placed ones are taken out
    for item in placed:
        if isinstance(item, Parameter):
            ordered.append(item)
        else:
            if item not in section_params:
                ctx.fail(f"parameters.{item}", f"{SECTION_INERTIA!r} names no body with a section inertia "
                                               f"(bodies with one: {', '.join(with_section) or 'none'})")
            ordered += section_params.pop(item)
    for rest in section_params.values():
        ordered += rest
    return ordered


def _coordinates(ctx: FileContext, bodies: list[Body], names) -> list[str]:
    """The machine's joint coordinates, each named once and never like a parameter."""
    coords = [j.coordinate for b in bodies for j in b.joints]
    ctx.unique(coords, "bodies", "coordinate")
    for c in coords:
        if c in names:
            ctx.fail("bodies", f"coordinate {c!r} has the name of a parameter (allowed: distinct names)")
    return coords


def _check_constrained(ctx: FileContext, drives: list[Drive], cut_joints: list[CutJoint]) -> None:
    """The machine has a drive or a cut joint: something for the constraint equations Phi = 0 to say."""
    if not drives and not cut_joints:
        # the generated code solves for the constraint forces of Phi = 0; with no drive and no cut
        # joint there is no Phi (a free machine would also leave the statics with no unique answer)
        ctx.fail("drives", "the machine has no drive and no cut joint, so nothing constrains it "
                           "(allowed: at least one [[drives]] entry or one [[cut_joints]] entry; hold a "
                           "joint still with a drive whose stroke is [0.0, 0.0])")


def _check_drive_parameters(ctx: FileContext, drives: list[Drive], drive_params: list[Parameter], names,
                            coords: list[str]) -> None:
    """The parameters a drive defines are named like no parameter and no coordinate of the machine."""
    for k, p in enumerate(drive_params):  # four per drive: <name>_start, _end, _t_start, _t_end
        if p.name in names or p.name in coords:
            ctx.fail(f"drives[{k // 4}].name", f"drive {drives[k // 4].name!r} defines parameter {p.name!r}, "
                                               f"which the machine already has as a "
                                               f"{'parameter' if p.name in names else 'coordinate'} "
                                               f"(allowed: distinct names)")


def read_sections(ctx: FileContext, table) -> dict:
    """``[sections]``: each name's cross-section (:mod:`cranegen.model.sections`) and density (kg/m^3), and
    its material for links in segments (:func:`.flex_sections.read_material`)."""
    out = {}
    for name, entry in ctx.mapping(table, "sections").items():
        field = f"sections.{name}"
        shape = ctx.keys(entry, field, ("shape",), ("b", "h", "t", "d", "density", "E", "G"))["shape"]
        if not _known(shape, SECTION_SHAPES):
            ctx.fail(f"{field}.shape", f"unknown shape {shape!r}{did_you_mean(shape, SECTION_SHAPES)} "
                                       f"(allowed: {', '.join(SECTION_SHAPES)})")
        dims = SECTION_SHAPES[shape]
        ctx.keys(entry, field, ("shape",) + dims, ("density", "E", "G"))
        values = [ctx.number(entry[k], f"{field}.{k}", positive=True) for k in dims]
        if "t" in dims and shape == "rhs" and 2 * entry["t"] >= min(entry["b"], entry["h"]):
            ctx.fail(f"{field}.t", f"wall {entry['t']:g} m is too thick for {entry['b']:g} x {entry['h']:g} m "
                                   f"(allowed: t < min(b, h)/2)")
        if shape == "chs" and 2 * entry["t"] >= entry["d"]:
            ctx.fail(f"{field}.t", f"wall {entry['t']:g} m is too thick for d = {entry['d']:g} m "
                                   f"(allowed: t < d/2)")
        density = ctx.number(entry.get("density", sections.STEEL_DENSITY), f"{field}.density", positive=True)
        out[name] = (getattr(sections, shape)(*values), float(density))
        read_material(ctx, entry, field, shape, dict(zip(dims, values)))
    return out


def read_parameters(ctx: FileContext, table, field: str, taken=()) -> tuple[dict, list]:
    """Parameters in file order; ``placed`` also holds the names of bodies placed by 'section inertia'."""
    params: dict[str, Parameter] = {}
    placed: list = []
    for name, entry in ctx.mapping(table, field).items():
        where = f"{field}.{name}"
        if entry == SECTION_INERTIA:
            placed.append(name)
            continue
        ctx.name(name, where)
        if keyword.iskeyword(name):  # expressions are read as Python arithmetic
            ctx.fail(where, f"{name!r} is a Python keyword and cannot appear in an expression (allowed: "
                            f"another name, e.g. {name + '_'!r})")
        if name in taken:
            ctx.fail(where, f"duplicate parameter name {name!r} (the machine has it)")
        if not isinstance(entry, dict):
            ctx.fail(where, f"expected a table {{ default = ..., unit = \"...\" }} or {SECTION_INERTIA!r}, "
                            f"got {_kind(entry)} {entry!r}")
        if "unit" not in entry:
            ctx.fail(f"{where}.unit", "missing: every parameter needs its unit (SI, e.g. \"kg\", \"N/m\", "
                                      "\"-\" for a pure number)")
        ctx.keys(entry, where, ("default", "unit"), ("description",))
        default = entry["default"]
        if isinstance(default, str):
            try:
                default = expressions.constant(default)
            except expressions.ExpressionError as err:
                ctx.fail(f"{where}.default", str(err))
            except (ArithmeticError, TypeError) as err:  # 10**1000, 0**-1, (-8)**0.5
                ctx.fail(f"{where}.default", f"{entry['default']!r} has no finite real value ({_why(err)})")
        default = float(ctx.number(default, f"{where}.default"))
        unit = ctx.string(entry["unit"], f"{where}.unit")
        if unit == "kg" and default <= 0:
            ctx.fail(f"{where}.default", f"a mass must be > 0 kg, got {default:g}")
        description = entry.get("description", "")
        if not isinstance(description, str):
            ctx.fail(f"{where}.description", f"expected a string, got {_kind(description)}")
        params[name] = Parameter(name, default, unit, description)
        placed.append(params[name])
    return params, placed


def read_phases(ctx: FileContext, table) -> tuple[Phase, ...]:
    """``[phases]``: the named windows ``[start, end]`` (s) of the work cycle, in order, none overlapping."""
    out: list[Phase] = []
    for name, window in ctx.mapping(table, "phases").items():
        where = f"phases.{name}"
        ctx.name(name, where)
        a, b = (ctx.number(v, f"{where}[{i}]", nonnegative=True)
                for i, v in enumerate(ctx.array(window, where, 2)))
        if b <= a:
            ctx.fail(where, f"ends at {b:g} s, not after its start {a:g} s (allowed: [start, end], end > start)")
        if out and a < out[-1].end:
            ctx.fail(where, f"starts at {a:g} s, before {out[-1].name!r} ends at {out[-1].end:g} s "
                            f"(phases are listed in order and must not overlap)")
        out.append(Phase(name, float(a), float(b)))
    if not out:
        ctx.fail("phases", "no phases (allowed: one or more name = [start, end] in s)")
    return tuple(out)


def read_points(ctx: FileContext, table, field: str, bodies, names, default_body: str | None = None) -> list[Point]:
    """Points ``table`` by name: a body (``default_body`` when the table may leave it out) and a position in
    its frame (m, expressions in ``names``), moved onto the element of a link in segments."""
    out = []
    for name, entry in ctx.mapping(table, field).items():
        where = f"{field}.{name}"
        ctx.name(name, where)
        ctx.keys(entry, where, ("position",) if default_body else ("body", "position"),
                 ("body",) if default_body else ())
        body = entry.get("body", default_body)
        if body not in bodies:
            ctx.fail(f"{where}.body", f"unknown body {body!r}{did_you_mean(body, bodies)} "
                                      f"(allowed: {', '.join(bodies)})")
        pos = tuple(ctx.expression(v, f"{where}.position[{i}]", names)
                    for i, v in enumerate(ctx.array(entry["position"], f"{where}.position", 3)))
        body, pos = on_segment(ctx, body, pos, f"{where}.position", "point")
        out.append(Point(name, body, pos))
    return out


def read_cut_joints(ctx: FileContext, entries, points: list[Point], bodies: list[Body]) -> list[CutJoint]:
    """``[[cut_joints]]``: two points on different bodies held together along ``components`` of ``frame``, a
    common ancestor of both bodies."""
    by_point = {p.name: p for p in points}
    parents = {b.name: b.parent for b in bodies}
    out = []
    for i, entry in enumerate(ctx.array(entries, "cut_joints")):
        where = f"cut_joints[{i}]"
        ctx.keys(entry, where, ("name", "points", "frame", "components"))
        name = ctx.name(entry["name"], f"{where}.name")
        pa, pb = ctx.array(entry["points"], f"{where}.points", 2)
        for k, p in enumerate((pa, pb)):
            ctx.known(p, by_point, f"{where}.points[{k}]", "point", f"the machine's points {', '.join(by_point)}")
        ba, bb = by_point[pa].body, by_point[pb].body
        if ba == bb:
            ctx.fail(f"{where}.points", f"both points are on body {ba!r}: a cut joint closes a loop "
                                        f"between two bodies (allowed: points on different bodies)")
        frame = entry["frame"]
        ctx.known(frame, parents, f"{where}.frame", "body", "a common ancestor of the two points' bodies")
        for body in (ba, bb):
            node = body
            while node not in (frame, "world"):
                node = parents[node]
            if node != frame:
                ctx.fail(f"{where}.frame", f"body {body!r} is not below {frame!r} in the tree (allowed: a "
                                           f"common ancestor of {ba!r} and {bb!r})")
        comps = ctx.array(entry["components"], f"{where}.components")
        if not comps or any(c not in ("x", "y", "z") for c in comps) or len(set(comps)) != len(comps):
            ctx.fail(f"{where}.components", f"{comps!r} (allowed: distinct axes among \"x\", \"y\", \"z\")")
        out.append(CutJoint(name, pa, pb, frame, tuple("xyz".index(c) for c in comps)))
    ctx.unique([c.name for c in out], "cut_joints", "cut joint")
    return out


def _rest(ctx: FileContext, value, where: str, phase) -> tuple[float, float]:
    """A drive's ``rest = [before, after]`` (s): still at the start and the end of its phase window."""
    before, after = (float(ctx.number(v, f"{where}[{k}]")) for k, v in enumerate(ctx.array(value, where, 2)))
    length = phase.end - phase.start
    if before < 0 or after < 0 or not before + after < length:
        ctx.fail(where, f"[{before:g}, {after:g}] s leaves no move in the {phase.name} window of {length:g} s "
                        f"(allowed: rests >= 0 adding up to less than the window)")
    return before, after


def read_drives(ctx: FileContext, entries, bodies: list[Body], phases) -> tuple[list[Drive], list[Parameter]]:
    """``[[drives]]``: each drive's coordinate, phase, stroke (in ``stroke_unit``) and limits, and the four
    parameters it defines: ``(drives, parameters)``."""
    joints = {j.coordinate: j for b in bodies for j in b.joints}
    phase = {ph.name: ph for ph in phases}
    out, params = [], []
    for i, entry in enumerate(ctx.array(entries, "drives")):
        where = f"drives[{i}]"
        ctx.keys(entry, where, ("name", "coordinate", "phase", "stroke"),
                 ("label", "key", "stroke_unit", "limits", "rest"))
        name = ctx.name(entry["name"], f"{where}.name")
        coord = entry["coordinate"]
        ctx.known(coord, joints, f"{where}.coordinate", "coordinate",
                  f"the machine's coordinates {', '.join(joints)}")
        ph = entry["phase"]
        ctx.known(ph, phase, f"{where}.phase", "phase", ", ".join(phase))
        si = joints[coord].unit
        unit = entry.get("stroke_unit", si)
        if not _known(unit, STROKE_UNITS[si]):
            ctx.fail(f"{where}.stroke_unit", f"{unit!r} for a coordinate in {si} "
                                             f"(allowed: {', '.join(STROKE_UNITS[si])})")
        factor = STROKE_UNITS[si][unit]
        a, b = (float(ctx.number(v, f"{where}.stroke[{k}]"))
                for k, v in enumerate(ctx.array(entry["stroke"], f"{where}.stroke", 2)))
        limits = None
        if "limits" in entry:
            lo, hi = (float(ctx.number(v, f"{where}.limits[{k}]"))
                      for k, v in enumerate(ctx.array(entry["limits"], f"{where}.limits", 2)))
            if hi <= lo:
                ctx.fail(f"{where}.limits", f"[{lo:g}, {hi:g}] is empty (allowed: [low, high], high > low)")
            for v in (a * factor, b * factor):
                if not lo <= v <= hi:
                    ctx.fail(f"{where}.stroke", f"{v:g} {si} is outside the limits [{lo:g}, {hi:g}] {si}")
            limits = (lo, hi)
        label = ctx.string(entry.get("label", f"drive {name} ({coord})"), f"{where}.label")
        key = ctx.name(entry.get("key", f"{name}_{coord}_{unit}"), f"{where}.key")
        d = Drive(name, coord, ph, si, label, key, unit, factor, a, b, limits)
        out.append(d)
        before, after = _rest(ctx, entry.get("rest", [0.0, 0.0]), f"{where}.rest", phase[ph])
        params += [
            Parameter(f"{name}_start", d.start, si, f"drive {name} ({coord}) value before its phase"),
            Parameter(f"{name}_end", d.end, si, f"drive {name} ({coord}) value after its phase"),
            # the same float sums as a scenario's [motion] makes of the window and the rests
            Parameter(f"{name}_t_start", phase[ph].start + before, "s", f"drive {name} starts moving ({ph})"),
            Parameter(f"{name}_t_end", phase[ph].end - after, "s", f"drive {name} stops moving ({ph})"),
        ]
    ctx.unique([d.name for d in out], "drives", "drive")
    ctx.unique([d.coordinate for d in out], "drives", "driven coordinate")
    ctx.unique([d.key for d in out], "drives", "drive key")
    return out, params


def read_supports(ctx: FileContext, entries, bodies, names) -> list[Support]:
    """``[[supports]]``: a contact point on a body with its stiffness and damping parameters (two-sided:
    three of each, x y z; one-sided: one, z)."""
    out = []
    for i, entry in enumerate(ctx.array(entries, "supports")):
        where = f"supports[{i}]"
        ctx.keys(entry, where, ("name", "body", "position", "stiffness", "damping"), ("contact",))
        name = ctx.name(entry["name"], f"{where}.name")
        body = entry["body"]
        if body not in bodies:
            ctx.fail(f"{where}.body", f"unknown body {body!r}{did_you_mean(body, bodies)}")
        pos = tuple(ctx.number(v, f"{where}.position[{k}]")
                    for k, v in enumerate(ctx.array(entry["position"], f"{where}.position", 3)))
        body, pos = on_segment(ctx, body, pos, f"{where}.position", "support")
        contact = entry.get("contact", "two-sided")
        if contact not in SUPPORT_CONTACTS:
            ctx.fail(f"{where}.contact", f"unknown contact {contact!r} (allowed: {', '.join(SUPPORT_CONTACTS)})")
        refs = [_support_refs(ctx, entry[key], f"{where}.{key}", names, contact, unit)
                for key, unit in (("stiffness", "N/m"), ("damping", "N*s/m"))]
        out.append(Support(name, body, pos, refs[0], refs[1], contact))
    ctx.unique([s.name for s in out], "supports", "support")
    return out


def _support_refs(ctx: FileContext, value, field: str, names, contact: str, unit: str) -> tuple:
    """Three parameter names (x, y, z) of a two-sided support; one (z) of a one-sided pad, stored ``(None, None, z)``."""
    if contact == "one-sided":
        if not isinstance(value, str):
            ctx.fail(field, f"a one-sided support is vertical and friction-free: one parameter name "
                            f"K_z or C_z ({unit}), got {value!r}")
        if not _known(value, names):
            ctx.fail(field, f"undefined parameter {value!r}{did_you_mean(value, names)} "
                            f"(allowed: a parameter name, {unit})")
        return (None, None, value)
    row = ctx.array(value, field, 3)
    for k, v in enumerate(row):
        if not _known(v, names):
            ctx.fail(f"{field}[{k}]", f"undefined parameter {v!r}{did_you_mean(v, names)} "
                                      f"(allowed: a parameter name, N/m or N*s/m)")
    return tuple(row)
