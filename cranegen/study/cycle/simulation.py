"""One run of a scenario's work cycle: its inputs resolved once, then the engine's run.

:func:`simulate` is what the commands, the report, the calibration and the
sweeps call: :func:`~.run_inputs.resolve` reads the scenario once into the
run's inputs, which go to the engine's one entry point
(:func:`cranegen.engine.run`; :func:`simulate_many`: :func:`cranegen.engine.run_many`).
Its :class:`CycleRun` is the engine's :class:`~cranegen.engine.integrate.Run`
plus the scenario, which gives the phase windows for the indicators.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from pathlib import Path

from ... import engine
from ...engine import Run, RunStatus, Stop
from ...errors import NumericalFailure
from . import indicators as ind
from .progress import Progress
from .run_inputs import RunInputs, resolve
from .scenario import Scenario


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
    if any(sc.machine is not scenarios[0].machine for sc in scenarios):
        raise ValueError("simulate_many: the scenarios are for different machines")
    inputs = [resolve(variant, sc, step) for sc in scenarios]
    if any(i.pieces or i.initial for i in inputs):
        # the batched block holds each lane's parameters through a call, and starts every lane from its
        # statics at rest: gust series and starts away from rest ([initial]) run one at a time
        return [_run_or_failure(i, timeout) for i in inputs]
    if len({i.grid.record_interval for i in inputs}) > 1 or len({i.stop.max_residual for i in inputs}) > 1:
        raise ValueError("simulate_many: the scenarios differ in record_interval or max_residual")
    h = inputs[0].grid.step  # the lanes step together: the first scenario's step
    runs = engine.run_many(inputs[0].module, [i.p for i in inputs], [replace(i.grid, step=h) for i in inputs],
                           Stop(max_residual=inputs[0].stop.max_residual, timeout=timeout))
    return [r if not isinstance(r, Run) else CycleRun(**vars(r), scenario=sc) for r, sc in zip(runs, scenarios)]


def _run_or_failure(inputs: RunInputs, timeout: float | None):
    """:func:`run_resolved` of ``inputs`` within ``timeout`` s, or the NumericalFailure of its statics (as
    :func:`simulate_many` hands them back)."""
    try:
        return run_resolved(inputs if timeout is None else replace(inputs, stop=replace(inputs.stop, timeout=timeout)))
    except NumericalFailure as err:
        return err


def simulate(variant: str, scenario: Scenario, step: float | None = None,
             progress: bool = False, t_end: float | None = None, parameters: dict | None = None,
             drives: str | Path | None = None, deadline: float | None = None) -> CycleRun:
    """Run the work cycle of ``scenario`` for ``variant``: :func:`~.run_inputs.resolve`, then :func:`cranegen.engine.run`.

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
    return run_resolved(resolve(variant, scenario, step, t_end, parameters, drives, deadline), progress)


def run_resolved(inputs: RunInputs, progress: bool = False) -> CycleRun:
    """The engine's run of resolved ``inputs`` (:func:`~.run_inputs.resolve`), as a :class:`CycleRun`."""
    # the study's progress (timed lines off a terminal), not the engine's bare bar
    bar = functools.partial(Progress, unit="sample", ticking=True, final=False) if progress else False
    run = engine.run(inputs.module, inputs.p, inputs.grid, inputs.stop, initial=inputs.initial,
                     reference=inputs.reference, pieces=inputs.pieces, progress=bar)
    if inputs.drives_label is not None:
        run.extra["drives_file"] = inputs.drives_label
    _record_inputs(run, inputs.module, inputs.p)
    return CycleRun(**vars(run), scenario=inputs.scenario)


def _record_inputs(run: Run, module, p) -> None:
    """What made the run, for its summary: the model's name and fingerprint and every parameter (SI)."""
    run.extra["model"] = {"name": module.MODEL_NAME, "fingerprint": module.MODEL_FINGERPRINT}
    run.extra["parameters"] = dict(zip(module.PARAMETERS, map(float, p)))
