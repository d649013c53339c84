"""Model files: a crane and its loads written in TOML, read into :class:`~.model.Model` s.

``docs/model-format.md`` documents every field with its unit; the paper's
crane ships as ``cranegen/model/models/paper-crane.toml`` and is the default
everywhere.  :func:`read_model_file` reads and checks a file and returns a
:class:`ModelFile`; ``ModelFile.model(variant)`` assembles the machine with
one of its loads.

Everything is checked before anything is derived, and a mistake is a
:class:`~cranegen.errors.UserError` with one line naming the file, the field
and what is allowed: unknown keys (with the closest valid name), wrong types,
missing units, duplicate names, unknown or cyclic parents, undefined
parameters in expressions, unknown joint kinds, cut joints within one body,
drives on unknown coordinates, overlapping phases, negative masses or
lengths, unphysical inertia.

Order matters and is kept: parameters, bodies, points, drives and loads are
used in the order the file lists them (TOML tables keep their order), so
the same file always gives the same generated code.

The reading is in three modules: this one (the file as a whole: its format,
an extension of another file, the loads and their ropes, the assembled
variants), :mod:`.machine_sections` (the machine's sections) and
:mod:`.fields` (the typed checks of one field).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ...errors import UserError, did_you_mean
from ...files import read_toml
from ..elements import DRIVE_LAWS, Model, Parameter, Rope, Winch
# the file's constants live with the field readers; they are importable from here as before
from .fields import (BUILTIN_MODEL, NOMINAL_MODEL, CONSTANT_OPS, FORMAT, JOINT_KINDS, MODELS_DIR,  # noqa: F401
                           REQUIRED_LOAD_PARAMETERS, REQUIRED_MACHINE_PARAMETERS, SECTION_INERTIA, SECTION_SHAPES,
                           STROKE_UNITS, _evaluate, _known)
from .flex_sections import FlexReading
from .wind_sections import WindReading
from .machine_sections import MachineSections


def drive_laws(params, drives) -> tuple[str, ...]:
    """The model's profile laws: the shared three, and the ramped law where a drive has a ``<drive>_ramp``."""
    names = {p.name for p in params}
    return DRIVE_LAWS + (("ramped",) if any(f"{d.name}_ramp" in names for d in drives) else ())


@dataclass(frozen=True)
class ModelFile:
    """A checked model file: the machine, its loads and how to assemble one variant."""

    path: str
    name: str
    variants: tuple[str, ...]
    _models: dict

    def model(self, variant: str) -> Model:
        """The machine with load ``variant`` (a UserError names the allowed ones)."""
        if variant not in self._models:
            raise UserError(f"{self.path}: no load variant {variant!r} (allowed: {', '.join(self.variants)})")
        return self._models[variant]


def builtin_path(name: str = BUILTIN_MODEL) -> Path:
    """The path of a model file shipped with cranegen."""
    return MODELS_DIR / f"{name}.toml"


#: the model file a generated package was built from, copied into it (unless it is the built-in one)
MODEL_COPY = "model.toml"


def package_model(directory: str | Path) -> Path:
    """The model file a generated package was built from: its ``model.toml``, else the built-in one."""
    copy = Path(directory) / MODEL_COPY
    return copy if copy.is_file() else builtin_path()


def builtin_names() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in MODELS_DIR.glob("*.toml")))


def build_model(variant: str, path: str | Path | None = None) -> Model:
    """The machine of model file ``path`` (default: the paper's crane) with load ``variant``."""
    return read_model_file(path).model(variant)


def _extends_path(path: Path, ref: str) -> Path | None:
    """The file ``extends = ref`` names: a built-in model, or a sibling file (no folders, not model.toml)."""
    if ref in builtin_names():
        return builtin_path(ref)
    if "/" in ref or "\\" in ref or ref == "model.toml" or not ref.endswith(".toml"):
        return None
    sibling = path.parent / ref
    return sibling if sibling.is_file() else None


def extended_file(path: str | Path) -> Path | None:
    """The model file that ``path`` extends (None if it extends none); ``path`` must be readable TOML."""
    data = read_toml(path, "model file")
    ref = data.get("extends")
    return _extends_path(Path(path), ref) if isinstance(ref, str) else None


