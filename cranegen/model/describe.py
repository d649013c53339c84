"""Stage 1 — describe a model as plain, JSON-ready data.

The description is what a person reads (``cranegen describe``) and what
another engine can rebuild the model from (the MuJoCo benchmark peer does):
the kinematic tree with every constant transform as a 4×4 matrix, joint
types and axes, mass properties (mass, centre of mass, inertia about the
centre of mass, pseudo-inertia), supports, ropes, cut joints, drives,
parameters and phases.  Numbers are evaluated at the parameter defaults.
"""

from __future__ import annotations

import hashlib
import json
import math
from fractions import Fraction

from . import expressions
from .inertia import pseudo_inertia
from .elements import Model

# The numbers of the description are exact where the model's are: a constant transform of numbers and
# rotations by multiples of 90° is a product of rationals and 0, ±1, computed here in Fractions and rounded
# once to the nearest float — what SymPy's exact arithmetic gives, bit for bit (the fingerprint of every
# generated module is a hash of this description).  An entry written as an expression in parameter names,
# or a rotation by another angle, takes SymPy's route (imported then, not before): a light command such as
# `cranegen describe` of the paper's crane never loads SymPy.


_SUPPORT_LAW = {
    "two-sided": "F = -K (p(q) - p(0)) - C dp/dt along inertial x, y, z",
    "one-sided": "F_z = max(0, K_z c + C_z dc/dt) while c = z(0) - z(q) > 0, else 0; F_x = F_y = 0",
}

def _evaluator(model: Model):
    defaults = {p.name: p.default for p in model.parameters}
    values = None

    def value(x) -> float:
        nonlocal values
        if not isinstance(x, str):
            return float(x)
        try:
            return expressions.at_defaults(x, defaults)
        except expressions.NeedsSymPy:
            import sympy as sp

            if values is None:
                values = {name: sp.Float(v, 17) for name, v in defaults.items()}
            return float(sp.parse_expr(x, local_dict=values))

    return value


def _fraction(x) -> Fraction:
    """A model number exactly as :func:`cranegen.model.transforms.exact` reads it (its decimal repr)."""
    f = float(x)
    return Fraction(int(f)) if f.is_integer() else Fraction(repr(f))


_QUARTER = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}  # (cos, sin) of k·90°


def _exact_constant(ops, value=None) -> list[list[float]] | None:
    """``B`` of numbers and quarter turns as floats (exact, rounded once), or None if it needs SymPy.

    A lone translation may hold expressions (``[["Tr", 0, 0, "hang_depth - 23/200"]]``): each entry is then
    the expression's value at the defaults alone, which is what SymPy's route gives bit for bit (a 60-bit
    Float of that double, added to nothing).
    """
    B = [[Fraction(int(i == j)) for j in range(4)] for i in range(4)]
    if value is not None and len(ops) == 1 and ops[0][0] == "Tr" and any(isinstance(v, str) for v in ops[0][1:]):
        for i in range(3):
            x = ops[0][1 + i]
            B[i][3] = Fraction(value(x)) if isinstance(x, str) else _fraction(x)
        return [[float(x) for x in row] for row in B]
    for op in ops:
        if any(isinstance(v, str) for v in op[1:]):
            return None
        T = [[Fraction(int(i == j)) for j in range(4)] for i in range(4)]
        if op[0] == "Tr":
            for i in range(3):
                T[i][3] = _fraction(op[1 + i])
        else:
            turns = _fraction(op[1]) / 90
            if turns.denominator != 1:
                return None
            c, s = _QUARTER[turns.numerator % 4]
            i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[op[0][1].lower()]
            T[i][i], T[j][j], T[i][j], T[j][i] = Fraction(c), Fraction(c), Fraction(-s), Fraction(s)
        B = [[sum(B[i][k] * T[k][j] for k in range(4)) for j in range(4)] for i in range(4)]
    return [[float(x) for x in row] for row in B]


def _constant(ops, value) -> list[list[float]]:
    """``B`` as floats: exactly (:func:`_exact_constant`), or by SymPy with expressions at the defaults."""
    exact_B = _exact_constant(ops, value)
    if exact_B is not None:
        return exact_B
    import sympy as sp

    from .transforms import constant_transform, exact

    m = constant_transform(ops, lambda x: sp.Float(value(x), 17) if isinstance(x, str) else exact(x))
    return [[float(m[i, j]) for j in range(m.shape[1])] for i in range(m.shape[0])]


_DRIVE_LAW_TEXT = {
    "cycloidal": "cycloidal: s(tau) = tau - sin(2 pi tau)/(2 pi)",
    "harmonic": "harmonic: s(tau) = (1 - cos(pi tau))/2",
    "polynomial5": "polynomial5: s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5",
}

