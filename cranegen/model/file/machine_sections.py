"""The machine's sections of a model file, each read and checked into the model's vocabulary.

``[sections]``, ``[parameters]``, ``[phases]``, ``[[bodies]]`` (constant
transforms, joints, inertia), ``[points]``, ``[[cut_joints]]``,
``[[drives]]``, ``[[supports]]``: one method per section of
:class:`MachineSections`, on top of the typed field readers of
:mod:`.fields`.  The loads and the whole file: :mod:`.reader`.
"""

from __future__ import annotations

import keyword
import math

from ...errors import did_you_mean
from .. import expressions, sections
from ..elements import Body, CutJoint, Drive, Inertia, Joint, Parameter, Phase, Point, Support
from .fields import (CONSTANT_OPS, FieldReader, JOINT_KINDS, SECTION_INERTIA, SECTION_SHAPES, STROKE_UNITS,
                           _kind, _known, _why)


#: the contact laws of a support: pushes and pulls (the spec's), or a pad that only pushes (issue 31)
SUPPORT_CONTACTS = ("two-sided", "one-sided")

class MachineSections(FieldReader):
    """The machine's sections of a model file: cross-sections, parameters, phases, bodies and their joints
    and inertia, points, cut joints, drives, supports."""

    def _sections(self, table) -> dict:
        out = {}
        for name, entry in self.mapping(table, "sections").items():
            field = f"sections.{name}"
            shape = self.keys(entry, field, ("shape",), ("b", "h", "t", "d", "density", "E", "G"))["shape"]
            if not _known(shape, SECTION_SHAPES):
                self.fail(f"{field}.shape", f"unknown shape {shape!r}{did_you_mean(shape, SECTION_SHAPES)} "
                                            f"(allowed: {', '.join(SECTION_SHAPES)})")
            dims = SECTION_SHAPES[shape]
            self.keys(entry, field, ("shape",) + dims, ("density", "E", "G"))
            values = [self.number(entry[k], f"{field}.{k}", positive=True) for k in dims]
            if "t" in dims and shape == "rhs" and 2 * entry["t"] >= min(entry["b"], entry["h"]):
                self.fail(f"{field}.t", f"wall {entry['t']:g} m is too thick for {entry['b']:g} x {entry['h']:g} m "
                                        f"(allowed: t < min(b, h)/2)")
            if shape == "chs" and 2 * entry["t"] >= entry["d"]:
                self.fail(f"{field}.t", f"wall {entry['t']:g} m is too thick for d = {entry['d']:g} m "
                                        f"(allowed: t < d/2)")
            density = self.number(entry.get("density", sections.STEEL_DENSITY), f"{field}.density", positive=True)
            out[name] = (getattr(sections, shape)(*values), float(density))
            self._material(entry, field, shape, dict(zip(dims, values)))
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
            self.keys(entry, where, ("name",), ("label", "parent", "B", "joints", "inertia") + self.SEGMENT_KEYS)
            raw.append((where, self.name(entry["name"], f"{where}.name"), entry))
        names = [n for _w, n, _e in raw]
        self.unique(names, field, "body")
        for where, name, _e in raw:
            if name in taken:
                self.fail(f"{where}.name", f"duplicate body name {name!r} (the machine has it)")
        parents = {}
        for k, (where, name, entry) in enumerate(raw):
            parent = entry.get("parent", parent_default)
            if parent is None:
                self.fail(f"{where}.parent", "missing (required: \"world\" or the name of another body)")
            self.string(parent, f"{where}.parent")
            if parent != "world" and parent not in names:
                # a parent must come first, so only the bodies listed before this one may be named
                self.fail(f"{where}.parent", f"unknown parent {parent!r}{did_you_mean(parent, names)} "
                                             f"(allowed: {', '.join(['world'] + names[:k])})")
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
            parent, B = self._child_on_segment(parents[name], B, where)
            joints = self._joints(entry.get("joints", []), f"{where}.joints")
            if "segments" in entry:  # a flexible link: n + 1 rigid elements (spec/flexible.py)
                elements, section_params[name] = self._segment_link(name, label, parent, B, joints, entry, where,
                                                                    params, secs)
                bodies += elements
                continue
            for key in self.SEGMENT_KEYS[1:]:
                if key in entry:
                    self.fail(f"{where}.{key}", "only for a link in segments (allowed: with segments = n)")
            inertia, extra = None, []
            if "inertia" in entry:
                inertia, extra = self._inertia(entry["inertia"], f"{where}.inertia", name, label, params, secs,
                                               joints)
            if extra:
                section_params[name] = extra
            bodies.append(Body(name, label, parent, B, joints, inertia))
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
                self.fail(f"{where}.kind", f"unknown joint kind {kind!r}{did_you_mean(kind, JOINT_KINDS)} "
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
                self.fail(f"{field}.section", f"unknown section {sec!r}{did_you_mean(sec, secs)} "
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
        self.keys(entry, field, ("mass",), ("com", "principal", "products"))
        mass = entry["mass"]
        com = tuple(self.array(entry.get("com", [0, 0, 0]), f"{field}.com", 3))
        principal = tuple(self.array(entry.get("principal", [0, 0, 0]), f"{field}.principal", 3))
        products = tuple(self.array(entry.get("products", [0, 0, 0]), f"{field}.products", 3))
        return Inertia(mass, com, principal, products), []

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
                for k, v in enumerate(b.inertia.products):
                    self.expression(v, f"{where}.inertia.products[{k}]", names)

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
            if b.inertia.has_products:
                P = [self.value(v, values, f"{where}.products[{k}]") for k, v in enumerate(b.inertia.products)]
                self._check_tensor(I, P, b.name, f"{where}.products")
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
    def _check_tensor(self, I: list, P: list, body: str, field: str) -> None:
        """The full central tensor is physical: its principal moments (eigenvalues) are >= 0 and obey the
        triangle inequalities (each is ∫ of a sum of two squared distances, the other two's sum bounds it)."""
        import numpy as np  # only for a model that writes products of inertia

        T = np.array([[I[0], P[0], P[1]], [P[0], I[1], P[2]], [P[1], P[2], I[2]]], dtype=float)
        lam = np.linalg.eigvalsh(T)
        tol = 1e-12 * max(1.0, float(np.max(np.abs(T))))
        if lam[0] < -tol or lam[2] > lam[0] + lam[1] + tol:
            self.fail(field, f"the products {P} kg*m^2 with the moments {I} kg*m^2 of body {body!r} give the "
                             f"principal moments {[float(f'{x:.6g}') for x in lam]} kg*m^2, not a physical inertia "
                             f"(allowed: a tensor whose principal moments are >= 0 and each no more than the sum "
                             f"of the other two)")

    def _points(self, table, field: str, bodies, names, default_body: str | None = None) -> list[Point]:
        out = []
        for name, entry in self.mapping(table, field).items():
            where = f"{field}.{name}"
            self.name(name, where)
            self.keys(entry, where, ("position",) if default_body else ("body", "position"),
                      ("body",) if default_body else ())
            body = entry.get("body", default_body)
            if body not in bodies:
                self.fail(f"{where}.body", f"unknown body {body!r}{did_you_mean(body, bodies)} "
                                           f"(allowed: {', '.join(bodies)})")
            pos = tuple(self.expression(v, f"{where}.position[{i}]", names)
                        for i, v in enumerate(self.array(entry["position"], f"{where}.position", 3)))
            body, pos = self._on_segment(body, pos, f"{where}.position", "point")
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

    def _rest(self, value, where: str, phase) -> tuple[float, float]:
        """A drive's ``rest = [before, after]`` (s): still at the start and the end of its phase window."""
        before, after = (float(self.number(v, f"{where}[{k}]")) for k, v in enumerate(self.array(value, where, 2)))
        length = phase.end - phase.start
        if before < 0 or after < 0 or not before + after < length:
            self.fail(where, f"[{before:g}, {after:g}] s leaves no move in the {phase.name} window of {length:g} s "
                             f"(allowed: rests >= 0 adding up to less than the window)")
        return before, after

    def _drives(self, entries, bodies: list[Body], phases) -> tuple[list[Drive], list[Parameter]]:
        joints = {j.coordinate: j for b in bodies for j in b.joints}
        phase = {ph.name: ph for ph in phases}
        out, params = [], []
        for i, entry in enumerate(self.array(entries, "drives")):
            where = f"drives[{i}]"
            self.keys(entry, where, ("name", "coordinate", "phase", "stroke"),
                      ("label", "key", "stroke_unit", "limits", "rest"))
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
            before, after = self._rest(entry.get("rest", [0.0, 0.0]), f"{where}.rest", phase[ph])
            params += [
                Parameter(f"{name}_start", d.start, si, f"drive {name} ({coord}) value before its phase"),
                Parameter(f"{name}_end", d.end, si, f"drive {name} ({coord}) value after its phase"),
                # the same float sums as a scenario's [motion] makes of the window and the rests
                Parameter(f"{name}_t_start", phase[ph].start + before, "s", f"drive {name} starts moving ({ph})"),
                Parameter(f"{name}_t_end", phase[ph].end - after, "s", f"drive {name} stops moving ({ph})"),
            ]
        self.unique([d.name for d in out], "drives", "drive")
        self.unique([d.coordinate for d in out], "drives", "driven coordinate")
        self.unique([d.key for d in out], "drives", "drive key")
        return out, params

    def _supports(self, entries, bodies, names) -> list[Support]:
        out = []
        for i, entry in enumerate(self.array(entries, "supports")):
            where = f"supports[{i}]"
            self.keys(entry, where, ("name", "body", "position", "stiffness", "damping"), ("contact",))
            name = self.name(entry["name"], f"{where}.name")
            body = entry["body"]
            if body not in bodies:
                self.fail(f"{where}.body", f"unknown body {body!r}{did_you_mean(body, bodies)}")
            pos = tuple(self.number(v, f"{where}.position[{k}]")
                        for k, v in enumerate(self.array(entry["position"], f"{where}.position", 3)))
            body, pos = self._on_segment(body, pos, f"{where}.position", "support")
            contact = entry.get("contact", "two-sided")
            if contact not in SUPPORT_CONTACTS:
                self.fail(f"{where}.contact", f"unknown contact {contact!r} (allowed: {', '.join(SUPPORT_CONTACTS)})")
            refs = [self._support_refs(entry[key], f"{where}.{key}", names, contact, unit)
                    for key, unit in (("stiffness", "N/m"), ("damping", "N*s/m"))]
            out.append(Support(name, body, pos, refs[0], refs[1], contact))
        self.unique([s.name for s in out], "supports", "support")
        return out

    def _support_refs(self, value, field: str, names, contact: str, unit: str) -> tuple:
        """Three parameter names (x, y, z) of a two-sided support; one (z) of a one-sided pad, stored ``(None, None, z)``."""
        if contact == "one-sided":
            if not isinstance(value, str):
                self.fail(field, f"a one-sided support is vertical and friction-free: one parameter name "
                                 f"K_z or C_z ({unit}), got {value!r}")
            if not _known(value, names):
                self.fail(field, f"undefined parameter {value!r}{did_you_mean(value, names)} "
                                 f"(allowed: a parameter name, {unit})")
            return (None, None, value)
        row = self.array(value, field, 3)
        for k, v in enumerate(row):
            if not _known(v, names):
                self.fail(f"{field}[{k}]", f"undefined parameter {v!r}{did_you_mean(v, names)} "
                                           f"(allowed: a parameter name, N/m or N*s/m)")
        return tuple(row)

    # -- loads and variants --------------------------------------------------------------
