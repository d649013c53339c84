"""One run of a scenario's work cycle: the scenario becomes parameters, the engine integrates.

:func:`simulate` is what the commands, the report, the calibration and the
sweeps call; it hands the engine's one entry point (:func:`cranegen.engine.run`) its grid and stop
settings.  Its :class:`CycleRun` is the engine's :class:`~cranegen.engine.integrate.Run`
plus the scenario, which gives the phase windows for the indicators.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ... import engine
from ...engine import Grid, Run, RunStatus, Stop
from ...errors import NumericalFailure, UserError
from . import indicators as ind
from .progress import Progress
from .scenario import Scenario
from .stability import has_pads, tipping_watch
from .wind import check_variant_has_wind


@dataclass
class CycleRun(Run):
    """A :class:`~cranegen.engine.integrate.Run` of a scenario's work cycle."""

    scenario: Scenario | None = None

    def indicators(self) -> list[dict]:
        """``E_max``, ``E_mean``, ``E_dev`` (J) of every phase the run finished before it stopped.

        A diverged run's phase of divergence (the one whose window holds its
        offending last row) and the later phases have none: energies on the
        way to a blow-up are not indicators of the crane.
        """
        # a diverged run's last row is the offending one: the phase holding it diverged, and has no indicators
        t_valid = self.t[-2] if self.status is RunStatus.DIVERGED and len(self.t) > 1 else self.t[-1]
        windows = [(n, a, b) for n, a, b in self.scenario.windows if b <= t_valid + 1e-9]
        if not windows:  # stopped before the first phase ended
            return []
        return ind.phase_indicators(self.t, self.load_energy, windows)


def simulate_many(variant: str, scenarios: list[Scenario], step: float | None = None,
                  timeout: float | None = None) -> list:
    """Run the work cycles of ``scenarios`` for ``variant`` with the batched block, several runs at once.

    Each result equals :func:`simulate` of that scenario at ``step`` (the same
    rows: :mod:`cranegen.engine.batched`), or is the NumericalFailure of its
    statics.  The scenarios must share the recording interval and the
    residual bound (a sweep's runs do); each has its own end time.  ``step``
    defaults to the first scenario's step of the variant; ``timeout`` is the
    wall-clock seconds each group of lanes may take.
    """
    module = scenarios[0].machine.module(variant)
    if any(sc.wind_pieces() or sc.initial_for(variant) for sc in scenarios):
        # the batched block holds each lane's parameters through a call, and starts every lane from its
        # statics at rest: gust series and starts away from rest ([initial]) run one at a time
        return [_simulate_or_failure(variant, sc, step, timeout) for sc in scenarios]
    if any(sc.machine is not scenarios[0].machine for sc in scenarios):
        raise ValueError("simulate_many: the scenarios are for different machines")
    recs = {sc.record_interval for sc in scenarios}
    bounds = {sc.max_residual for sc in scenarios}
    if len(recs) > 1 or len(bounds) > 1:
        raise ValueError("simulate_many: the scenarios differ in record_interval or max_residual")
    ps = [run_parameters(module, sc) for sc in scenarios]
    h = scenarios[0].checked_step(step, "step") if step is not None else scenarios[0].step(variant)
    rec = recs.pop()
    runs = engine.run_many(module, ps, [Grid(h, rec, sc.t_end) for sc in scenarios],
                           Stop(max_residual=bounds.pop(), timeout=timeout))
    return [r if not isinstance(r, Run) else CycleRun(**vars(r), scenario=sc) for r, sc in zip(runs, scenarios)]


def _simulate_or_failure(variant: str, scenario: Scenario, step: float | None, timeout: float | None):
    """:func:`simulate`, or the NumericalFailure of its statics (as :func:`simulate_many` hands them back)."""
    import time

    try:
        return simulate(variant, scenario, step, deadline=None if timeout is None else time.perf_counter() + timeout)
    except NumericalFailure as err:
        return err


def run_parameters(module, scenario: Scenario, parameters: dict | None = None):
    """The parameter vector of ``module`` for ``scenario``, then ``parameters`` (SI) applied last."""
    # A scenario may set parameters of other variants (one file serves the
    # whole report); validation has already checked that each belongs to one.
    overrides = {k: v for k, v in scenario.parameter_overrides(module.VARIANT).items()
                 if k in module.PARAMETERS}
    overrides.update(parameters or {})
    try:
        return module.parameters(**overrides)
    except KeyError as err:
        raise UserError(str(err.args[0])) from None