def read_model_file(path: str | Path | None = None) -> ModelFile:
    """Read and check a model file (default: the paper's crane); a UserError says what is wrong."""
    path = Path(path) if path is not None else builtin_path()
    data = read_toml(path, "model file")
    shown = path.name if path.parent == MODELS_DIR else str(path)
    return _Reader(shown, path).read(data)


# ---------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------

class _Reader(MachineSections, FlexReading, WindReading):
    """Reads one file: the format, an extension of another file, the machine, the loads; every ``fail`` is
    one line (file, field, what is wrong and what is allowed)."""

    def read(self, data: dict) -> ModelFile:
        if "extends" in data:
            return self._read_extension(data)
        self.keys(data, "", ("format", "name", "parameters", "bodies", "phases", "loads"),
                  ("title", "sections", "points", "cut_joints", "drives", "supports", "variants", "springs"))
        self._format(data["format"])
        name = self.model_name_of(data["name"])
        self.string(data.get("title", "-"), "title")
        machine = self._machine(data)
        loads = self.mapping(data["loads"], "loads")  # any names
        if not loads:
            self.fail("loads", "no load variants (allowed: one or more [loads.<name>] tables)")
        return self._assemble(name, machine, loads, data.get("variants"))

    def _format(self, value) -> None:
        if value != FORMAT:
            self.fail("format", f"unsupported format {value!r} (allowed: {FORMAT})")

    def _read_extension(self, data: dict) -> ModelFile:
        """A file that adds loads to another model file (``extends = "paper-crane"`` or a path)."""
        self.keys(data, "", ("format", "name", "extends", "loads"), ("title", "variants"))
        self._format(data["format"])
        self.string(data.get("title", "-"), "title")
        base_ref = self.string(data["extends"], "extends")
        base_path = _extends_path(self.path, base_ref)
        if base_path is None:
            self.fail("extends", f"no model file {base_ref!r} (allowed: a built-in model "
                                 f"{', '.join(builtin_names())}, or the file name of a model file in the same "
                                 f"folder, not model.toml)")
        base_data = read_toml(base_path, "model file")
        if "extends" in base_data:
            self.fail("extends", f"{base_ref!r} extends another file itself (allowed: one level)")
        base_reader = _Reader(base_path.name if base_path.parent == MODELS_DIR else str(base_path), base_path)
        base_reader.read(base_data)  # the base must be a valid file on its own
        machine = base_reader._machine(base_data)
        loads = dict(self.mapping(base_data["loads"], "loads"))
        own = self.mapping(data["loads"], "loads")
        for key in own:
            if key in loads:
                self.fail(f"loads.{key}", f"{base_ref!r} already has a load {key!r} (allowed: new names)")
        loads.update(own)
        return self._assemble(self.model_name_of(data["name"]), machine, loads, data.get("variants"))

    # -- the machine ---------------------------------------------------------------
    def _machine(self, data: dict) -> dict:
        self._flex_init()  # a base file's machine may be read twice (extends)
        secs = self._sections(data.get("sections", {}))
        params, placed = self._parameters(data["parameters"], "parameters")
        phases = self._phases(data["phases"])
        bodies, section_params = self._bodies(data["bodies"], params, secs, "bodies", set())
        # A body's section parameters go where [parameters] places them, else after the file's own.
        ordered: list[Parameter] = []
        with_section = list(section_params)  # before the placed ones are taken out
        for item in placed:
            if isinstance(item, Parameter):
                ordered.append(item)
            else:
                if item not in section_params:
                    self.fail(f"parameters.{item}", f"{SECTION_INERTIA!r} names no body with a section inertia "
                                                    f"(bodies with one: {', '.join(with_section) or 'none'})")
                ordered += section_params.pop(item)
        for rest in section_params.values():
            ordered += rest
        names = {p.name for p in ordered}
        for req in REQUIRED_MACHINE_PARAMETERS:
            if req not in names:
                self.fail("parameters", f"missing parameter {req!r} (the generated code needs "
                                        f"{', '.join(REQUIRED_MACHINE_PARAMETERS)})")
        self._check_expressions_late(bodies, names, "bodies")
        self._check_inertia_values(bodies, {p.name: p.default for p in ordered}, "bodies")
        coords = [j.coordinate for b in bodies for j in b.joints]
        self.unique(coords, "bodies", "coordinate")
        for c in coords:
            if c in names:
                self.fail("bodies", f"coordinate {c!r} has the name of a parameter (allowed: distinct names)")
        body_names = [b.name for b in bodies]
        points = self._points(data.get("points", {}), "points", body_names, names)
        self.values_at_defaults(bodies, points, {p.name: p.default for p in ordered}, "bodies", "points")
        cut_joints = self._cut_joints(data.get("cut_joints", []), points, bodies)
        drives, drive_params = self._drives(data.get("drives", []), bodies, phases)
        if not drives and not cut_joints:
            # the generated code solves for the constraint forces of Phi = 0; with no drive and no cut
            # joint there is no Phi (a free machine would also leave the statics with no unique answer)
            self.fail("drives", "the machine has no drive and no cut joint, so nothing constrains it "
                                "(allowed: at least one [[drives]] entry or one [[cut_joints]] entry; hold a "
                                "joint still with a drive whose stroke is [0.0, 0.0])")
        for k, p in enumerate(drive_params):  # four per drive: <name>_start, _end, _t_start, _t_end
            if p.name in names or p.name in coords:
                self.fail(f"drives[{k // 4}].name", f"drive {drives[k // 4].name!r} defines parameter {p.name!r}, "
                                                    f"which the machine already has as a "
                                                    f"{'parameter' if p.name in names else 'coordinate'} "
                                                    f"(allowed: distinct names)")
        supports = self._supports(data.get("supports", []), body_names, names)
        springs = self._joint_springs(data.get("springs", []), bodies, names, {p.name: p.default for p in ordered})
        return {"bodies": bodies, "points": points, "cut_joints": cut_joints, "drives": drives,
                "supports": supports, "phases": phases, "parameters": ordered + drive_params,
                "joint_springs": springs}

    def _load(self, name: str, entry, machine: dict) -> Model:
        field = f"loads.{name}"
        self.keys(entry, field, ("label", "step", "parameters", "body", "ropes"),
                  ("points", "neutral", "bodies", "wind"))
        label = self.string(entry["label"], f"{field}.label")
        step = self.number(entry["step"], f"{field}.step", positive=True)
        machine_names = {p.name for p in machine["parameters"]}
        own, _placed = self._parameters(entry["parameters"], f"{field}.parameters", taken=machine_names)
        if _placed and any(not isinstance(x, Parameter) for x in _placed):
            self.fail(f"{field}.parameters", f"{SECTION_INERTIA!r} is for the machine's bodies")
        own.update(self._wind_parameters(entry, field, set(own) | machine_names))
        for req in REQUIRED_LOAD_PARAMETERS:
            if req not in own:
                self.fail(f"{field}.parameters", f"missing parameter {req!r} (a scenario's load mass sets it)")
        coords = [j.coordinate for b in machine["bodies"] for j in b.joints]
        for n in own:
            if n in coords:
                self.fail(f"{field}.parameters.{n}", f"parameter {n!r} has the name of a coordinate of the machine "
                                                     f"(allowed: distinct names)")
        params = machine["parameters"] + list(own.values())
        names = {p.name for p in params}
        body_entry = dict(self.keys(entry["body"], f"{field}.body", ("joints", "inertia"), ("name", "label")))
        body_entry.setdefault("name", "load")
        crane_bodies = [b.name for b in machine["bodies"]]
        (body,), _none = self._bodies([body_entry], own, {}, f"{field}.body", set(crane_bodies),
                                      parent_default="world", single=True)
        # more bodies of the load (a hook block, a spreader), each hung by ropes: [[loads.<name>.bodies]]
        extra_entries = self.array(entry.get("bodies", []), f"{field}.bodies")
        for i, e in enumerate(extra_entries):
            self.keys(e, f"{field}.bodies[{i}]", ("name", "joints", "inertia"), ("label",))
        extra, _none = self._bodies(extra_entries, own, {}, f"{field}.bodies", set(crane_bodies) | {body.name},
                                    parent_default="world")
        load_bodies = [(body, f"{field}.body")] + [(b, f"{field}.bodies[{i}]") for i, b in enumerate(extra)]
        seen_coords = list(coords)
        for b, where in load_bodies:
            if b.inertia is None:
                self.fail(f"{where}.inertia", "missing: a load needs its mass properties")
            self._check_expressions_late([b], names, where, single=True)
            for j in b.joints:
                if j.coordinate in seen_coords:
                    self.fail(f"{where}.joints", f"duplicate coordinate name {j.coordinate!r} "
                                                 f"({'the machine has it' if j.coordinate in coords else 'taken'})")
                if j.coordinate in names:
                    self.fail(f"{where}.joints", f"coordinate {j.coordinate!r} has the name of a parameter")
                seen_coords.append(j.coordinate)
            if not b.joints:
                self.fail(f"{where}.joints", "a load needs coordinates (allowed: joints Tx..Rz or {free = ...})")
        every = list(seen_coords)
        for c in every:  # the derivation names the velocity of coordinate c "c_dot"
            v = f"{c}_dot"
            if v in names or v in every:
                where = (f"{field}.parameters.{v}" if v in own else f"parameters.{v}" if v in names
                         else "bodies" if v in coords else f"{field}.body.joints")
                self.fail(where, f"{v!r} is the name of the velocity of coordinate {c!r} (allowed: a name other "
                                 f"than a coordinate's name followed by _dot)")
        values = {p.name: p.default for p in params}
        for b, where in load_bodies:
            self._check_inertia_values([b], values, where, single=True)
        load_names = [b.name for b, _w in load_bodies]
        points = self._points(entry.get("points", {}), f"{field}.points", load_names, names,
                              default_body=body.name)
        machine_points = {p.name for p in machine["points"]}
        for p in points:
            if p.name in machine_points:
                self.fail(f"{field}.points.{p.name}", f"duplicate point name {p.name!r} (the machine has it)")
        for b, where in load_bodies:
            self.values_at_defaults([b], [], values, where, f"{field}.points", single=True)
        self.values_at_defaults([], points, values, f"{field}.body", f"{field}.points", single=True)
        wind = self._wind(entry, field, names, values)
        all_points = {p.name: p for p in machine["points"] + points}
        ropes = self._ropes(entry["ropes"], f"{field}.ropes", all_points, load_names, names, values, machine)
        self._hung(load_names, crane_bodies, ropes, all_points, field)
        load_coords = [j.coordinate for b, _w in load_bodies for j in b.joints]
        neutral = tuple(self.array(entry.get("neutral", []), f"{field}.neutral"))
        for k, c in enumerate(neutral):
            if c not in load_coords:
                self.fail(f"{field}.neutral[{k}]", f"{c!r} is not a coordinate of the load "
                                                   f"(allowed: {', '.join(load_coords)})")
        bodies = tuple(machine["bodies"]) + tuple(b for b, _w in load_bodies)
        return Model(
            name=self.model_name, variant=name, variant_label=label, default_step=float(step),
            drive_laws=drive_laws(params, machine["drives"]), bodies=bodies, points=tuple(machine["points"] + points),
            cut_joints=tuple(machine["cut_joints"]), drives=tuple(machine["drives"]),
            supports=tuple(machine["supports"]), ropes=tuple(ropes), parameters=tuple(params),
            joint_springs=tuple(machine["joint_springs"]), wind=wind,
            phases=machine["phases"], crane_bodies=tuple(crane_bodies), load_body=body.name,
            crane_parameters=tuple(p.name for p in machine["parameters"]), neutral_coordinates=neutral,
        )

    def _hung(self, load_bodies: list[str], crane_bodies: list[str], ropes: list[Rope], points: dict,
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
                self.fail(f"{field}.ropes", f"load body {b!r} hangs from nothing: {why} (allowed: every body "
                                            f"of the load hung from the machine by ropes, directly or through "
                                            f"another load body)")

    def _ropes(self, entries, field: str, points: dict, load_bodies: list[str], names, values,
               machine) -> list[Rope]:
        out = []
        entries = self.array(entries, field)
        if not entries:
            self.fail(field, "no ropes: the load would fall (allowed: one or more ropes or slings)")
        for i, entry in enumerate(entries):
            where = f"{field}[{i}]"
            self.keys(entry, where, ("name", "from", "to", "EA", "damping", "length"), ("winch",))
            name = self.name(entry["name"], f"{where}.name")
            ends = []
            for key in ("from", "to"):
                p = entry[key]
                if not _known(p, points):
                    self.fail(f"{where}.{key}", f"unknown point {p!r}{did_you_mean(p, points)} "
                                                f"(allowed: {', '.join(points)})")
                ends.append(p)
            ba, bb = points[ends[0]].body, points[ends[1]].body
            if ba == bb:
                self.fail(where, f"both ends are on body {ba!r}: a rope runs between two bodies "
                                 f"(allowed: points of two different bodies)")
            if ba not in load_bodies and bb not in load_bodies:
                self.fail(where, f"both ends are on the machine ({ba}, {bb}): a load's rope holds a body of the "
                                 f"load (allowed: at least one point of {', '.join(load_bodies)})")
            for key in ("EA", "damping"):
                if not _known(entry[key], names):
                    self.fail(f"{where}.{key}", f"undefined parameter {entry[key]!r}{did_you_mean(entry[key], names)} "
                                                f"(allowed: the name of a parameter, "
                                                f"{'N' if key == 'EA' else 'N*s/m'})")
            length = self.expression(entry["length"], f"{where}.length", names)
            if not self.value(length, values, f"{where}.length") > 0:
                self.fail(f"{where}.length", f"the unstretched length is {_evaluate(length, values):g} m at the "
                                             f"defaults (allowed: > 0)")
            winch = self._winch(entry["winch"], f"{where}.winch", length, names, values, machine) \
                if "winch" in entry else None
            out.append(Rope(name, ends[0], ends[1], entry["EA"], entry["damping"], length, winch))
        self.unique([r.name for r in out], field, "rope")
        return out

    def _winch(self, entry, field: str, length, names, values, machine) -> Winch:
        """A drum on a driven turning coordinate of the machine, radius > 0; rope left at both stroke ends."""
        self.keys(entry, field, ("coordinate", "radius"))
        joints = {j.coordinate: j for b in machine["bodies"] for j in b.joints}
        coord = entry["coordinate"]
        turning = [c for c, j in joints.items() if j.kind[0] == "R"]
        self.known(coord, joints, f"{field}.coordinate", "coordinate",
                   f"a turning coordinate of the machine: {', '.join(turning) or 'none'}")
        if joints[coord].kind[0] != "R":
            self.fail(f"{field}.coordinate", f"{coord!r} is a {joints[coord].kind} joint: a drum turns (allowed: "
                                             f"{', '.join(turning) or 'no turning coordinate in this machine'})")
        drive = next((d for d in machine["drives"] if d.coordinate == coord), None)
        if drive is None:
            self.fail(f"{field}.coordinate", f"the winch coordinate {coord!r} has no drive: nothing would hold "
                                             f"the drum (allowed: a coordinate a [[drives]] entry prescribes)")
        radius = self.expression(entry["radius"], f"{field}.radius", names)
        R = self.value(radius, values, f"{field}.radius")
        if not R > 0:
            self.fail(f"{field}.radius", f"the drum radius is {R:g} m at the defaults (allowed: > 0)")
        L = _evaluate(length, values)
        for which, theta in (("start", drive.start), ("end", drive.end)):
            if not L - R * theta > 0:
                self.fail(f"{field}.coordinate", f"at the {which} of drive {drive.name} ({coord} = {theta:g} rad) "
                                                 f"the rope's unstretched length would be {L - R * theta:g} m: "
                                                 f"length - radius*{coord} (allowed: > 0 over the stroke)")
        return Winch(coord, radius)

    def _assemble(self, name: str, machine: dict, loads: dict, variants) -> ModelFile:
        self.model_name = name
        models = {}
        for key, entry in loads.items():
            self.name(key, f"loads.{key}")
            if key.endswith(("_statics", "_inspect")):  # the names of a variant's other C units
                self.fail(f"loads.{key}", f"{key!r} ends like a generated C unit (allowed: a name not ending "
                                          f"in _statics or _inspect)")
            models[key] = self._load(key, entry, machine)
        order = tuple(models)
        if variants is not None:
            variants = self.array(variants, "variants")
            for v in variants:
                if not _known(v, models):
                    self.fail("variants", f"no load {v!r}{did_you_mean(v, models)} (allowed: {', '.join(models)})")
            self.unique(list(variants), "variants", "variant")
            order = tuple(variants)
        return ModelFile(self.shown, name, order, {v: models[v] for v in order})
