"""Anti-sway profiles (issue 13): driven runs, splines, exact gradients, shapers, the optimize command."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from cranegen.cli import main
from cranegen.errors import UserError
from cranegen.study.cycle import profiles as dp
from cranegen.study.cycle.machine import builtin_machine
from cranegen.study.cycle.scenario import default_scenario

pytestmark = pytest.mark.slow


# -- splines and laws: numbers only ------------------------------------------------------------

@pytest.mark.parametrize("derivative", [1, 2])
def test_bspline_derivatives_are_the_derivatives_of_the_basis(derivative):
    knots = dp.clamped_knots(18)
    tau = np.linspace(0.0, 1.0, 4001)
    B, lower = dp.basis(knots, 5, tau, derivative), dp.basis(knots, 5, tau, derivative - 1)
    assert np.allclose(dp.basis(knots, 5, tau).sum(axis=1), 1.0, atol=1e-14)  # partition of unity
    fd = (lower[2:] - lower[:-2]) / (tau[2:] - tau[:-2])[:, None]
    assert np.max(np.abs(B[1:-1] - fd)) < 2e-4 * np.max(np.abs(B))


def test_spline_profile_rests_at_both_ends():
    c = np.linspace(0.05, 0.95, 12)
    prof = dp.spline_profile("d2", 1.0, 3.0, 0.38, 0.68, c)
    r, rd, rdd = prof.evaluate(np.array([0.5, 1.0, 3.0, 4.0]))
    assert r.tolist() == pytest.approx([0.38, 0.38, 0.68, 0.68], abs=1e-15)
    assert np.max(np.abs(rd)) == 0.0 and np.max(np.abs(rdd)) == 0.0
    _, rd_in, rdd_in = prof.evaluate(np.array([1.0 + 1e-7, 3.0 - 1e-7]))
    assert np.max(np.abs(rd_in)) < 1e-9 and np.max(np.abs(rdd_in)) < 1e-4


def test_numpy_laws_equal_the_generated_drive_reference():
    from cranegen.generated import lumped

    t = np.linspace(6.9, 13.5, 157)
    for index, name in enumerate(lumped.DRIVE_LAWS[:3]):  # the shared laws (ramped is a drive's own: profiles.py)
        # d1 of the calibrated crane has a law of its own: set it, not the shared drive_law
        p = lumped.parameters(**{"d1_law" if "d1_law" in lumped.PARAMETERS else "drive_law": float(index)})
        P = list(lumped.PARAMETERS)
        t0, t1 = p[P.index("d1_t_start")], p[P.index("d1_t_end")]
        a, b = p[P.index("d1_start")], p[P.index("d1_end")]
        ours = dp.law_profile("d1", name, t0, t1, a, b).evaluate(t)
        for k, ti in enumerate(t):
            theirs = [lumped.drive_reference(ti, p)[j][0] for j in range(3)]
            assert [o[k] for o in ours] == pytest.approx(theirs, rel=1e-12, abs=1e-12)


def test_profile_file_round_trip_and_errors(tmp_path):
    from cranegen.generated import lumped

    profs = [dp.spline_profile("d2", 0.0, 1.649, 0.38, 0.68, np.linspace(0, 1, 12)),
             dp.Profile("d1", "shaped", 7.3, np.pi / 2, 0.0, law="cycloidal", base_duration=5.0,
                        impulses=[(0.0, 0.5), (1.2, 0.5)])]
    path = dp.write_profiles(tmp_path / "d.json", profs, profile="test")
    back = dp.read_profiles(path, lumped.DRIVE_RECORDS)
    t = np.linspace(0, 15, 301)
    for p in profs:
        assert np.array_equal(np.array(back[p.drive].evaluate(t)), np.array(p.evaluate(t)))
    data = json.loads(path.read_text())
    cases = [
        (lambda d: d["drives"].update(d9=d["drives"]["d2"]), "unknown drive"),
        (lambda d: d["drives"]["d2"].update(kind="poly"), "'kind' must be"),
        (lambda d: d["drives"]["d2"]["coefficients"].__setitem__(0, 0.1), "first three coefficients"),
        (lambda d: d["drives"]["d2"].update(end=3.0), "outside the drive's limits"),
        (lambda d: d["drives"]["d1"]["impulses"].__setitem__(0, [0.0, 0.7]), "sum to 1"),
        (lambda d: d["drives"]["d2"].update(t_end="soon"), "'t_end' must be a finite number"),
    ]
    for change, message in cases:
        d = json.loads(json.dumps(data))
        change(d)
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps(d))
        with pytest.raises(UserError, match=message):
            dp.read_profiles(bad, lumped.DRIVE_RECORDS)


# -- the driven dynamics ------------------------------------------------------------------------

def test_driven_run_of_the_law_equals_the_compiled_law_run():
    """rhs_driven fed the law's reference is rhs: the same cycle to rounding."""
    from cranegen.engine import Grid, run
    from cranegen.engine.driven import law_reference
    from cranegen.generated import lumped

    p = lumped.parameters()
    a = run(lumped, p, Grid(1e-3, 1e-2, 9.0))
    b = run(lumped, p, Grid(1e-3, 1e-2, 9.0), reference=law_reference(lumped, p))
    assert b.complete and a.X.shape == b.X.shape
    assert np.max(np.abs(a.X - b.X)) < 1e-9
    assert np.max(np.abs(a.Y - b.Y)) < 1e-9 * np.max(np.abs(a.Y))
    # and audits the same: the driven run's constraint residual is the law run's (1.7e-8 at this step for
    # the calibrated cycle, whose short ramps make the jerk jump), its energy balance closes as tightly
    audit, law = b.audit(), a.audit()
    assert audit["max_constraint_residual"] == pytest.approx(law["max_constraint_residual"], rel=1e-6)
    assert audit["energy_balance_relative"] < 1e-6


