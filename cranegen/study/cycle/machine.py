"""The machine as the generated package declares it: variants, phases, drives, steps, parameters.

The study never reads the model (:mod:`cranegen.spec`): every fact it needs
about the crane — the phase names and default windows, each drive's
coordinate, phase, stroke, limits and label, the drive laws, a variant's
default step and label, the runtime parameters and their units — is declared
by the generated modules, and read here, once.  Importing a generated module
is cheap: it holds data, and its functions load their back end on first use.

The crane's facts are the same for every variant (one crane, three loads);
they are read from the first variant of the package.
"""

from __future__ import annotations

import functools

from ...engine.variant import load_variant, variants

VARIANTS: tuple[str, ...] = variants()
_CRANE = load_variant(VARIANTS[0])

#: phase names in the order of the cycle, and their default windows [start, end] (s)
PHASE_NAMES: tuple[str, ...] = tuple(name for name, _a, _b in _CRANE.PHASES)
DEFAULT_WINDOWS: dict[str, tuple[float, float]] = {name: (a, b) for name, a, b in _CRANE.PHASES}
#: phase number (1-based, as in the paper's tables) -> name
PHASE_NUMBERS: dict[int, str] = dict(enumerate(PHASE_NAMES, 1))
#: drive name -> record (coordinate, index, phase, unit, label, key, display_unit, display_factor,
#: display_start, display_end, limits), in the order d1..d4
DRIVES: dict[str, dict] = dict(_CRANE.DRIVE_RECORDS)
#: profile laws; the runtime parameter ``drive_law`` is the index
DRIVE_LAWS: tuple[str, ...] = tuple(_CRANE.DRIVE_LAWS)
#: the drive law the model's ``drive_law`` parameter defaults to: the scenario's default
DEFAULT_LAW: str = DRIVE_LAWS[int(round(_CRANE.PARAMETERS["drive_law"][0]))]
#: the load mass of the model's first variant (kg): the scenario's default
DEFAULT_LOAD_MASS: float = float(_CRANE.PARAMETERS["load_mass"][0])


def module(variant: str):
    """The generated module of ``variant`` (a UserError names the allowed ones)."""
    return load_variant(variant)


@functools.lru_cache(maxsize=None)
def default_step(variant: str) -> float:
    """The variant's default RK4 step (s)."""
    return float(load_variant(variant).DEFAULT_STEP)


@functools.lru_cache(maxsize=None)
def variant_label(variant: str) -> str:
    """How tables and figures name the variant ("lumped mass", "sphere", "box")."""
    return str(load_variant(variant).VARIANT_LABEL)


@functools.lru_cache(maxsize=None)
def parameter_table() -> dict[str, tuple[str, tuple[str, ...]]]:
    """Runtime parameters of all variants: name -> (unit, variants that have it)."""
    table: dict = {}
    for v in VARIANTS:
        for name, (_default, unit, _description) in load_variant(v).PARAMETERS.items():
            unit0, owners = table.get(name, (unit, ()))
            table[name] = (unit0, owners + (v,))
    return table
