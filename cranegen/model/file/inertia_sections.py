"""A body's mass properties in a model file: given, or a prism of a named section; and their checks.

``inertia = { mass, com, principal, products }`` or ``inertia = { section,
length, axis, in_plane }`` (the prism's mass, centre and central moments
become five parameters of the body, :func:`cranegen.model.sections.prism_inertia`).
Once every parameter is known, :func:`check_inertia_values` checks the values
at the defaults: mass > 0, central moments >= 0 and physical.
"""

from __future__ import annotations

from ...errors import did_you_mean
from .. import sections
from ..elements import Body, Inertia, Parameter
from .fields import FileContext, _known


def read_inertia(ctx: FileContext, entry, field: str, body: str, label: str, params: dict, secs: dict, joints):
    """Given mass properties, or a prism of a named section: ``(Inertia, new parameters)``."""
    if isinstance(entry, dict) and "section" in entry:
        ctx.keys(entry, field, ("section", "length", "axis", "in_plane"))
        sec = entry["section"]
        if not _known(sec, secs):
            ctx.fail(f"{field}.section", f"unknown section {sec!r}{did_you_mean(sec, secs)} "
                                         f"(allowed: {', '.join(secs) or 'none defined in [sections]'})")
        length = ctx.number(entry["length"], f"{field}.length", positive=True)
        axis, in_plane = entry["axis"], entry["in_plane"]
        for key, v in (("axis", axis), ("in_plane", in_plane)):
            if v not in ("x", "y", "z"):
                ctx.fail(f"{field}.{key}", f"{v!r} is not an axis (allowed: x, y, z)")
        if axis == in_plane:
            ctx.fail(f"{field}.in_plane", f"must differ from the link axis {axis!r}")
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
                ctx.fail(field, f"the section inertia defines parameter {p.name!r}, which [parameters] "
                                f"already has (allowed: distinct names)")
        a, u = "xyz".index(axis), "xyz".index(in_plane)
        v = 3 - a - u
        com: list = [0, 0, 0]
        com[a] = f"{body}_com"
        moments: list = [None, None, None]
        moments[a], moments[u], moments[v] = f"{body}_I_axial", f"{body}_I_u", f"{body}_I_v"
        return Inertia(f"{body}_mass", tuple(com), tuple(moments)), new
    ctx.keys(entry, field, ("mass",), ("com", "principal", "products"))
    mass = entry["mass"]
    com = tuple(ctx.array(entry.get("com", [0, 0, 0]), f"{field}.com", 3))
    principal = tuple(ctx.array(entry.get("principal", [0, 0, 0]), f"{field}.principal", 3))
    products = tuple(ctx.array(entry.get("products", [0, 0, 0]), f"{field}.products", 3))
    return Inertia(mass, com, principal, products), []


def check_inertia_values(ctx: FileContext, bodies: list[Body], values: dict, field: str, single: bool = False) -> None:
    """Mass > 0; central moments >= 0 and physical (each <= the sum of the others)."""
    for i, b in enumerate(bodies):
        if b.inertia is None:
            continue
        where = f"{field}.inertia" if single else f"{field}[{i}].inertia"
        m = ctx.value(b.inertia.mass, values, f"{where}.mass")
        if not m > 0:
            ctx.fail(f"{where}.mass", f"the mass of body {b.name!r} is {m:g} kg at the defaults "
                                      f"(allowed: > 0)")
        I = [ctx.value(v, values, f"{where}.principal[{k}]") for k, v in enumerate(b.inertia.principal)]
        tol = 1e-12 * max(1.0, *(abs(x) for x in I))
        if min(I) < 0 or any(I[k] > I[(k + 1) % 3] + I[(k + 2) % 3] + tol for k in range(3)):
            ctx.fail(f"{where}.principal", f"the central moments {I} kg*m^2 of body {b.name!r} are not a "
                                           f"positive semi-definite physical inertia (allowed: each >= 0 "
                                           f"and no more than the sum of the other two)")
        if b.inertia.has_products:
            P = [ctx.value(v, values, f"{where}.products[{k}]") for k, v in enumerate(b.inertia.products)]
            _check_tensor(ctx, I, P, b.name, f"{where}.products")
        # a rotation of a body that carries nothing else needs a moment about the joint axis,
        # which passes through the body frame's origin: I_c,a + m (c_b² + c_c²) (parallel axes)
        if any(other.parent == b.name for other in bodies):
            continue
        c = [ctx.value(v, values, f"{where}.com[{k}]") for k, v in enumerate(b.inertia.com)]
        for a in sorted({j.kind[1].lower() for j in b.joints if j.kind[0] == "R"}):
            k = "xyz".index(a)
            about = I[k] + m * sum(c[o] ** 2 for o in range(3) if o != k)
            if not about > 0:
                ctx.fail(f"{where}.principal", f"body {b.name!r} turns about its {a} axis but has no moment "
                                               f"of inertia about it ({about:g} kg*m^2; allowed: > 0, from a "
                                               f"central moment or a centre of mass off the axis)")


def _check_tensor(ctx: FileContext, I: list, P: list, body: str, field: str) -> None:
    """The full central tensor is physical: its principal moments (eigenvalues) are >= 0 and obey the
    triangle inequalities (each is ∫ of a sum of two squared distances, the other two's sum bounds it)."""
    import numpy as np  # only for a model that writes products of inertia

    T = np.array([[I[0], P[0], P[1]], [P[0], I[1], P[2]], [P[1], P[2], I[2]]], dtype=float)
    lam = np.linalg.eigvalsh(T)
    tol = 1e-12 * max(1.0, float(np.max(np.abs(T))))
    if lam[0] < -tol or lam[2] > lam[0] + lam[1] + tol:
        ctx.fail(field, f"the products {P} kg*m^2 with the moments {I} kg*m^2 of body {body!r} give the "
                        f"principal moments {[float(f'{x:.6g}') for x in lam]} kg*m^2, not a physical inertia "
                        f"(allowed: a tensor whose principal moments are >= 0 and each no more than the sum "
                        f"of the other two)")
