"""A model file's loads: each ``[loads.<name>]`` table read and checked into the machine with that load.

A load is its own parameters (and a ``wind`` table's, :mod:`.wind_sections`),
one body (``[loads.<name>.body]``) and maybe more hung from it
(``[[loads.<name>.bodies]]``: a hook block, a spreader), their points, the
ropes that hang them from the machine (a rope may wind on a drum: ``winch``)
and the coordinates the statics holds at zero (``neutral``).
:func:`read_load` reads it in stages, each a function below, against the
machine :func:`.machine_sections.read_machine` read.
"""

from __future__ import annotations

from ...errors import did_you_mean
from ..elements import DRIVE_LAWS, Body, Model, Parameter, Rope, Winch
from .body_sections import check_expressions_late, read_bodies
from .fields import REQUIRED_LOAD_PARAMETERS, SECTION_INERTIA, FileContext, _evaluate, _known
from .inertia_sections import check_inertia_values
from .machine_sections import read_parameters, read_points
from .wind_sections import read_wind, wind_parameters


def drive_laws(params, drives) -> tuple[str, ...]:
    """The model's profile laws: the shared three, and the ramped law where a drive has a ``<drive>_ramp``."""
    names = {p.name for p in params}
    return DRIVE_LAWS + (("ramped",) if any(f"{d.name}_ramp" in names for d in drives) else ())


def read_load(ctx: FileContext, model_name: str, name: str, entry, machine: dict) -> Model:
    """The machine ``machine`` (:func:`.machine_sections.read_machine`) with load ``name``, table ``entry``."""
    field = f"loads.{name}"
    ctx.keys(entry, field, ("label", "step", "parameters", "body", "ropes"),
             ("points", "neutral", "bodies", "wind"))
    label = ctx.string(entry["label"], f"{field}.label")
    step = ctx.number(entry["step"], f"{field}.step", positive=True)
    coords = [j.coordinate for b in machine["bodies"] for j in b.joints]
    own = _load_parameters(ctx, entry, field, machine, coords)
    params = machine["parameters"] + list(own.values())
    names = {p.name for p in params}
    crane_bodies = [b.name for b in machine["bodies"]]
    body, load_bodies = _load_bodies(ctx, entry, field, own, crane_bodies)
    every = _load_coordinates(ctx, load_bodies, coords, names)
    _check_velocity_names(ctx, every, names, own, coords, field)
    values = {p.name: p.default for p in params}
    for b, where in load_bodies:
        check_inertia_values(ctx, [b], values, where, single=True)
    load_names = [b.name for b, _w in load_bodies]
    points = _load_points(ctx, entry, field, load_bodies, body.name, names, values, machine)
    wind = read_wind(ctx, entry, field, names, values)
    all_points = {p.name: p for p in machine["points"] + points}
    ropes = _ropes(ctx, entry["ropes"], f"{field}.ropes", all_points, load_names, names, values, machine)
    _hung(ctx, load_names, crane_bodies, ropes, all_points, field)
    neutral = _neutral(ctx, entry, field, load_bodies)
    bodies = tuple(machine["bodies"]) + tuple(b for b, _w in load_bodies)
    return Model(
        name=model_name, variant=name, variant_label=label, default_step=float(step),
        drive_laws=drive_laws(params, machine["drives"]), bodies=bodies, points=tuple(machine["points"] + points),
        cut_joints=tuple(machine["cut_joints"]), drives=tuple(machine["drives"]),
        supports=tuple(machine["supports"]), ropes=tuple(ropes), parameters=tuple(params),
        joint_springs=tuple(machine["joint_springs"]), wind=wind,
        phases=machine["phases"], crane_bodies=tuple(crane_bodies), load_body=body.name,
        crane_parameters=tuple(p.name for p in machine["parameters"]), neutral_coordinates=neutral,
    )


def _load_parameters(ctx: FileContext, entry, field: str, machine: dict, coords: list[str]) -> dict:
    """The load's own parameters by name (its wind's last), none named like the machine's parameters or
    coordinates, ``load_mass`` among them."""
    machine_names = {p.name for p in machine["parameters"]}
    own, _placed = read_parameters(ctx, entry["parameters"], f"{field}.parameters", taken=machine_names)
    if _placed and any(not isinstance(x, Parameter) for x in _placed):
        ctx.fail(f"{field}.parameters", f"{SECTION_INERTIA!r} is for the machine's bodies")
    own.update(wind_parameters(ctx, entry, field, set(own) | machine_names))
    for req in REQUIRED_LOAD_PARAMETERS:
        if req not in own:
            ctx.fail(f"{field}.parameters", f"missing parameter {req!r} (a scenario's load mass sets it)")
    for n in own:
        if n in coords:
            ctx.fail(f"{field}.parameters.{n}", f"parameter {n!r} has the name of a coordinate of the machine "
                                                f"(allowed: distinct names)")
    return own