def simulate(variant: str, scenario: Scenario, step: float | None = None,
             progress: bool = False, t_end: float | None = None, parameters: dict | None = None,
             drives: str | Path | None = None, deadline: float | None = None) -> CycleRun:
    """Run the work cycle of ``scenario`` for ``variant``.

    Parameters
    ----------
    variant : a variant of the machine's package ("lumped", "sphere", "box")
    scenario : validated scenario; its machine is the one run (``default_scenario(machine)``: the
        package's calibrated cycle)
    step : RK4 step in s (default: the scenario's step for the variant)
    progress : show progress on stderr: a bar on a terminal, else a line every
        :func:`~cranegen.study.cycle.progress.progress_seconds` (:class:`~cranegen.study.cycle.progress.Progress`)
    t_end : stop earlier than the end of the last phase (s)
    parameters : extra runtime parameter overrides (SI), applied last
    drives : a drive profile file (:mod:`cranegen.study.cycle.profiles`, as
        ``cranegen optimize`` writes them), or its profiles ``{drive: Profile}``:
        its drives follow their profiles (start and end strokes included), the
        others the scenario's law; the run goes on until the last phase and the
        last profile have ended
    deadline : ``time.perf_counter()`` at which the run stops as timed out (without ``drives``)

    Returns
    -------
    CycleRun
        ``status`` says whether it completed; a diverged or interrupted run
        keeps the part computed so far.
    """
    module = scenario.machine.module(variant)
    h = scenario.checked_step(step, "step") if step is not None else scenario.step(variant)
    p = run_parameters(module, scenario, parameters)
    end = scenario.t_end if t_end is None else float(t_end)
    if progress:  # the study's progress (timed lines off a terminal), not the engine's bare bar
        progress = _progress_factory
    pieces = wind_pieces(module, scenario, p)
    if drives is None:
        watch = tipping_watch(module.OUTPUTS) if has_pads(module.OUTPUTS) else None
        run = engine.run(module, p, Grid(h, scenario.record_interval, end),
                         Stop(max_residual=scenario.max_residual, deadline=deadline, watch=watch),
                         initial=scenario.initial_for(variant), pieces=pieces, progress=progress)
        _record_inputs(run, module, p)
        return CycleRun(**vars(run), scenario=scenario)
    from ...engine.driven import law_reference
    from .profiles import profile_reference, read_profiles

    if pieces:  # the driven units take the wind of one piece (codegen/function_registry.py _at_wind_time)
        raise UserError(f"{scenario.source}: wind.gusts cannot be run with a drives file (allowed: a steady "
                        f"[wind] with --drives, or the gust series with the scenario's own drive law)")

    # a file, or profiles already read ({drive: Profile}, as the anti-sway study's whole-cycle check has them)
    profiles = dict(drives) if isinstance(drives, dict) else read_profiles(drives, module.DRIVE_RECORDS)
    names = list(module.PARAMETERS)
    for name, prof in profiles.items():  # the statics and the held values follow the profile's strokes
        p[names.index(f"{name}_start")], p[names.index(f"{name}_end")] = prof.start, prof.end
    if t_end is None:
        end = max(end, *(prof.t_end for prof in profiles.values()))
    ref = profile_reference(profiles, list(module.DRIVE_RECORDS), law_reference(module, p))
    run = engine.run(module, p, Grid(h, scenario.record_interval, end), Stop(max_residual=scenario.max_residual),
                     reference=ref, initial=scenario.initial_for(variant), progress=progress)
    run.extra["drives_file"] = "(profiles)" if isinstance(drives, dict) else Path(drives).name
    _record_inputs(run, module, p)
    return CycleRun(**vars(run), scenario=scenario)


def _progress_factory(total: int, label: str) -> Progress:
    """The engine's bar over ``total`` recorded samples of a run, labelled ``label``."""
    return Progress(total, label, "sample", ticking=True, final=False)


def wind_pieces(module, scenario: Scenario, p) -> list | None:
    """The parameter vectors of a gust series' later pieces, ``[(k, p_k), ...]`` (None for a steady wind or calm).

    ``p_k`` is ``p`` with the piece's wind parameters (:meth:`Scenario.wind_pieces`);
    the first piece's are already in ``p``.
    """
    pieces = scenario.wind_pieces()
    if not pieces:
        return None
    names = list(module.PARAMETERS)
    check_variant_has_wind(names, module.VARIANT, scenario.source)  # a calm load cannot follow the gusts
    out = []
    for k, wind in pieces[1:]:
        pk = np.array(p, dtype=float)
        for name, value in wind.items():
            pk[names.index(name)] = value
        out.append((k, pk))
    return out


def _record_inputs(run: Run, module, p) -> None:
    """What made the run, for its summary: the model's name and fingerprint and every parameter (SI)."""
    run.extra["model"] = {"name": module.MODEL_NAME, "fingerprint": module.MODEL_FINGERPRINT}
    run.extra["parameters"] = dict(zip(module.PARAMETERS, map(float, p)))