@pytest.fixture(scope="module")
def lifting():
    from cranegen.study.antisway import optimize as antisway

    setup = antisway.phase_setup("lumped", "lifting", default_scenario(builtin_machine()))
    return setup, antisway.ResidualProblem(setup)


def test_gradient_equals_central_differences(lifting):
    """CasADi's reverse mode through every RK4 step against central differences, at three random points.

    The points keep the rope taut: where it goes slack (its tension is
    ``max(0, ·)``) the discrete objective has kinks and a difference quotient
    straddling one is no reference (at ±0.05 it does go slack, and there the
    two differ by percent).
    """
    from cranegen.engine import Grid, run as engine_run

    setup, problem = lifting
    rng = np.random.default_rng(13)
    c0 = problem.initial()
    for _ in range(3):
        c = c0 + 0.01 * rng.standard_normal(c0.size)
        grid = Grid(setup.step, setup.record_interval, setup.t_end + 1.0, t0=setup.t_start)
        run = engine_run(setup.module, setup.p, grid, reference=setup.reference(problem.profile(c)),
                         x0=setup.x_start)
        assert run.column("tension_rope").min() > 1e3
        J, g = (np.asarray(v).ravel() for v in problem.gradient(c))
        h = 1e-5
        fd = np.array([(float(problem.objective(c + h * e)) - float(problem.objective(c - h * e))) / (2 * h)
                       for e in np.eye(c.size)])
        assert np.linalg.norm(g - fd) <= 1e-6 * np.linalg.norm(fd), (g, fd)


def test_objective_is_the_evaluated_residual(lifting):
    """The optimiser's J at the cycloid fit is what the evaluation reports for that profile."""
    from cranegen.study.antisway import optimize as antisway

    setup, problem = lifting
    c = problem.initial()
    ev = antisway.evaluate(setup, problem.profile(c), "fit")
    assert float(problem.objective(c)) == pytest.approx(ev.residual_energy_J, rel=1e-9)
    assert ev.residual_energy_J > 0 and ev.audit["max_constraint_residual"] < 1e-8


def test_shapers_from_the_pendulum_mode_cut_the_rotation_swing():
    """The lowest mode is the rope pendulum (T = 2π√(L/g) within 1 %), and ZV, then ZVD, leave less swing."""
    from cranegen.generated import lumped
    from cranegen.study.antisway import optimize as antisway

    setup = antisway.phase_setup("lumped", "rotation", default_scenario(builtin_machine()))
    mode = antisway.pendulum_mode(setup)
    P = list(lumped.PARAMETERS)
    L = setup.p[P.index("hang_depth")]  # the calibrated crane's lumped rope is the hang depth long
    assert mode["period_s"] == pytest.approx(2 * np.pi * np.sqrt(L / setup.p[P.index("gravity")]), rel=0.01)
    res = {name: antisway.evaluate(setup, prof, name).residual_energy_J
           for name, prof in antisway.baselines(setup, mode).items()}
    assert res["zvd"] < res["zv"] < res["cycloidal"]
    assert res["zvd"] < 0.2 * res["cycloidal"]


