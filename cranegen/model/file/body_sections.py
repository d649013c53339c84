"""The machine's ``[[bodies]]`` in a model file: the tree, each body's constant transform and its joints.

:func:`read_bodies` reads a list of bodies (the machine's, or a load's): the
names, the parents (known, listed first, no cycle), ``B`` (a chain of
``["Tr", x, y, z]`` in m and ``["Rx"|"Ry"|"Rz", degrees]``), the joints and the
mass properties (:mod:`.inertia_sections`); a body with ``segments = n``
becomes the rigid elements of :mod:`.flex_sections`.  Expressions in the
bodies are checked against the parameters once all are known
(:func:`check_expressions_late`).
"""

from __future__ import annotations

import math

from ...errors import did_you_mean
from ..elements import Body, Joint
from .fields import CONSTANT_OPS, JOINT_KINDS, FileContext
from .flex_sections import SEGMENT_KEYS, child_on_segment, segment_link
from .inertia_sections import read_inertia


def read_bodies(ctx: FileContext, entries, params: dict, secs: dict, field: str, taken: set,
                parent_default: str | None = None, single: bool = False) -> tuple[list[Body], dict]:
    """Bodies ``entries`` (the machine's, or a load's with ``taken`` its names) in file order, and the section
    parameters of each body with a section inertia: ``(bodies, {body: parameters})``; a parent must be
    listed first, the tree has no cycle; ``single``: one table, errors name ``field`` itself."""
    entries = ctx.array(entries, field)
    raw = []
    for i, entry in enumerate(entries):
        where = field if single else f"{field}[{i}]"  # single: a load's one [loads.<name>.body] table
        ctx.keys(entry, where, ("name",), ("label", "parent", "B", "joints", "inertia") + SEGMENT_KEYS)
        raw.append((where, ctx.name(entry["name"], f"{where}.name"), entry))
    names = [n for _w, n, _e in raw]
    ctx.unique(names, field, "body")
    for where, name, _e in raw:
        if name in taken:
            ctx.fail(f"{where}.name", f"duplicate body name {name!r} (the machine has it)")
    parents = {}
    for k, (where, name, entry) in enumerate(raw):
        parent = entry.get("parent", parent_default)
        if parent is None:
            ctx.fail(f"{where}.parent", "missing (required: \"world\" or the name of another body)")
        ctx.string(parent, f"{where}.parent")
        if parent != "world" and parent not in names:
            # a parent must come first, so only the bodies listed before this one may be named
            ctx.fail(f"{where}.parent", f"unknown parent {parent!r}{did_you_mean(parent, names)} "
                                        f"(allowed: {', '.join(['world'] + names[:k])})")
        parents[name] = parent
    for where, name, _e in raw:  # a cycle never reaches the world
        chain, node = [name], parents[name]
        while node != "world":
            if node in chain:
                loop = chain[chain.index(node):] + [node]
                ctx.fail(f"{where}.parent", f"cycle in the kinematic tree: {' -> '.join(loop)}")
            chain.append(node)
            node = parents[node]
    seen = set()
    bodies, section_params = [], {}
    for where, name, entry in raw:
        if parents[name] != "world" and parents[name] not in seen:
            ctx.fail(f"{where}.parent", f"body {name!r} is listed before its parent {parents[name]!r} "
                                        f"(allowed: parents first)")
        seen.add(name)
        label = ctx.string(entry.get("label", name), f"{where}.label")
        B = _constant(ctx, entry.get("B", []), f"{where}.B")
        parent, B = child_on_segment(ctx, parents[name], B, where)
        joints = _joints(ctx, entry.get("joints", []), f"{where}.joints")
        if "segments" in entry:  # a flexible link: n + 1 rigid elements (spec/flexible.py)
            elements, section_params[name] = segment_link(ctx, name, label, parent, B, joints, entry, where,
                                                          params, secs)
            bodies += elements
            continue
        for key in SEGMENT_KEYS[1:]:
            if key in entry:
                ctx.fail(f"{where}.{key}", "only for a link in segments (allowed: with segments = n)")
        inertia, extra = None, []
        if "inertia" in entry:
            inertia, extra = read_inertia(ctx, entry["inertia"], f"{where}.inertia", name, label, params, secs,
                                          joints)
        if extra:
            section_params[name] = extra
        bodies.append(Body(name, label, parent, B, joints, inertia))
    return bodies, section_params