_AXES = {"x": [1.0, 0.0, 0.0], "y": [0.0, 1.0, 0.0], "z": [0.0, 0.0, 1.0]}


def describe(model: Model) -> dict:
    """The model as a JSON-serialisable dict (SI units, defaults applied)."""
    value = _evaluator(model)
    bodies = []
    for b in model.bodies:
        entry = {
            "name": b.name,
            "label": b.label,
            "parent": b.parent,
            "B": _constant(b.constant, value),
            "B_ops": [list(op) for op in b.constant],
            "joints": [
                {"coordinate": j.coordinate, "kind": j.kind, "type": "hinge" if j.kind[0] == "R" else "slide",
                 "axis": _AXES[j.kind[1].lower()], "initial": j.initial, "unit": j.unit}
                for j in b.joints
            ],
        }
        if b.inertia is not None:
            m = value(b.inertia.mass)
            c = [value(v) for v in b.inertia.com]
            Ic = [value(v) for v in b.inertia.principal]
            Pc = [value(v) for v in b.inertia.products]
            H = [[float(h) for h in row] for row in pseudo_inertia(m, c, Ic, Pc)]
            entry.update({
                "mass": m, "com": c,
                "inertia_com": [[float(value(b.inertia.tensor_entry(i, k))) if i != k else Ic[i] for k in range(3)]
                                for i in range(3)],
                "pseudo_inertia": H,
            })
        bodies.append(entry)
    lookup = {p.name: p for p in model.parameters}
    return {
        "model": model.name,
        "variant": model.variant,
        "variant_label": model.variant_label,
        "units": "SI (m, kg, s, N, rad)",
        "default_step": model.default_step,
        "formalism": "joint coordinates, homogeneous transforms T_i = T_parent * B_i * D(q); "
                     "base and rigid load: Tr(x,y,z)*Rz(psi)*Ry(theta)*Rx(phi)",
        "gravity": [0.0, 0.0, -lookup["gravity"].default],
        "coordinates": model.coordinates,
        "crane_coordinates": model.crane_coordinates,
        "load_coordinates": model.load_coordinates,
        "initial_guess": model.initial_guess,
        "neutral_coordinates": list(model.neutral_coordinates),
        "bodies": bodies,
        "points": [{"name": p.name, "body": p.body, "position": [value(v) for v in p.position]}
                   for p in model.points],
        "cut_joints": [{"name": c.name, "point_a": c.point_a, "point_b": c.point_b, "frame": c.frame,
                        "components": list(c.components)} for c in model.cut_joints],
        "drives": [{"name": d.name, "coordinate": d.coordinate, "phase": d.phase, "unit": d.unit,
                    "start": lookup[f"{d.name}_start"].default, "end": lookup[f"{d.name}_end"].default,
                    "t_start": lookup[f"{d.name}_t_start"].default, "t_end": lookup[f"{d.name}_t_end"].default,
                    "label": d.label, "key": d.key, "display_unit": d.display_unit,
                    "display_factor": d.display_factor, "display_start": d.display_start,
                    "display_end": d.display_end, "limits": list(d.limits) if d.limits else None}
                   for d in model.drives],
        "drive_law": _DRIVE_LAW_TEXT[model.drive_laws[int(round(lookup["drive_law"].default))]],
        "drive_window": "[t_start, t_end): the start value before, the end value from t_end on",
        "drive_laws": list(model.drive_laws),
        "supports": [{"name": s.name, "body": s.body, "position": list(s.position),
                      "stiffness": [lookup[k].default if k else 0.0 for k in s.stiffness],
                      "damping": [lookup[c].default if c else 0.0 for c in s.damping],
                      "law": _SUPPORT_LAW[s.contact],
                      # named only where it is not the spec's, so a two-sided model's fingerprint stays as it was
                      **({"contact": s.contact} if s.one_sided else {})} for s in model.supports],
        "ropes": [{"name": r.name, "point_a": r.point_a, "point_b": r.point_b,
                   "EA": lookup[r.axial_stiffness].default, "damping": lookup[r.damping].default,
                   "length": value(r.length),
                   "stiffness": lookup[r.axial_stiffness].default / value(r.length),
                   "law": "tension only: N = k (l - l0) + c dl/dt while l > l0 and N > 0, else 0"}
                  | (_winch(r, value) if r.winch is not None else {})
                  for r in model.ropes],
        "parameters": [{"name": p.name, "default": p.default, "unit": p.unit, "description": p.description}
                       for p in model.parameters],
        "phases": [{"name": ph.name, "start": ph.start, "end": ph.end} for ph in model.phases],
    } | _joint_springs(model, lookup, value) | _wind(model, value)


