"""Driven runs at compiled speed (issue 23): the compiled loop of ``driven_block.c`` is the CasADi graph's
stepping, and a file of the law's own motions run with ``--drives`` is the law run.

Timing is not tested here: ``make bench`` measures the law run and the ``--drives`` run side by side.
"""

from __future__ import annotations

import numpy as np
import pytest

from cranegen.cli import main
from cranegen.engine import Grid, Stop, run
from cranegen.engine.driven import DrivenStepper, law_reference
from cranegen.engine.integrate import RunStatus
from cranegen.errors import UserError
from cranegen.study.cycle import profiles as dp
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.cycle.run_inputs import run_parameters
from cranegen.study.cycle.simulation import simulate
from cranegen.study.cycle.machine import builtin_machine

pytestmark = pytest.mark.slow


# -- profiles as numbers ---------------------------------------------------------------------------

def test_spline_pieces_are_the_b_spline():
    """Horner on the polynomial pieces gives the Cox–de Boor values (s, ṡ, s̈), to rounding."""
    rng = np.random.default_rng(23)
    free = np.sort(rng.uniform(-0.1, 1.1, 12))
    prof = dp.spline_profile("d1", 2.0, 7.5, 0.3, 1.1, free)
    t = np.concatenate([np.linspace(1.0, 8.5, 40001), [2.0, 7.5, np.nextafter(7.5, 0)]])
    tau = (t - 2.0) / 5.5
    x, inside = np.clip(tau, 0, 1), (tau >= 0) & (tau < 1)
    c, T = np.asarray(prof.coefficients), 5.5
    ref = (np.where(tau < 0, 0, np.where(tau >= 1, 1, dp.basis(prof.knots, 5, x) @ c)),
           np.where(inside, dp.basis(prof.knots, 5, x, 1) @ c / T, 0),
           np.where(inside, dp.basis(prof.knots, 5, x, 2) @ c / T**2, 0))
    for a, b in zip(ref, prof.normalised(t)):
        assert b.shape == t.shape
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(a))  # measured 2e-13 (s̈), 7e-16 (s)
    assert [float(v) for v in prof.normalised(np.array(1.0))] == [0.0, 0.0, 0.0]  # 0-d times


def test_the_ramped_law_of_a_file_is_the_generated_one():
    """``parameter_profiles`` of the calibrated cycle (ramped laws) against the generated drive_reference."""
    from cranegen.generated import lumped

    p = run_parameters(lumped, default_scenario(builtin_machine()))
    profiles = {prof.drive: prof for prof in dp.parameter_profiles(lumped, p)}
    assert {prof.law for prof in profiles.values()} == {"ramped"}
    t = np.linspace(0.0, 20.0, 200001)
    law = law_reference(lumped, p)(t)
    ours = dp.profile_reference(profiles, list(lumped.DRIVE_RECORDS), lambda tt: np.zeros((*tt.shape, 12)))(t)
    scale = np.max(np.abs(law), axis=0)
    assert np.max(np.abs(law - ours) / np.maximum(scale, 1.0)) < 1e-12


def test_a_ramp_outside_its_range_is_refused(tmp_path):
    from cranegen.generated import lumped

    prof = dp.law_profile("d2", "ramped", 0.0, 1.5, 0.38, 0.6, ramp=0.7)
    f = dp.write_profiles(tmp_path / "bad.json", [prof])
    with pytest.raises(UserError, match=r"drives.d2: 'ramp' = 0.7 must be in \(0, 0.5\]"):
        dp.read_profiles(f, lumped.DRIVE_RECORDS)


# -- the compiled loop -----------------------------------------------------------------------------

