"""Anti-sway in the whole cycle (issue 23, item 4): a phase started where the cycle leaves the crane, the
whole-cycle check of `optimize all`, and `--phase-start cycle` designs that still the carried swing."""

from __future__ import annotations

import csv
from types import SimpleNamespace

import numpy as np
import pytest

from cranegen.cli import main
from cranegen.study.antisway import optimize as antisway
from cranegen.study.cycle import profiles as dp
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.cycle.machine import builtin_machine


def _cycloids(setups):
    return {ph: dp.law_profile(s.drive, "cycloidal", s.t_start, s.t_end, s.start, s.end) for ph, s in setups.items()}


@pytest.fixture(scope="module")
def lumped_cycle():
    sc = default_scenario(builtin_machine())
    phases = sorted(antisway.drive_phases(builtin_machine()), key=lambda ph: antisway.phase_setup("lumped", ph, sc).t_start)
    setups = {ph: antisway.phase_setup("lumped", ph, sc) for ph in phases}
    return sc, phases, setups, _cycloids(setups)


def test_a_chained_phase_is_the_cycle_at_that_phase(lumped_cycle):
    """Two independent ways to the swing a move leaves inside the cycle agree: a phase started by
    chain_start (the cycle run to the move's start, then the phase alone) and the whole cycle run by
    simulate with the same profiles, measured over the same second after the move (telescoping and
    rotation, whose quiet time after the move is longer than that second).  The first phase chained is
    the phase from rest; later ones are not (the earlier moves' swing is carried in)."""
    sc, phases, setups, cyc = lumped_cycle
    studies = [SimpleNamespace(phase=ph, profiles={"cycloidal": cyc[ph]}) for ph in phases]
    whole = {r["phase"]: r for r in antisway.whole_cycle(studies, ("lumped",), sc)}
    earlier = {}
    for ph in phases:
        s = setups[ph]
        chained = antisway.chain_start(s, dict(earlier))
        ev = antisway.evaluate(chained, cyc[ph], "cycloidal", earlier=dict(earlier))
        rest = antisway.evaluate(s, cyc[ph], "cycloidal")
        if ph == phases[0]:
            # the calibrated cycle holds the crane at rest for the first move's rest before it (0.97 ms):
            # the chained start is the statics held that long, equal to RK4's rounding (measured 2e-12)
            assert np.allclose(chained.x_start, s.x_start, rtol=0, atol=1e-10)
            assert ev.residual_energy_J == pytest.approx(rest.residual_energy_J, rel=1e-10)
        else:
            assert not np.allclose(chained.x_start, s.x_start)
            assert abs(ev.residual_energy_J - rest.residual_energy_J) > 0.1 * rest.residual_energy_J
        w = whole[ph]
        if w["window_end_s"] - w["window_start_s"] >= antisway.OBSERVE_S - 1e-9:
            # the chained run steps at t_start / n, the whole cycle on the grid from 0: rounding of RK4
            assert ev.residual_energy_J == pytest.approx(w["residual_energy_J"], rel=1e-6), ph
        earlier[s.drive] = cyc[ph]
    assert {r["phase"] for r in whole.values() if r["window_end_s"] - r["window_start_s"] >= 1 - 1e-9} \
        >= {"telescoping", "rotation"}


def test_whole_cycle_check_runs_only_sets_that_do_not_overlap(lumped_cycle):
    """A shaped move runs past its window into the next move: that set is left out of the check; the
    cycloidal set is its own base (ratio 1, within)."""
    sc, phases, setups, cyc = lumped_cycle
    shaped = {ph: dp.Profile(p.drive, "shaped", p.t_start, p.start, p.end, law="cycloidal",
                             base_duration=p.duration, impulses=[(0.0, 0.5), (1.3, 0.5)]) for ph, p in cyc.items()}
    studies = [SimpleNamespace(phase=ph, profiles={"cycloidal": cyc[ph], "zv": shaped[ph]}) for ph in phases]
    assert set(antisway.cycle_sets(studies)) == {"cycloidal"}
    rows = antisway.whole_cycle(studies, ("lumped",), sc)
    assert {r["profile"] for r in rows} == {"cycloidal"} and len(rows) == len(phases)
    assert all(r["ratio_to_cycloidal"] == 1.0 and r["within_cycloid"] for r in rows)
    # the residual after each move is the swing's energy, positive, and the quiet window lies between moves
    starts = sorted(p.t_start for p in cyc.values())
    for r in rows:
        assert r["residual_energy_J"] > 0
        assert r["window_end_s"] > r["window_start_s"]
        assert not any(r["window_start_s"] < t < r["window_end_s"] - 1e-9 for t in starts)


