"""A model's geometry as plain numbers: what the pictures of the crane draw.

The dynamics need no shapes — only transforms, points and mass properties —
so a model file says nothing about how a body looks.  This module makes a
drawing from what it does say, with no SymPy, at the parameter values of a
run (defaults, then the run's overrides):

* a link with a section inertia (``inertia = { section = ..., length, axis,
  in_plane }``) is the prism of that section: a box ``b × h × L`` for an
  ``rhs``, a cylinder of diameter ``d`` and length ``L`` for a ``chs`` or a
  ``cs``, from the body's origin to ``L`` along ``axis`` (as its inertia is);
* any other body with mass is drawn as the uniform solid of its inertia:
  with mass ``m`` and central principal moments ``I_x, I_y, I_z`` (kg·m²)
  the box of edges ``a_x = √(6 (I_y + I_z − I_x) / m)`` (and cyclically),
  centred on the centre of mass; when the three moments are equal, the
  sphere of radius ``r = √(5 I / (2 m))``; when they are zero, a point
  mass.  A solid box or sphere, such as the paper's loads, is so drawn
  exactly; a cube would be drawn as the sphere of its inertia;
* a massless frame is not drawn;
* a support is a leg from the base's drawn solid down to its point; a rope
  is a straight line between its two points; every point is a named marker.

The result is JSON-ready: the study's kinematics (:mod:`cranegen.study.view.kinematics`)
evaluates ``T_i = T_parent · B_i · D(q_i)`` in numpy from it and a run's
recorded coordinates.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..files import read_toml
from . import expressions
from .elements import Model
from .file.reader import builtin_path, extended_file, read_model_file

_AXIS = {"x": 0, "y": 1, "z": 2}


def _values(model: Model, overrides: dict[str, float] | None) -> dict[str, float]:
    values = {p.name: float(p.default) for p in model.parameters}
    for name, value in (overrides or {}).items():
        if name in values:
            values[name] = float(value)
    return values


def _number(x, values: dict) -> float:
    return expressions.evaluate(x, values) if isinstance(x, str) else float(x)


def _translation(x: float, y: float, z: float) -> list[list[float]]:
    return [[1.0, 0.0, 0.0, x], [0.0, 1.0, 0.0, y], [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]]


def _rotation(axis: str, angle: float) -> list[list[float]]:
    """The homogeneous rotation about a frame axis by ``angle`` (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    if axis == "x":
        r = [[1, 0, 0], [0, c, -s], [0, s, c]]
    elif axis == "y":
        r = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    else:
        r = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    return [[float(v) for v in row] + [0.0] for row in r] + [[0.0, 0.0, 0.0, 1.0]]


def _matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def constant_matrix(ops, values: dict) -> list[list[float]]:
    """``B`` of a body as a 4×4 list: the product of its elementary ops (``Tr`` in m, rotations in degrees)."""
    out = _translation(0.0, 0.0, 0.0)
    for op in ops:
        if op[0] == "Tr":
            step = _translation(*(_number(v, values) for v in op[1:]))
        else:
            step = _rotation(op[0][1].lower(), math.radians(_number(op[1], values)))
        out = _matmul(out, step)
    return out


def _section_links(path: Path) -> dict[str, dict]:
    """Body name -> its section inertia entry with the section itself, read from the file and the one it extends."""
    files = [path]
    base = extended_file(path)
    if base is not None:
        files.insert(0, base)
    sections, links = {}, {}
    for f in files:
        data = read_toml(f, "model file")
        sections.update(data.get("sections", {}))
        for body in data.get("bodies", []):
            inertia = body.get("inertia")
            if isinstance(inertia, dict) and "section" in inertia:
                links[body["name"]] = dict(inertia)
    return {name: entry | {"shape": dict(sections[entry["section"]])} for name, entry in links.items()}


def _prism(link: dict) -> dict:
    """The drawn solid of a section-inertia link: a box or a cylinder from 0 to L along its axis."""
    axis = _AXIS[link["axis"]]
    length = float(link["length"])
    centre = [0.0, 0.0, 0.0]
    centre[axis] = length / 2.0
    section = link["shape"]
    if section["shape"] == "rhs":
        size = [0.0, 0.0, 0.0]
        size[axis] = length
        u = _AXIS[link["in_plane"]]
        size[u] = float(section["b"])
        size[3 - axis - u] = float(section["h"])
        return {"kind": "box", "size": size, "frame": _translation(*centre), "section": link["section"]}
    # a cylinder is drawn along its local z: turn z onto the link's axis
    turn = {0: _rotation("y", math.pi / 2), 1: _rotation("x", -math.pi / 2), 2: _translation(0, 0, 0)}[axis]
    return {"kind": "cylinder", "radius": float(section["d"]) / 2.0, "length": length,
            "frame": _matmul(_translation(*centre), turn), "section": link["section"]}


def _solid_of_inertia(mass: float, com: list[float], moments: list[float]) -> dict:
    """The uniform box (or sphere, or point) with the given mass properties; see the module docstring."""
    frame = _translation(*com)
    scale = max(abs(v) for v in moments)
    if mass <= 0.0 or scale <= 0.0:
        return {"kind": "point", "frame": frame}
    if max(moments) - min(moments) <= 1e-9 * scale:
        return {"kind": "sphere", "radius": math.sqrt(5.0 * moments[0] / (2.0 * mass)), "frame": frame}
    ix, iy, iz = moments
    edges = [6.0 * (iy + iz - ix) / mass, 6.0 * (iz + ix - iy) / mass, 6.0 * (ix + iy - iz) / mass]
    return {"kind": "box", "size": [math.sqrt(max(e, 0.0)) for e in edges], "frame": frame}


def _support_leg(position: list[float], solid: dict | None) -> list[list[float]]:
    """A support's leg in its body's frame: from the bottom of the drawn box (the point above the support,
    clamped into the box's outline) across to above the support and down to it — an outrigger's beam and jack."""
    if solid is None or solid["kind"] != "box":
        return [list(position), list(position)]
    centre = [row[3] for row in solid["frame"][:3]]
    half = [s / 2.0 for s in solid["size"]]
    x = min(max(position[0], centre[0] - half[0]), centre[0] + half[0])
    y = min(max(position[1], centre[1] - half[1]), centre[1] + half[1])
    bottom = centre[2] - half[2]
    return [[x, y, bottom], [position[0], position[1], bottom], list(position)]


def drawing(model_path: str | Path | None, variant: str, overrides: dict[str, float] | None = None) -> dict:
    """The drawing of ``variant`` of a model file (default: the paper's crane), JSON-ready.

    Parameters
    ----------
    model_path : a model file, or None for the built-in crane
    variant : its load variant
    overrides : parameter values (SI) that differ from the defaults (a run's);
        names the model does not have are ignored (another variant's)

    Returns
    -------
    dict
        ``bodies`` (name, label, parent, ``B`` 4×4, joints as ``[kind, coordinate]``,
        ``shape`` with its ``frame`` 4×4 in the body frame, or None), ``points``,
        ``ropes`` (and their unstretched lengths ``ropes_at_rest``), ``supports`` (with the polyline
        ``leg`` that draws it, stiffness N/m and damping N·s/m along inertial x, y, z), ``cut_joints``,
        ``coordinates``; lengths in m.
    """
    path = Path(model_path) if model_path is not None else None
    mf = read_model_file(path)
    model = mf.model(variant)
    values = _values(model, overrides)
    links = _section_links(path if path is not None else builtin_path())
    bodies, solids = [], {}
    for b in model.bodies:
        if b.name in links:
            shape = _prism(links[b.name])
        elif b.inertia is not None:
            shape = _solid_of_inertia(_number(b.inertia.mass, values),
                                      [_number(v, values) for v in b.inertia.com],
                                      [_number(v, values) for v in b.inertia.principal])
        else:
            shape = None
        solids[b.name] = shape
        bodies.append({"name": b.name, "label": b.label, "parent": b.parent,
                       "B": constant_matrix(b.constant, values),
                       "joints": [[j.kind, j.coordinate] for j in b.joints], "shape": shape})
    supports = []
    for s in model.supports:
        position = [float(v) for v in s.position]
        supports.append({"name": s.name, "body": s.body, "position": position,
                         "leg": _support_leg(position, solids.get(s.body)),
                         "stiffness": [values[k] if k else 0.0 for k in s.stiffness],
                         "damping": [values[c] if c else 0.0 for c in s.damping], "contact": s.contact})
    return {
        "model": model.name,
        "variant": variant,
        "variant_label": model.variant_label,
        "coordinates": list(model.coordinates),
        "load_body": model.load_body,
        "bodies": bodies,
        "points": [{"name": p.name, "body": p.body, "position": [_number(v, values) for v in p.position]}
                   for p in model.points],
        "ropes": [{"name": r.name, "a": r.point_a, "b": r.point_b} for r in model.ropes],
        "supports": supports,
        "cut_joints": [{"name": c.name, "a": c.point_a, "b": c.point_b, "frame": c.frame,
                        "components": list(c.components)} for c in model.cut_joints],
        "ropes_at_rest": {r.name: _number(r.length, values) for r in model.ropes},
    }