def _constant(ctx: FileContext, ops, field: str) -> tuple[tuple, ...]:
    """A body's constant transform ``B``: ``["Tr", x, y, z]`` (m) and ``["Rx"|"Ry"|"Rz", degrees]`` entries."""
    out = []
    for i, op in enumerate(ctx.array(ops, field)):
        where = f"{field}[{i}]"
        if not isinstance(op, list) or not op or op[0] not in CONSTANT_OPS:
            ctx.fail(where, f"expected [\"Tr\", x, y, z] (m) or [\"Rx\"|\"Ry\"|\"Rz\", degrees], got {op!r}")
        want = 4 if op[0] == "Tr" else 2
        if len(op) != want:
            ctx.fail(where, f"{op[0]} takes {want - 1} value{'s' if want > 2 else ''}, got {len(op) - 1}")
        # checked against the parameters once they are all known (_check_expressions_late)
        for k, v in enumerate(op[1:], 1):
            if not isinstance(v, str):
                ctx.number(v, f"{where}[{k}]")
        out.append(tuple(op))
    return tuple(out)


def _joints(ctx: FileContext, joints, field: str) -> tuple[Joint, ...]:
    """A body's joints: a list of ``{ kind, coordinate, unit, initial | initial_deg }``, or ``{ free = prefix }``
    for six free coordinates."""
    if isinstance(joints, dict):  # six free coordinates Tr(x,y,z)·Rz(ψ)·Ry(θ)·Rx(φ)
        ctx.keys(joints, field, ("free",), ("position", "angles_deg"))
        prefix = ctx.name(joints["free"], f"{field}.free")
        pos = [ctx.number(v, f"{field}.position[{i}]")
               for i, v in enumerate(ctx.array(joints.get("position", [0.0, 0.0, 0.0]), f"{field}.position", 3))]
        ang = [ctx.number(v, f"{field}.angles_deg[{i}]")
               for i, v in enumerate(ctx.array(joints.get("angles_deg", [0.0, 0.0, 0.0]),
                                              f"{field}.angles_deg", 3))]
        initial = [float(v) for v in pos] + [math.radians(v) for v in ang]
        kinds = ("Tx", "Ty", "Tz", "Rz", "Ry", "Rx")
        suffixes = ("x", "y", "z", "psi", "theta", "phi")
        units = ("m", "m", "m", "rad", "rad", "rad")
        return tuple(Joint(k, f"{prefix}_{s}", v, u) for k, s, v, u in zip(kinds, suffixes, initial, units))
    out = []
    for i, j in enumerate(ctx.array(joints, field)):
        where = f"{field}[{i}]"
        ctx.keys(j, where, ("kind", "coordinate"), ("initial", "initial_deg", "unit"))
        kind = j["kind"]
        if kind not in JOINT_KINDS:
            ctx.fail(f"{where}.kind", f"unknown joint kind {kind!r}{did_you_mean(kind, JOINT_KINDS)} "
                                      f"(allowed: {', '.join(JOINT_KINDS)})")
        si = "rad" if kind[0] == "R" else "m"
        if "unit" not in j:
            ctx.fail(f"{where}.unit", f"missing: the unit of coordinate {j['coordinate']!r} (allowed: {si} "
                                      f"for a {kind} joint)")
        if j["unit"] != si:
            ctx.fail(f"{where}.unit", f"{j['unit']!r} for a {kind} joint (allowed: {si})")
        coord = ctx.name(j["coordinate"], f"{where}.coordinate")
        if "initial" in j and "initial_deg" in j:
            ctx.fail(where, "give initial or initial_deg, not both")
        if "initial_deg" in j:
            if si != "rad":
                ctx.fail(f"{where}.initial_deg", f"a {kind} joint slides (allowed: initial, in m)")
            initial = math.radians(ctx.number(j["initial_deg"], f"{where}.initial_deg"))
        else:
            initial = float(ctx.number(j.get("initial", 0.0), f"{where}.initial"))
        out.append(Joint(kind, coord, initial, si))
    return tuple(out)


def check_expressions_late(ctx: FileContext, bodies: list[Body], names, field: str, single: bool = False) -> None:
    """The expressions in ``bodies`` (B, mass, centre, moments, products) name only parameters ``names``."""
    for i, b in enumerate(bodies):
        where = field if single else f"{field}[{i}]"
        for k, op in enumerate(b.constant):
            for m, v in enumerate(op[1:], 1):
                ctx.expression(v, f"{where}.B[{k}][{m}]", names)
        if b.inertia is not None:
            ctx.expression(b.inertia.mass, f"{where}.inertia.mass", names)
            for k, v in enumerate(b.inertia.com):
                ctx.expression(v, f"{where}.inertia.com[{k}]", names)
            for k, v in enumerate(b.inertia.principal):
                ctx.expression(v, f"{where}.inertia.principal[{k}]", names)
            for k, v in enumerate(b.inertia.products):
                ctx.expression(v, f"{where}.inertia.products[{k}]", names)