def test_phase_start_cycle_refuses_sensitivity_curves(tmp_path, capsys):
    assert main(["optimize", "all", "--phase-start", "cycle", "--sensitivity", "7", "-o", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "--phase-start cycle" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
@pytest.mark.audit
def test_optimize_all_in_the_cycle_leaves_no_more_than_the_cycloid(tmp_path):
    """Issue 23's item 4: `optimize all --phase-start cycle`, robust over lumped, sphere and box: in a run of
    the whole cycle with the designed drives every move leaves no more residual swing than the cycloidal
    set's on every load model, and rotation and lowering, which have a pendulum period or more, still the
    swing the earlier phases carry in to below 1 % of the cycloid's.  About 5 min."""
    out = tmp_path / "cycle"
    assert main(["optimize", "all", "--design", "lumped,sphere,box", "--phase-start", "cycle", "-o", str(out),
                 "-q"]) == 0
    rows = list(csv.DictReader(open(out / "cycle.csv")))
    assert {r["profile"] for r in rows} == {"cycloidal", "optimized", "robust"}
    robust = [r for r in rows if r["profile"] == "robust"]
    assert {(r["phase"], r["evaluated_model"]) for r in robust} == \
        {(ph, v) for ph in antisway.drive_phases(builtin_machine()) for v in ("lumped", "sphere", "box")}
    assert all(r["within_cycloid"] == "True" for r in robust), robust
    for r in robust:
        if r["phase"] in ("lowering", "rotation"):
            assert float(r["ratio_to_cycloidal"]) < 0.01, r
    table = list(csv.DictReader(open(out / "antisway.csv")))
    assert all(r["solver_status"] in antisway.CONVERGED for r in table if r["profile"] == "robust")


def test_a_hang_depth_moves_the_box_slings_and_its_pendulum():
    """The sensitivity curves and uncertain samples change hang_depth alone; on the box that must lengthen
    the slings too (with_slings), or its pendulum would not change.  The nominal depth gives the model's own
    sling length exactly, an explicit sling length is kept, the lumped model is untouched, and 1.2× the
    depth lengthens the box's lowest pendulum period by about √1.2 (measured within 2 % of it on lumped)."""
    sc = default_scenario(builtin_machine())
    base = antisway.phase_setup("box", "rotation", sc)
    P = list(base.module.PARAMETERS)
    D, ell = base.p[P.index("hang_depth")], base.p[P.index("sling_length")]
    same = antisway.phase_setup("box", "rotation", sc, parameters={"hang_depth": D})
    assert same.p[P.index("sling_length")] == ell
    deeper = antisway.phase_setup("box", "rotation", sc, parameters={"hang_depth": 1.2 * D})
    assert deeper.p[P.index("sling_length")] > 1.15 * ell
    kept = antisway.phase_setup("box", "rotation", sc, parameters={"hang_depth": 1.2 * D, "sling_length": ell})
    assert kept.p[P.index("sling_length")] == ell
    ratio_box = antisway.pendulum_mode(deeper)["period_s"] / antisway.pendulum_mode(base)["period_s"]
    lumped = antisway.phase_setup("lumped", "rotation", sc)
    Dl = lumped.p[list(lumped.module.PARAMETERS).index("hang_depth")]
    ratio_lumped = (antisway.pendulum_mode(antisway.phase_setup("lumped", "rotation", sc,
                                                                parameters={"hang_depth": 1.2 * Dl}))["period_s"]
                    / antisway.pendulum_mode(lumped)["period_s"])
    assert ratio_lumped == pytest.approx(1.2 ** 0.5, rel=0.02)
    assert ratio_box == pytest.approx(1.2 ** 0.5, rel=0.05), (ratio_box, ratio_lumped)