def _load_bodies(ctx: FileContext, entry, field: str, own: dict,
                 crane_bodies: list[str]) -> tuple[Body, list[tuple[Body, str]]]:
    """The load's body (named ``load`` unless the file names it) and the more bodies hung from it:
    ``(body, [(body, its field), ...])``, the load's body first."""
    body_entry = dict(ctx.keys(entry["body"], f"{field}.body", ("joints", "inertia"), ("name", "label")))
    body_entry.setdefault("name", "load")
    (body,), _none = read_bodies(ctx, [body_entry], own, {}, f"{field}.body", set(crane_bodies),
                                 parent_default="world", single=True)
    # more bodies of the load (a hook block, a spreader), each hung by ropes: [[loads.<name>.bodies]]
    extra_entries = ctx.array(entry.get("bodies", []), f"{field}.bodies")
    for i, e in enumerate(extra_entries):
        ctx.keys(e, f"{field}.bodies[{i}]", ("name", "joints", "inertia"), ("label",))
    extra, _none = read_bodies(ctx, extra_entries, own, {}, f"{field}.bodies", set(crane_bodies) | {body.name},
                               parent_default="world")
    return body, [(body, f"{field}.body")] + [(b, f"{field}.bodies[{i}]") for i, b in enumerate(extra)]


def _load_coordinates(ctx: FileContext, load_bodies: list[tuple[Body, str]], coords: list[str],
                      names) -> list[str]:
    """Every coordinate of the machine and the load, each load body with mass properties and coordinates
    named like nothing else."""
    seen_coords = list(coords)
    for b, where in load_bodies:
        if b.inertia is None:
            ctx.fail(f"{where}.inertia", "missing: a load needs its mass properties")
        check_expressions_late(ctx, [b], names, where, single=True)
        for j in b.joints:
            if j.coordinate in seen_coords:
                ctx.fail(f"{where}.joints", f"duplicate coordinate name {j.coordinate!r} "
                                            f"({'the machine has it' if j.coordinate in coords else 'taken'})")
            if j.coordinate in names:
                ctx.fail(f"{where}.joints", f"coordinate {j.coordinate!r} has the name of a parameter")
            seen_coords.append(j.coordinate)
        if not b.joints:
            ctx.fail(f"{where}.joints", "a load needs coordinates (allowed: joints Tx..Rz or {free = ...})")
    return seen_coords


def _check_velocity_names(ctx: FileContext, every: list[str], names, own: dict, coords: list[str],
                          field: str) -> None:
    """No parameter or coordinate is named ``<c>_dot``: the derivation's name of the velocity of ``c``."""
    for c in every:
        v = f"{c}_dot"
        if v in names or v in every:
            where = (f"{field}.parameters.{v}" if v in own else f"parameters.{v}" if v in names
                     else "bodies" if v in coords else f"{field}.body.joints")
            ctx.fail(where, f"{v!r} is the name of the velocity of coordinate {c!r} (allowed: a name other "
                            f"than a coordinate's name followed by _dot)")


def _load_points(ctx: FileContext, entry, field: str, load_bodies: list[tuple[Body, str]], body: str, names,
                 values: dict, machine: dict) -> list:
    """The load's points (on its body unless they name another body of the load), named like no point of
    the machine, with finite positions and centres of mass at the defaults."""
    load_names = [b.name for b, _w in load_bodies]
    points = read_points(ctx, entry.get("points", {}), f"{field}.points", load_names, names, default_body=body)
    machine_points = {p.name for p in machine["points"]}
    for p in points:
        if p.name in machine_points:
            ctx.fail(f"{field}.points.{p.name}", f"duplicate point name {p.name!r} (the machine has it)")
    for b, where in load_bodies:
        ctx.values_at_defaults([b], [], values, where, f"{field}.points", single=True)
    ctx.values_at_defaults([], points, values, f"{field}.body", f"{field}.points", single=True)
    return points


def _neutral(ctx: FileContext, entry, field: str, load_bodies: list[tuple[Body, str]]) -> tuple[str, ...]:
    """The load's coordinates the statics holds at zero (``neutral``), each a coordinate of the load."""
    load_coords = [j.coordinate for b, _w in load_bodies for j in b.joints]
    neutral = tuple(ctx.array(entry.get("neutral", []), f"{field}.neutral"))
    for k, c in enumerate(neutral):
        if c not in load_coords:
            ctx.fail(f"{field}.neutral[{k}]", f"{c!r} is not a coordinate of the load "
                                              f"(allowed: {', '.join(load_coords)})")
    return neutral


