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

The reading is composed of section readers, free functions that each take
the file's :class:`~.fields.FileContext` (its name, the typed checks of one
field, what the sections read so far have seen): this module reads the file
as a whole (its format, an extension of another file, the assembled
variants), :mod:`.machine_sections` the machine (with :mod:`.body_sections`,
:mod:`.inertia_sections` and :mod:`.flex_sections`), :mod:`.load_sections`
each load (with :mod:`.wind_sections`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ...errors import UserError, did_you_mean
from ...files import read_toml
from ..elements import Model
from .fields import BUILTIN_MODEL, FORMAT, MODELS_DIR, FileContext, _known
from .load_sections import read_load
from .machine_sections import read_machine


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
    """The names of the model files shipped with cranegen."""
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
    return _read_file(_context(path), data)


# ---------------------------------------------------------------------------
# Reading: the file as a whole, composed of the section readers
# ---------------------------------------------------------------------------

def _context(path: Path) -> FileContext:
    """The reading of file ``path``: errors name a shipped model by its file name, any other by its path."""
    return FileContext(path.name if path.parent == MODELS_DIR else str(path), path)


def _read_file(ctx: FileContext, data: dict) -> ModelFile:
    """A whole model file (its TOML table ``data``): the format, the machine, the loads, the variants."""
    if "extends" in data:
        return _read_extension(ctx, data)
    ctx.keys(data, "", ("format", "name", "parameters", "bodies", "phases", "loads"),
             ("title", "sections", "points", "cut_joints", "drives", "supports", "variants", "springs"))
    _format(ctx, data["format"])
    name = ctx.model_name_of(data["name"])
    ctx.string(data.get("title", "-"), "title")
    machine = read_machine(ctx, data)
    loads = ctx.mapping(data["loads"], "loads")  # any names
    if not loads:
        ctx.fail("loads", "no load variants (allowed: one or more [loads.<name>] tables)")
    return _assemble(ctx, name, machine, loads, data.get("variants"))


def _format(ctx: FileContext, value) -> None:
    """The file's ``format`` is the one this reader reads."""
    if value != FORMAT:
        ctx.fail("format", f"unsupported format {value!r} (allowed: {FORMAT})")


def _read_extension(ctx: FileContext, data: dict) -> ModelFile:
    """A file that adds loads to another model file (``extends = "paper-crane"`` or a path)."""
    ctx.keys(data, "", ("format", "name", "extends", "loads"), ("title", "variants"))
    _format(ctx, data["format"])
    ctx.string(data.get("title", "-"), "title")
    base_ref = ctx.string(data["extends"], "extends")
    base_path = _extends_path(ctx.path, base_ref)
    if base_path is None:
        ctx.fail("extends", f"no model file {base_ref!r} (allowed: a built-in model "
                            f"{', '.join(builtin_names())}, or the file name of a model file in the same "
                            f"folder, not model.toml)")
    base_data = read_toml(base_path, "model file")
    if "extends" in base_data:
        ctx.fail("extends", f"{base_ref!r} extends another file itself (allowed: one level)")
    base = _context(base_path)
    _read_file(base, base_data)  # the base must be a valid file on its own
    machine = read_machine(base, base_data)
    loads = dict(ctx.mapping(base_data["loads"], "loads"))
    own = ctx.mapping(data["loads"], "loads")
    for key in own:
        if key in loads:
            ctx.fail(f"loads.{key}", f"{base_ref!r} already has a load {key!r} (allowed: new names)")
    loads.update(own)
    return _assemble(ctx, ctx.model_name_of(data["name"]), machine, loads, data.get("variants"))


def _assemble(ctx: FileContext, name: str, machine: dict, loads: dict, variants) -> ModelFile:
    """The file's variants: the machine with each load, in the order ``variants`` lists (else the file's)."""
    models = {}
    for key, entry in loads.items():
        ctx.name(key, f"loads.{key}")
        if key.endswith(("_statics", "_inspect")):  # the names of a variant's other C units
            ctx.fail(f"loads.{key}", f"{key!r} ends like a generated C unit (allowed: a name not ending "
                                     f"in _statics or _inspect)")
        models[key] = read_load(ctx, name, key, entry, machine)
    order = tuple(models)
    if variants is not None:
        variants = ctx.array(variants, "variants")
        for v in variants:
            if not _known(v, models):
                ctx.fail("variants", f"no load {v!r}{did_you_mean(v, models)} (allowed: {', '.join(models)})")
        ctx.unique(list(variants), "variants", "variant")
        order = tuple(variants)
    return ModelFile(ctx.shown, name, order, {v: models[v] for v in order})
