"""A run's inputs, resolved from its scenario once: what :func:`cranegen.engine.run` is handed.

:func:`resolve` reads the scenario in one call (:meth:`Scenario.run_settings
<cranegen.study.cycle.scenario.Scenario.run_settings>`: step, recording and
stop settings, parameter overrides, ``[initial]``, gust pieces) and turns it
into a :class:`RunInputs`: the generated module, the parameter vector
``p`` (SI), the engine's :class:`~cranegen.engine.run.Grid` and
:class:`~cranegen.engine.run.Stop`, the start offsets, the wind's parameter
pieces and, for a run along drive profiles, the drive reference.  Nothing
downstream asks the scenario again: :func:`~.simulation.simulate` is resolve,
then run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...engine import Grid, Stop
from ...errors import UserError
from .profiles import drive_inputs
from .scenario import Scenario
from .stability import pads_watch
from .wind import check_variant_has_wind


@dataclass(frozen=True)
class RunInputs:
    """Everything one run of a scenario's work cycle takes (SI), resolved once by :func:`resolve`."""

    scenario: Scenario  # where they came from (its phase windows give the run's indicators)
    module: object  # the generated variant module
    p: np.ndarray  # the parameter vector, the scenario's overrides and the caller's applied
    grid: Grid  # step, recording interval, end time
    stop: Stop  # residual bound, deadline, the tipping watch of a model on pads
    initial: dict  # {coordinate: (offset, velocity)} added to the equilibrium before the first step
    pieces: list | None  # [(k, p_k)]: a gust series' later parameter vectors; None for a steady wind
    reference: Callable | None  # the drive reference of a run along drive profiles; None: the law
    drives_label: str | None  # what the run's summary names the drive profiles by


def resolve(variant: str, scenario: Scenario, step: float | None = None, t_end: float | None = None,
            parameters: dict | None = None, drives=None, deadline: float | None = None) -> RunInputs:
    """The inputs of a run of ``variant`` for ``scenario`` (the arguments of :func:`~.simulation.simulate`).

    Raises
    ------
    UserError
        A parameter the variant does not have, a gust series on a variant without wind or with
        ``drives``, or a wrong step or drive profile file.
    """
    module = scenario.machine.module(variant)
    settings = scenario.run_settings(module, step)
    p = _vector(module, settings.overrides, parameters)
    end = settings.t_end if t_end is None else float(t_end)
    pieces = _pieces(module, settings.wind_pieces, p, scenario.source)
    grid = Grid(settings.step, settings.record_interval, end)
    if drives is None:
        return RunInputs(scenario, module, p, grid, Stop(max_residual=settings.max_residual, deadline=deadline,
                                                         watch=pads_watch(module.OUTPUTS)),
                         settings.initial, pieces, None, None)
    if pieces:  # the driven units take the wind of one piece (codegen/function_registry.py _at_wind_time)
        raise UserError(f"{scenario.source}: wind.gusts cannot be run with a drives file (allowed: a steady "
                        f"[wind] with --drives, or the gust series with the scenario's own drive law)")
    p, reference, profiles_end, label = drive_inputs(drives, module, p)
    if t_end is None:  # the run goes on until the last phase and the last profile have ended
        grid = Grid(settings.step, settings.record_interval, max(end, profiles_end))
    return RunInputs(scenario, module, p, grid, Stop(max_residual=settings.max_residual), settings.initial, None,
                     reference, label)


def run_parameters(module, scenario: Scenario, parameters: dict | None = None) -> np.ndarray:
    """The parameter vector of ``module`` for ``scenario``, then ``parameters`` (SI) applied last."""
    return _vector(module, scenario.parameter_overrides(module.VARIANT), parameters)


def _vector(module, overrides: dict, parameters: dict | None) -> np.ndarray:
    # A scenario may set parameters of other variants (one file serves the
    # whole report); validation has already checked that each belongs to one.
    mine = {k: v for k, v in overrides.items() if k in module.PARAMETERS}
    mine.update(parameters or {})
    try:
        return module.parameters(**mine)
    except KeyError as err:
        raise UserError(str(err.args[0])) from None


def _pieces(module, pieces: list | None, p: np.ndarray, source: str) -> list | None:
    """The parameter vectors of a gust series' later pieces, ``[(k, p_k), ...]`` (None for a steady wind or calm).

    ``p_k`` is ``p`` with the piece's wind parameters (:meth:`Scenario.wind_pieces
    <cranegen.study.cycle.scenario.Scenario.wind_pieces>`); the first piece's are already in ``p``.
    """
    if not pieces:
        return None
    names = list(module.PARAMETERS)
    check_variant_has_wind(names, module.VARIANT, source)  # a calm load cannot follow the gusts
    out = []
    for k, wind in pieces[1:]:
        pk = np.array(p, dtype=float)
        for name, value in wind.items():
            pk[names.index(name)] = value
        out.append((k, pk))
    return out