def _hung(ctx: FileContext, load_bodies: list[str], crane_bodies: list[str], ropes: list[Rope], points: dict,
          field: str) -> None:
    """Every body of the load hangs from the machine through a chain of ropes (else it would fall)."""
    links: dict[str, set] = {}
    for r in ropes:
        a, b = points[r.point_a].body, points[r.point_b].body
        links.setdefault(a, set()).add(b)
        links.setdefault(b, set()).add(a)
    reached, todo = set(crane_bodies), list(crane_bodies)
    while todo:
        for nxt in links.get(todo.pop(), ()):
            if nxt not in reached:
                reached.add(nxt)
                todo.append(nxt)
    for b in load_bodies:
        if b not in reached:
            why = ("no rope reaches it" if b not in links
                   else f"its ropes reach only {', '.join(sorted(links[b]))}, not the machine")
            ctx.fail(f"{field}.ropes", f"load body {b!r} hangs from nothing: {why} (allowed: every body "
                                       f"of the load hung from the machine by ropes, directly or through "
                                       f"another load body)")


def _ropes(ctx: FileContext, entries, field: str, points: dict, load_bodies: list[str], names, values,
           machine) -> list[Rope]:
    """A load's ropes: each between two points of different bodies, at least one of the load, its ``EA``
    and ``damping`` parameter names, its unstretched length > 0 at the defaults, maybe on a winch drum."""
    out = []
    entries = ctx.array(entries, field)
    if not entries:
        ctx.fail(field, "no ropes: the load would fall (allowed: one or more ropes or slings)")
    for i, entry in enumerate(entries):
        where = f"{field}[{i}]"
        ctx.keys(entry, where, ("name", "from", "to", "EA", "damping", "length"), ("winch",))
        name = ctx.name(entry["name"], f"{where}.name")
        ends = []
        for key in ("from", "to"):
            p = entry[key]
            if not _known(p, points):
                ctx.fail(f"{where}.{key}", f"unknown point {p!r}{did_you_mean(p, points)} "
                                           f"(allowed: {', '.join(points)})")
            ends.append(p)
        ba, bb = points[ends[0]].body, points[ends[1]].body
        if ba == bb:
            ctx.fail(where, f"both ends are on body {ba!r}: a rope runs between two bodies "
                            f"(allowed: points of two different bodies)")
        if ba not in load_bodies and bb not in load_bodies:
            ctx.fail(where, f"both ends are on the machine ({ba}, {bb}): a load's rope holds a body of the "
                            f"load (allowed: at least one point of {', '.join(load_bodies)})")
        for key in ("EA", "damping"):
            if not _known(entry[key], names):
                ctx.fail(f"{where}.{key}", f"undefined parameter {entry[key]!r}{did_you_mean(entry[key], names)} "
                                           f"(allowed: the name of a parameter, "
                                           f"{'N' if key == 'EA' else 'N*s/m'})")
        length = ctx.expression(entry["length"], f"{where}.length", names)
        if not ctx.value(length, values, f"{where}.length") > 0:
            ctx.fail(f"{where}.length", f"the unstretched length is {_evaluate(length, values):g} m at the "
                                        f"defaults (allowed: > 0)")
        winch = _winch(ctx, entry["winch"], f"{where}.winch", length, names, values, machine) \
            if "winch" in entry else None
        out.append(Rope(name, ends[0], ends[1], entry["EA"], entry["damping"], length, winch))
    ctx.unique([r.name for r in out], field, "rope")
    return out


def _winch(ctx: FileContext, entry, field: str, length, names, values, machine) -> Winch:
    """A drum on a driven turning coordinate of the machine, radius > 0; rope left at both stroke ends."""
    ctx.keys(entry, field, ("coordinate", "radius"))
    joints = {j.coordinate: j for b in machine["bodies"] for j in b.joints}
    coord = entry["coordinate"]
    turning = [c for c, j in joints.items() if j.kind[0] == "R"]
    ctx.known(coord, joints, f"{field}.coordinate", "coordinate",
              f"a turning coordinate of the machine: {', '.join(turning) or 'none'}")
    if joints[coord].kind[0] != "R":
        ctx.fail(f"{field}.coordinate", f"{coord!r} is a {joints[coord].kind} joint: a drum turns (allowed: "
                                        f"{', '.join(turning) or 'no turning coordinate in this machine'})")
    drive = next((d for d in machine["drives"] if d.coordinate == coord), None)
    if drive is None:
        ctx.fail(f"{field}.coordinate", f"the winch coordinate {coord!r} has no drive: nothing would hold "
                                        f"the drum (allowed: a coordinate a [[drives]] entry prescribes)")
    radius = ctx.expression(entry["radius"], f"{field}.radius", names)
    R = ctx.value(radius, values, f"{field}.radius")
    if not R > 0:
        ctx.fail(f"{field}.radius", f"the drum radius is {R:g} m at the defaults (allowed: > 0)")
    L = _evaluate(length, values)
    for which, theta in (("start", drive.start), ("end", drive.end)):
        if not L - R * theta > 0:
            ctx.fail(f"{field}.coordinate", f"at the {which} of drive {drive.name} ({coord} = {theta:g} rad) "
                                            f"the rope's unstretched length would be {L - R * theta:g} m: "
                                            f"length - radius*{coord} (allowed: > 0 over the stroke)")
    return Winch(coord, radius)