# -- the command --------------------------------------------------------------------------------

@pytest.mark.audit
def test_optimize_lifting_then_simulate_the_profile(tmp_path, capsys):
    scenario = tmp_path / "limits.toml"
    scenario.write_text("[drive_limits]\nd2_cylinder1_m = [1.5, 3.0]\n")
    out = tmp_path / "opt"
    assert main(["optimize", "lifting", "--evaluate", "lumped", "--scenario", str(scenario), "--sensitivity", "0",
                 "-o", str(out), "-q"]) == 0
    rows = list(csv.DictReader(open(out / "antisway.csv")))
    by = {r["profile"]: r for r in rows}
    assert set(by) == {"cycloidal", "zv", "zvd", "ei", "optimized"}
    assert by["optimized"]["solver_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert by["cycloidal"]["solver_status"] == "-"
    opt = float(by["optimized"]["residual_energy_J"])
    assert float(by["optimized"]["ratio_to_cycloidal"]) <= 0.01
    assert opt <= float(by["zvd"]["residual_energy_J"])
    assert float(by["optimized"]["peak_velocity"]) <= 1.5 * (1 + 1e-6)
    for f in ("antisway.md", "profiles_lifting.png", "load_energy_lifting.png", "drives_optimized.json",
              "optimization.json"):
        assert (out / f).is_file()
    # the written profile re-runs in the whole cycle
    sim = tmp_path / "sim"
    assert main(["simulate", "lumped", "--drives", str(out / "drives_optimized.json"), "-o", str(sim), "-q"]) == 0
    summary = json.loads((sim / "summary.json").read_text())
    # the optimised lifting adds no constraint residual of its own: the worst is the law cycle's, in the
    # lowering move's short ramp (1.7e-8 at 1 ms, tests/engine/test_runtime_physics.py says why)
    from cranegen.study.cycle.simulation import simulate

    law = simulate("lumped", default_scenario(builtin_machine())).audit()["max_constraint_residual"]
    assert summary["audit"]["max_constraint_residual"] <= max(law, 1e-8) * (1 + 1e-6)


def test_optimize_and_drives_errors(tmp_path, capsys):
    assert main(["optimize", "hoisting", "-o", str(tmp_path / "x")]) == 2
    assert "unknown phase 'hoisting'" in capsys.readouterr().err
    assert main(["optimize", "lifting", "--design", "crate", "-o", str(tmp_path / "x")]) == 2
    assert "unknown load model 'crate'" in capsys.readouterr().err
    bad = tmp_path / "d.json"
    bad.write_text("{\"format\": \"cranegen-drives/1\", \"drives\": {\"d7\": {}}}")
    assert main(["simulate", "lumped", "--drives", str(bad), "-o", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "drives.d7: unknown drive" in err[0]
    sc = tmp_path / "s.toml"
    sc.write_text("[drive_limits]\nd2_cylinder1_m = [1.5, -3.0]\n")
    assert main(["optimize", "lifting", "--scenario", str(sc), "-o", str(tmp_path / "x")]) == 2
    assert "both limits must be > 0" in capsys.readouterr().err


def test_profile_figures_name_the_drive_and_its_unit(tmp_path, monkeypatch):
    from types import SimpleNamespace

    from matplotlib.axes import Axes

    from cranegen.study.antisway.optimize import PhaseStudy
    from cranegen.study.antisway.report import figures

    labels, original = [], Axes.set_ylabel
    monkeypatch.setattr(Axes, "set_ylabel", lambda self, text, *a, **k: (labels.append(text), original(self, text, *a, **k))[1])
    prof = dp.spline_profile("d1", 7.3, 13.0, np.pi / 2, 0.0, np.linspace(0.05, 0.95, 12))
    run = SimpleNamespace(variant="lumped", t=np.linspace(7.3, 14.0, 50), E_load=np.ones(50), move_end=13.0,
                          profile="optimized")
    st = PhaseStudy(phase="rotation", design="lumped", mode={}, profiles={"optimized": prof}, evaluations=[run],
                    optimization={}, window_s=5.7)
    assert [p.name for p in figures([st], tmp_path, builtin_machine())] == ["profiles_rotation.png", "load_energy_rotation.png"]
    assert labels[:3] == ["d1 r (rad)", "d1 dr/dt (rad/s)", "d1 d²r/dt² (rad/s²)"]
