"""The model file's flexible links and joint spring-dampers (read into plain model data).

Two parts of the format (``docs/model-format.md``, "Flexible links" and
"Joint spring-dampers"):

* ``[[springs]]`` — a spring-damper on one joint coordinate of the machine,
  ``{ name, coordinate, stiffness, damping }`` with optional ``offset`` and
  ``preload`` (:class:`~.model.JointSpring`);
* ``segments = n`` on a body whose inertia is a section prism, with ``E``
  (and for ``flex = "3d"`` also ``G``) in its section: the body becomes ``n + 1``
  rigid finite elements joined by ``n`` (or ``3n``) spring-dampers
  (:mod:`cranegen.model.flexible` states the division and the stiffness).

Each function takes the file's :class:`~.fields.FileContext`: its checks
make every mistake the same one line naming file, field and what is allowed,
and its ``seen`` keeps the sections' materials, the links in segments and
their springs for the sections read later (points, supports and child bodies
on a segmented link, the ``[[springs]]`` list).
"""

from __future__ import annotations

from fractions import Fraction

from .. import flexible
from ..elements import Body, Joint, JointSpring, Parameter
from .fields import FileContext
from .inertia_sections import read_inertia


def _exact(x) -> Fraction:
    """A model number as the exact rational its decimal repr names (as :func:`.transforms.exact` reads it)."""
    return Fraction(repr(float(x)))



#: body keys that only a segmented link has
SEGMENT_KEYS = ("segments", "flex", "segment_damping")


def read_material(ctx: FileContext, entry: dict, field: str, shape: str, dims: dict) -> None:
    """``E`` and ``G`` (Pa) of a section, and its torsion constant, for links in segments."""
    if "G" in entry and "E" not in entry:
        ctx.fail(f"{field}.G", "G without E (allowed: E alone, or E and G, in Pa)")
    if "E" not in entry:
        return
    E = float(ctx.number(entry["E"], f"{field}.E", positive=True))
    G = float(ctx.number(entry["G"], f"{field}.G", positive=True)) if "G" in entry else None
    if G is not None and not G < E:
        # an isotropic solid has G = E / (2 (1 + ν)) with ν > -1 ... 0.5: G < E for every ν > -0.5
        ctx.fail(f"{field}.G", f"G = {G:g} Pa is not below E = {E:g} Pa (allowed: 0 < G < E, "
                               f"G = E/(2(1+nu)) for an isotropic material)")
    ctx.seen.materials[field.split(".", 1)[1]] = {"E": E, "G": G, "J_t": flexible.torsion_constant(shape, dims)}