def test_compiled_loop_equals_the_casadi_graph():
    """The same RK4 as the CasADi graph of DrivenStepper, operation for operation: equal bit for bit
    (on the C back end both call the same compiled rhs_driven), with a spline profile and the law."""
    from cranegen.generated import lumped

    p = lumped.parameters()
    prof = dp.spline_profile("d1", 0.2, 2.7, lumped.PARAMETERS["d1_start"][0], 0.9,
                             np.linspace(0.0, 1.0, 14)[1:-1] ** 1.3)
    p[list(lumped.PARAMETERS).index("d1_end")] = 0.9
    ref = dp.profile_reference({"d1": prof}, list(lumped.DRIVE_RECORDS), law_reference(lumped, p))
    fast = run(lumped, p, Grid(1e-3, 1e-2, 3.0), reference=ref)
    graph = run(lumped, p, Grid(1e-3, 1e-2, 3.0), reference=ref, stepper=DrivenStepper(lumped))
    assert fast.extra["stepping"] == "compiled loop" and graph.extra["stepping"] == "casadi graph"
    assert fast.complete and fast.X.shape == graph.X.shape
    assert np.array_equal(fast.X, graph.X) and np.array_equal(fast.Y, graph.Y)


def test_compiled_loop_stops_where_the_graph_does():
    """A residual bound below the run's: both stop as diverged at the same row and say the same."""
    from cranegen.generated import lumped

    p = lumped.parameters()
    ref = law_reference(lumped, p)
    grid, stop = Grid(1e-3, 1e-3, 9.0), Stop(max_residual=1e-9)
    fast = run(lumped, p, grid, stop, reference=ref)
    graph = run(lumped, p, grid, stop, reference=ref, stepper=DrivenStepper(lumped))
    assert fast.status is graph.status is RunStatus.DIVERGED
    assert fast.failure == graph.failure and np.array_equal(fast.t, graph.t)


# -- a file of the law's own motions is the law run --------------------------------------------------

@pytest.mark.parametrize("variant, t_end", [("lumped", None), ("box", 4.0)])
def test_driven_run_of_the_laws_own_file_is_the_law_run(tmp_path, variant, t_end):
    """``simulate --drives`` of the cycle's own motions (``parameter_profiles``: the calibrated ramped laws,
    evaluated in numpy) against the law run (the same laws inside the generated rhs): the whole
    calibrated cycle on lumped, its first 4 s (lifting, telescoping) on the box at 0.1 ms.

    Tolerances (measured): every state within 1e-11 of its largest magnitude (6e-13), every output
    within 1e-10 of the largest output (3e-12), the phase indicators within 1e-11 relative (1e-13),
    the constraint residual's maximum within 1e-6 relative (2e-8) — rounding, amplified by the stiff
    supports, and nothing else.
    """

    sc = default_scenario(builtin_machine())
    module = builtin_machine().module(variant)
    f = dp.write_profiles(tmp_path / "law.json", dp.parameter_profiles(module, run_parameters(module, sc)))
    law = simulate(variant, sc, t_end=t_end)
    run = simulate(variant, sc, t_end=t_end, drives=f)
    assert run.complete and run.extra["stepping"] == "compiled loop" and run.X.shape == law.X.shape
    scale = np.maximum(np.max(np.abs(law.X), axis=0), 1.0)
    assert np.max(np.abs(run.X - law.X) / scale) < 1e-11
    assert np.max(np.abs(run.Y - law.Y)) < 1e-10 * np.max(np.abs(law.Y))
    for a, b in zip(run.indicators(), law.indicators(), strict=True):
        for key in ("E_max", "E_mean", "E_dev"):
            assert a[key] == pytest.approx(b[key], rel=1e-11)
    assert run.audit()["max_constraint_residual"] == pytest.approx(law.audit()["max_constraint_residual"], rel=1e-6)


def test_simulate_drives_runs_the_compiled_loop(tmp_path):
    """The command: ``simulate lumped --drives`` of the law's own file writes the law run's indicators."""
    import json

    from cranegen.generated import lumped

    sc = default_scenario(builtin_machine())
    f = dp.write_profiles(tmp_path / "law.json", dp.parameter_profiles(lumped, run_parameters(lumped, sc)))
    assert main(["simulate", "lumped", "-o", str(tmp_path / "law"), "-q", "--no-timeseries"]) == 0
    assert main(["simulate", "lumped", "--drives", str(f), "-o", str(tmp_path / "drv"), "-q", "--no-timeseries"]) == 0
    a, b = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("law", "drv"))
    for pa, pb in zip(a["phases"], b["phases"], strict=True):
        assert pb["E_max"] == pytest.approx(pa["E_max"], rel=1e-11)