def _wind(model: Model, value) -> dict:
    """The load's drag, only in the description of a load that declares wind."""
    if model.wind is None:
        return {}
    return {"wind": {"body": model.load_body, "shape": model.wind.shape,
                     "dims": [value(d) for d in model.wind.dims],
                     "law": "F = 1/2 rho C_d A |v_rel| v_rel at the centre of mass, v_rel = wind - v"}}


def _joint_springs(model: Model, lookup: dict, value) -> dict:
    """The joint spring-dampers, only in the description of a model that has them (the others' is as before)."""
    if not model.joint_springs:
        return {}
    return {"joint_springs": [
        {"name": s.name, "coordinate": s.coordinate, "stiffness": lookup[s.stiffness].default,
         "damping": lookup[s.damping].default, "offset": value(s.offset), "preload": value(s.preload),
         "law": "Q = F0 - k (q - q0) - c dq/dt on the coordinate"} for s in model.joint_springs]}


def _winch(rope, value) -> dict:
    """The keys a rope on a winch adds (a rope without one is described as before)."""
    return {"winch": {"coordinate": rope.winch.coordinate, "radius": value(rope.winch.radius)},
            "law": f"tension only, on a winch: l0 = length - radius * {rope.winch.coordinate}, k = EA/l0, "
                   f"N = k (l - l0) + c d(l - l0)/dt while l > l0 and N > 0, else 0; "
                   f"length and stiffness are at {rope.winch.coordinate} = 0"}


def fingerprint(description: dict) -> str:
    """sha256 of the canonical JSON of a description (sorted keys)."""
    text = json.dumps(description, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def format_text(d: dict) -> str:
    """A human-readable rendering of :func:`describe`."""
    lines = [f"cranegen model, load variant {d['variant']!r} ({d['units']})", d["formalism"], ""]
    lines.append("Kinematic tree:")
    for b in d["bodies"]:
        joints = ", ".join(f"{j['kind']}({j['coordinate']})" for j in b["joints"]) or "fixed"
        lines.append(f"  {b['name']:<12} parent {b['parent']:<12} B = {b['B_ops'] or 'I'}; joints: {joints}")
        if "mass" in b:
            ic = [b["inertia_com"][i][i] for i in range(3)]
            lines.append(f"  {'':<12} mass {b['mass']:.2f} kg, com {_vec(b['com'])} m, "
                         f"I_com diag {_vec(ic, '.4g')} kg*m^2")
    lines.append("")
    lines.append("Points:")
    for p in d["points"]:
        lines.append(f"  {p['name']:<16} in {p['body']:<12} at {_vec(p['position'])} m")
    lines.append("Cut joints:")
    for c in d["cut_joints"]:
        comps = "".join("xyz"[i] for i in c["components"])
        lines.append(f"  {c['name']}: {c['point_a']} == {c['point_b']}, components {comps} in frame {c['frame']}")
    lines.append("Drives:")
    for dr in d["drives"]:
        lines.append(f"  {dr['name']} {dr['coordinate']:<5} {dr['phase']:<12} {dr['start']:.4f} -> {dr['end']:.4f} "
                     f"{dr['unit']} over [{dr['t_start']}, {dr['t_end']}] s")
    lines.append("Supports:")
    for s in d["supports"]:
        lines.append(f"  {s['name']:<11} at {_vec(s['position'])} m, k {_vec(s['stiffness'], '.3g')} N/m, "
                     f"c {_vec(s['damping'], '.3g')} N*s/m" + (", one-sided (pushes only)" if s.get("contact") == "one-sided" else ""))
    lines.append("Ropes:")
    for r in d["ropes"]:
        winch = (f", on winch {r['winch']['coordinate']} (radius {r['winch']['radius']:g} m: l0 at "
                 f"{r['winch']['coordinate']} = 0)" if "winch" in r else "")
        lines.append(f"  {r['name']:<6} {r['point_a']} -> {r['point_b']}, l0 {r['length']:.4f} m, "
                     f"EA {r['EA']:.3g} N (k {r['stiffness']:.4g} N/m), c {r['damping']:.3g} N*s/m, tension only"
                     + winch)
    lines.append(f"Parameters: {len(d['parameters'])} (see --json for all)")
    return "\n".join(lines)


def _vec(v, fmt=".4f") -> str:
    return "(" + ", ".join(format(x, fmt) if not math.isnan(x) else "nan" for x in v) + ")"