def segment_link(ctx: FileContext, name, label, parent, B, joints, entry, where, params, secs):
    """The rigid elements of link ``name`` and their parameters: ``(bodies, parameters)``."""
    n = entry["segments"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        ctx.fail(f"{where}.segments", f"expected a whole number of parts >= 1, got {n!r} "
                                      f"(allowed: 1, 2, ...; leave segments out for a rigid link)")
    flex = entry.get("flex", "plane")
    if flex not in flexible.FLEX_KINDS:
        ctx.fail(f"{where}.flex", f"unknown flex {flex!r} (allowed: {', '.join(flexible.FLEX_KINDS)})")
    beta = float(ctx.number(entry.get("segment_damping", 0.0), f"{where}.segment_damping", nonnegative=True))
    inertia = entry.get("inertia")
    if not isinstance(inertia, dict) or "section" not in inertia:
        ctx.fail(f"{where}.segments", "a link in segments needs inertia = { section = ..., length = ..., "
                                      "axis = ..., in_plane = ... } (its mass, stiffness and length)")
    # the whole link's checks (section known, length > 0, axes): the rigid reading does them
    read_inertia(ctx, inertia, f"{where}.inertia", name, label, params, secs, joints)
    sec = inertia["section"]
    if sec not in ctx.seen.materials:
        ctx.fail(f"sections.{sec}", f"link {name!r} is in segments but its section gives no E "
                                    f"(allowed: E = Young's modulus in Pa, and G for flex = \"3d\")")
    mat = ctx.seen.materials[sec]
    if flex == "3d" and mat["G"] is None:
        ctx.fail(f"sections.{sec}", f"link {name!r} has flex = \"3d\" (torsion) but its section gives no G "
                                    f"(allowed: G = shear modulus in Pa)")
    axis, in_plane = inertia["axis"], inertia["in_plane"]
    a, u = "xyz".index(axis), "xyz".index(in_plane)
    v = 3 - a - u
    section, _density = secs[sec]
    div = flexible.Division(float(inertia["length"]), n)
    ctx.seen.segmented[name] = (div, a)
    bodies, extra = [], []
    starts = div.exact_starts
    for k, length in enumerate(div.lengths):
        ename = flexible.element_name(name, k)
        elabel = f"{label}, element {k} of {n}"
        ent = dict(inertia, length=length)
        ein, eparams = read_inertia(ctx, ent, f"{where}.inertia", ename, elabel, params, secs, joints)
        extra += eparams
        if k == 0:
            bodies.append(Body(ename, elabel, parent, B, joints, ein))
            continue
        shift = [0.0, 0.0, 0.0]
        shift[a] = float(starts[k] - starts[k - 1])
        ejoints = []
        for role, coord in flexible.joint_names(name, k, flex):
            about = {"bend": v, "sway": u, "twist": a}[role]
            ejoints.append(Joint(f"R{'xyz'[about]}", coord, 0.0, "rad"))
        bodies.append(Body(ename, elabel, bodies[-1].name, (("Tr", *shift),), tuple(ejoints), ein))
    part = div.part
    J = {"bend": section.J_u, "sway": section.J_v, "twist": mat["J_t"]}
    modulus = {"bend": mat["E"], "sway": mat["E"], "twist": mat["G"]}
    what = {"bend": f"bending about {'xyz'[v]} (in the link's plane): E J_u / (L/n)",
            "sway": f"bending about {'xyz'[u]} (out of the plane): E J_v / (L/n)",
            "twist": f"torsion about {axis}: G J_t / (L/n)"}
    for role, _c in flexible.joint_names(name, 1, flex):
        k_val = modulus[role] * J[role] / part
        extra.append(Parameter(f"{name}_k_{role}", k_val, "N*m/rad",
                               f"stiffness of each spring of the {label}, {what[role]}"))
        extra.append(Parameter(f"{name}_c_{role}", beta * k_val, "N*m*s/rad",
                               f"damping of each spring of the {label}: {beta:g} s x its stiffness"))
    for k in range(1, n + 1):
        for role, coord in flexible.joint_names(name, k, flex):
            ctx.seen.segment_springs.append(JointSpring(coord, coord, f"{name}_k_{role}", f"{name}_c_{role}"))
    for p in extra:
        if p.name in params:
            ctx.fail(where, f"the segments define parameter {p.name!r}, which [parameters] already has "
                            f"(allowed: distinct names)")
    return bodies, extra


def on_segment(ctx: FileContext, body: str, position, field: str, what: str):
    """``(element, position)`` of a position given in the frame of link ``body`` (unchanged if rigid).

    The element is the one holding the axial coordinate of ``position``,
    which must then be a number; the position becomes relative to that
    element's start.
    """
    if body not in ctx.seen.segmented:  # an extension's loads are read with no machine seen: none
        return body, position
    div, a = ctx.seen.segmented[body]
    s = position[a]
    if isinstance(s, str):
        ctx.fail(field, f"{s!r}: link {body!r} is in segments, so the position of a {what} along its "
                        f"{'xyz'[a]} axis must be a number (allowed: a number in m)")
    k = div.element_at(float(s))
    out = list(position)
    out[a] = float(_exact(s) - div.exact_starts[k])
    out[a] = int(out[a]) if out[a] == 0 else out[a]
    return flexible.element_name(body, k), tuple(out)


def child_on_segment(ctx: FileContext, parent: str, B: tuple, field: str):
    """``(parent element, B)`` of a body whose parent is a link in segments."""
    if parent not in ctx.seen.segmented:
        return parent, B
    if B and B[0][0] == "Tr":
        element, pos = on_segment(ctx, parent, B[0][1:], f"{field}.B[0]", "child body")
        return element, (("Tr", *pos),) + tuple(B[1:])
    return flexible.element_name(parent, 0), B  # no translation first: the body starts at the link's origin


def read_joint_springs(ctx: FileContext, entries, bodies: list[Body], names, values: dict) -> list[JointSpring]:
    """``[[springs]]`` on the machine's coordinates (stiffness and damping >= 0 at the defaults), then the
    springs of the links in segments; every name once."""
    coords = [j.coordinate for b in bodies for j in b.joints]
    out = []
    for i, entry in enumerate(ctx.array(entries, "springs")):
        where = f"springs[{i}]"
        ctx.keys(entry, where, ("name", "coordinate", "stiffness", "damping"), ("offset", "preload"))
        name = ctx.name(entry["name"], f"{where}.name")
        ctx.known(entry["coordinate"], coords, f"{where}.coordinate", "coordinate",
                  f"the machine's coordinates {', '.join(coords)}")
        for key, unit in (("stiffness", "N/m or N*m/rad"), ("damping", "N*s/m or N*m*s/rad")):
            ref = entry[key]
            ctx.known(ref, names, f"{where}.{key}", "parameter", f"the name of a parameter, {unit}")
            if values[ref] < 0:
                ctx.fail(f"{where}.{key}", f"parameter {ref!r} is {values[ref]:g} at its default "
                                           f"(allowed: >= 0)")
        extras = []
        for key in ("offset", "preload"):
            v = ctx.expression(entry.get(key, 0), f"{where}.{key}", names)
            ctx.value(v, values, f"{where}.{key}")
            extras.append(v)
        out.append(JointSpring(name, entry["coordinate"], entry["stiffness"], entry["damping"], *extras))
    every = out + ctx.seen.segment_springs
    ctx.unique([s.name for s in every], "springs", "spring")
    return every
