"""The machine as a generated package declares it: variants, phases, drives, steps, labels, parameters.

The study never reads the model (:mod:`cranegen.model`): every fact it needs
about the crane — the phase names and default windows, each drive's
coordinate, phase, stroke, limits and label, the drive laws, a variant's
default step and label, the runtime parameters and their units — is declared
by the generated modules and read into one :class:`Machine`.  A machine is
an explicit value: the scenario holds the machine it was made for, and every
study function reads the machine of its scenario (or the one it is given).
Nothing is read when this module is imported; :func:`builtin_machine` builds
the built-in crane's machine on its first call.

The crane's facts are the same for every variant (one crane, several loads);
they are read from the first variant of the package.
"""

from __future__ import annotations

import functools
from pathlib import Path

from ...engine.variant import import_package, load_variant
from ...errors import UserError


class Machine:
    """The facts of one generated package, read once.

    Build one with :meth:`load` (a package folder, None for the built-in
    crane: cached per folder) or from an imported package.  A machine pickles
    as its folder, so a worker process rebuilds the same machine.
    """

    def __init__(self, package, directory: str | None = None):
        self.package = package
        #: the package's folder; None for the built-in ``cranegen.generated``
        self.directory = directory
        self.variants: tuple[str, ...] = tuple(package.VARIANTS)
        if not self.variants:
            raise UserError(f"the generated package {self.name} declares no variants")
        crane = self.module(self.variants[0])
        #: phase names in the order of the cycle, and their default windows [start, end] (s)
        self.phase_names: tuple[str, ...] = tuple(name for name, _a, _b in crane.PHASES)
        self.default_windows: dict[str, tuple[float, float]] = {name: (a, b) for name, a, b in crane.PHASES}
        #: phase number (1-based, as in the paper's tables) -> name
        self.phase_numbers: dict[int, str] = dict(enumerate(self.phase_names, 1))
        #: drive name -> record (coordinate, index, phase, unit, label, key, display_unit, display_factor,
        #: display_start, display_end, limits), in the order d1..d4
        self.drives: dict[str, dict] = dict(crane.DRIVE_RECORDS)
        #: stroke key (as a scenario's [strokes] names it) -> drive
        self.strokes: dict[str, str] = {rec["key"]: name for name, rec in self.drives.items()}
        #: profile laws; the runtime parameter ``drive_law`` is the index
        self.drive_laws: tuple[str, ...] = tuple(crane.DRIVE_LAWS)
        #: the drive law the model's ``drive_law`` parameter defaults to: the scenario's default
        self.default_law: str = self.drive_laws[int(round(crane.PARAMETERS["drive_law"][0]))]
        #: the load mass of the model's first variant (kg): the scenario's default
        self.default_load_mass: float = float(crane.PARAMETERS["load_mass"][0])

    @classmethod
    def load(cls, directory: str | Path | None = None) -> "Machine":
        """The machine of the package in ``directory`` (None: the built-in crane), built once per folder."""
        return _machine(None if directory is None else str(Path(directory).resolve()))

    def __reduce__(self):
        return (Machine.load, (self.directory,))

    def __repr__(self) -> str:
        return f"Machine({self.name}: {', '.join(self.variants)})"

    @property
    def name(self) -> str:
        """How messages name the package: its folder, or "the built-in package"."""
        return "the built-in package" if self.directory is None else repr(self.directory)

    def module(self, variant: str):
        """The generated module of ``variant`` (a UserError names the allowed ones)."""
        return load_variant(variant, self.package)

    def load_mass(self, variant: str) -> float:
        """The variant's own ``load_mass`` default (kg): what it runs at unless a scenario sets the mass."""
        return float(self.module(variant).PARAMETERS["load_mass"][0])

    def parameter_defaults(self) -> dict[str, float]:
        """Every variant's runtime parameters at their defaults (SI), by name; a name several variants
        share takes the first variant's value (they are one parameter of one machine)."""
        out: dict[str, float] = {}
        for variant in self.variants:
            for name, (value, _unit, _what) in self.module(variant).PARAMETERS.items():
                out.setdefault(name, float(value))
        return out

    def default_step(self, variant: str) -> float:
        """The variant's default RK4 step (s)."""
        return float(self.module(variant).DEFAULT_STEP)

    def variant_label(self, variant: str) -> str:
        """How tables and figures name the variant ("lumped mass", "sphere", "box")."""
        return str(self.module(variant).VARIANT_LABEL)

    @functools.cached_property
    def _parameter_table(self) -> dict[str, tuple[str, tuple[str, ...]]]:
        table: dict = {}
        for v in self.variants:
            for name, (_default, unit, _description) in self.module(v).PARAMETERS.items():
                unit0, owners = table.get(name, (unit, ()))
                table[name] = (unit0, owners + (v,))
        return table

    @functools.cached_property
    def _coordinate_table(self) -> dict[str, tuple[str, tuple[str, ...]]]:
        table: dict = {}
        for v in self.variants:
            mod = self.module(v)
            for name, unit in zip(mod.COORDINATES, mod.COORDINATE_UNITS):
                unit0, owners = table.get(name, (unit, ()))
                table[name] = (unit0, owners + (v,))
        return table

    def coordinate_table(self) -> dict[str, tuple[str, tuple[str, ...]]]:
        """Coordinates of all variants: name -> (SI unit, variants that have it)."""
        return self._coordinate_table

    def parameter_table(self) -> dict[str, tuple[str, tuple[str, ...]]]:
        """Runtime parameters of all variants: name -> (unit, variants that have it)."""
        return self._parameter_table


@functools.lru_cache(maxsize=None)
def _machine(directory: str | None) -> Machine:
    return Machine(import_package(directory), directory)


def builtin_machine() -> Machine:
    """The built-in crane's machine (``cranegen.generated``), built on the first call."""
    return Machine.load(None)

