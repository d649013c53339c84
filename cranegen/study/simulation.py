"""One run of a scenario's work cycle: the scenario becomes parameters, the engine integrates.

:func:`simulate` is what the commands, the report, the calibration and the
sweeps call.  Its :class:`CycleRun` is the engine's :class:`~cranegen.engine.integrate.Run`
plus the scenario, which gives the phase windows for the indicators.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..engine.integrate import Run, integrate
from ..engine.variant import load_variant
from ..errors import UserError
from . import indicators as ind
from .scenario import Scenario, default_scenario


@dataclass
class CycleRun(Run):
    """A :class:`~cranegen.engine.integrate.Run` of a scenario's work cycle."""

    scenario: Scenario | None = None

    def indicators(self) -> list[dict]:
        """``E_max``, ``E_mean``, ``E_dev`` (J) of every phase the run reached the end of."""
        windows = [(n, a, b) for n, a, b in self.scenario.windows if b <= self.t[-1] + 1e-9]
        if not windows:  # stopped before the first phase ended
            return []
        return ind.phase_indicators(self.t, self.load_energy, windows)


def simulate(variant: str, scenario: Scenario | None = None, step: float | None = None,
             progress: bool = False, t_end: float | None = None, parameters: dict | None = None) -> CycleRun:
    """Run the work cycle of ``scenario`` for ``variant``.

    Parameters
    ----------
    variant : a variant of the generated package ("lumped", "sphere", "box")
    scenario : validated scenario (default: the built-in calibrated cycle)
    step : RK4 step in s (default: the scenario's step for the variant)
    progress : show a progress bar on stderr
    t_end : stop earlier than the end of the last phase (s)
    parameters : extra runtime parameter overrides (SI), applied last

    Returns
    -------
    CycleRun
        ``status`` says whether it completed; a diverged or interrupted run
        keeps the part computed so far.
    """
    scenario = scenario or default_scenario()
    module = load_variant(variant)
    h = scenario.checked_step(step, "step") if step is not None else scenario.step(variant)
    # A scenario may set parameters of other variants (one file serves the
    # whole report); validation has already checked that each belongs to one.
    overrides = {k: v for k, v in scenario.parameter_overrides().items() if k in module.PARAMETERS}
    overrides.update(parameters or {})
    try:
        p = module.parameters(**overrides)
    except KeyError as err:
        raise UserError(str(err.args[0])) from None
    end = scenario.t_end if t_end is None else float(t_end)
    run = integrate(module, p, h, scenario.record_interval, end, scenario.max_residual, progress)
    return CycleRun(**vars(run), scenario=scenario)
