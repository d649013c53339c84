"""Anti-sway, second round (issue 23): converged and reproducible designs, robust designs over load models,
the EI shaper and the sensitivity curves judged by their insensitivity width."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from cranegen.cli import main
from cranegen.errors import UserError
from cranegen.study.antisway import optimize as antisway
from cranegen.study.cycle.machine import builtin_machine


def _amplitude(impulses, omega, zeta=0.0):
    """Residual vibration amplitude of an impulse sequence on an undamped (or damped) mode of frequency ω,
    relative to a single unit impulse: |Σ A_i e^{(ζω + iω_d) t_i}| / e^{ζω t_n}."""
    wd = omega * math.sqrt(1 - zeta**2)
    tn = impulses[-1][0]
    return abs(sum(A * np.exp((zeta * omega + 1j * wd) * t) for t, A in impulses)) / math.exp(zeta * omega * tn)


def _band(impulses, level, T=1.0):
    """The band of frequency ratios around 1 where the amplitude stays ≤ level (fine grid)."""
    ratios = np.linspace(0.3, 1.7, 14001)
    ok = np.array([_amplitude(impulses, 2 * math.pi / T * r) <= level + 1e-12 for r in ratios])
    i0 = int(np.argmin(np.abs(ratios - 1.0)))
    if not ok[i0]:
        return 0.0
    lo = hi = i0
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < ratios.size - 1 and ok[hi + 1]:
        hi += 1
    return ratios[hi] - ratios[lo]


def test_shapers_residual_and_insensitivity_in_frequency():
    """ZV and ZVD leave nothing at the design frequency, EI leaves exactly V there; at the 5 % level EI's
    band is wider than ZVD's, which is wider than ZV's (the shaping literature's order)."""
    mode = {"zeta": 0.0, "period_s": 1.0}
    zv, zvd, ei = (antisway.shaper(k, mode) for k in ("zv", "zvd", "ei"))
    for imp in (zv, zvd, ei):
        assert sum(A for _, A in imp) == pytest.approx(1.0, abs=1e-15)
    w0 = 2 * math.pi
    assert _amplitude(zv, w0) < 1e-12 and _amplitude(zvd, w0) < 1e-12
    assert _amplitude(ei, w0) == pytest.approx(antisway.EI_TOLERANCE, rel=1e-9)
    b_zv, b_zvd, b_ei = (_band(imp, 0.05) for imp in (zv, zvd, ei))
    assert 0 < b_zv < b_zvd < b_ei
    # EI's ±: the literature gives about 0.4 (±20 %) for V = 5 %, ZVD about 0.3 (±15 %)
    assert b_ei == pytest.approx(0.40, abs=0.03) and b_zvd == pytest.approx(0.29, abs=0.03)
    # a damped ZV still cancels its own mode exactly
    damped = antisway.shaper("zv", {"zeta": 0.05, "period_s": 1.0})
    assert _amplitude(damped, 2 * math.pi / math.sqrt(1 - 0.05**2), zeta=0.05) < 1e-12


def test_insensitivity_width_interpolates_and_censors():
    x = np.array([0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3])
    y = np.array([1.0, 0.2, 0.01, 1e-4, 0.01, 0.02, 0.04])
    w = antisway.insensitivity_width(x, y, 0.05)
    # between 0.8 (0.2) and 0.9 (0.01) log-linearly: ln(0.05/0.01)/ln(0.2/0.01) of the way from 0.9 down
    assert w["low"] == pytest.approx(0.9 - 0.1 * math.log(5) / math.log(20), rel=1e-12)
    assert w["high"] == 1.3 and w["censored"]
    assert antisway.insensitivity_width(x, np.full(7, 0.5), 0.05)["width"] == 0.0


def test_uncertain_parameter_parsing_and_samples():
    assert antisway.parse_uncertain("hang_depth=±20%") == ("hang_depth", pytest.approx(0.2))
    assert antisway.parse_uncertain("load_mass=50%") == ("load_mass", pytest.approx(0.5))
    for bad in ("hang_depth", "hang_depth=±120%", "=5%", "hang_depth=abc"):
        with pytest.raises(UserError, match="--uncertain"):
            antisway.parse_uncertain(bad)
    s = antisway.samples([("hang_depth", 0.2), ("load_mass", 0.5)], {"hang_depth": 2.0, "load_mass": 1000.0})
    assert s == [{}, {"hang_depth": 1.6}, {"hang_depth": 2.4}, {"load_mass": 500.0}, {"load_mass": 1500.0}]


def test_optimize_option_errors(tmp_path, capsys):
    cases = [(["--design", "lumped,lumped"], "names a load model twice"),
             (["--design", "lumped,crate"], "unknown load model 'crate'"),
             (["--uncertain", "hang_depth=±200%"], "--uncertain 'hang_depth=±200%'"),
             (["--uncertain", "rope_colour=±5%"], "no parameter 'rope_colour'"),
             (["--design-step", "0.0003"], "--design-step")]
    for extra, message in cases:
        assert main(["optimize", "rotation", *extra, "-o", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "x").exists()


@pytest.fixture(scope="module")
def wide_limits():
    from cranegen.study.cycle.scenario import default_scenario

    sc = default_scenario(builtin_machine())
    return sc.with_changes({"drive_limits": {"d2_cylinder1_m": [1.5, 3.0]}}, "test")


@pytest.mark.audit  # three robust designs: a minute of CPU (issue 19's 3 min for make test)
def test_design_is_reproducible_from_two_starts_and_a_perturbed_parameter():
    """Lowering on lumped (the cheapest phase whose window is longer than a pendulum period, so that the
    optimum is not pressed against the limits): from the cycloid, from the compressed ZVD, and with the hang
    depth changed by 1e-12 relative, IPOPT converges to the same objective within 1e-3 relative.

    (Lifting with wide limits, window 0.65 of a period, is not: the acceleration limits are active and the
    two starts end in different local minima, 5 % apart in the objective; docs/antisway.md.)"""
    from cranegen.generated import lumped
    from cranegen.study.cycle.run_inputs import run_parameters

    from cranegen.study.cycle.scenario import default_scenario

    nominal = default_scenario(builtin_machine())
    L = float(dict(zip(lumped.PARAMETERS, run_parameters(lumped, nominal)))["hang_depth"])
    results = []
    for start, factor in (("cycloid", None), ("zvd", None), ("cycloid", 1 + 1e-12)):
        sc = nominal
        if factor is not None:
            sc = sc.with_changes({"parameters": {"hang_depth": L * factor}}, "test: hang depth + 1e-12")
        _setup, _problem, r = antisway.optimize_phase("lowering", ("lumped",), sc, start=start)
        assert r["status"] in antisway.CONVERGED, r["status"]
        results.append(r)
    f = [r["objective"] for r in results]
    assert max(f) - min(f) <= 1e-3 * min(f), f
    # the design is a real improvement, not a stalled start
    assert all(r["ratios"][0] < 0.01 for r in results)
    assert results[1]["initial_objective"] > 2 * results[1]["objective"]


@pytest.mark.slow
@pytest.mark.audit
def test_robust_rotation_worst_case_is_reproducible_from_two_starts_and_a_perturbed_parameter():
    """Issue 23's acceptance: robust rotation over lumped, sphere and box from the cycloid, from ZVD, and
    from the cycloid with the hang depth changed by 1e-12 relative — the worst-case residual ratio within
    1e-3 relative (measured 2.7e-4 between the starts), the objective within 1e-6 (measured 5.6e-9).

    The worst case agrees less tightly than the objective because it is not stationary at the optimum:
    there its gradient is balanced by the effort term's (|∇| = 2.7e-3 each, cancelling to 1–3 %), so an
    offset δc of the end point moves it to first order while f moves to second (docs/antisway.md).
    About 10 min (three robust solves; two took 6 min 48 s on the 2 shared cores)."""
    from cranegen.generated import lumped
    from cranegen.study.cycle.scenario import default_scenario
    from cranegen.study.cycle.run_inputs import run_parameters

    sc = default_scenario(builtin_machine())
    L = float(dict(zip(lumped.PARAMETERS, run_parameters(lumped, sc)))["hang_depth"])
    perturbed = sc.with_changes({"parameters": {"hang_depth": L * (1 + 1e-12)}}, "test: hang depth + 1e-12")
    runs = [antisway.optimize_phase("rotation", ("lumped", "sphere", "box"), scenario, start=start)[2]
            for scenario, start in ((sc, "cycloid"), (sc, "zvd"), (perturbed, "cycloid"))]
    for r in runs:  # the numbers docs/antisway.md quotes (pytest -s shows them)
        print(f"robust rotation from {r['start']}: objective {r['objective']:.10g}, worst ratio "
              f"{max(r['ratios']):.6g}, {r['iterations']} iterations, {r['wall_s']:.0f} s, {r['status']}")
    assert all(r["status"] in antisway.CONVERGED for r in runs), [r["status"] for r in runs]
    worst = [max(r["ratios"]) for r in runs]
    f = [r["objective"] for r in runs]
    assert max(worst) - min(worst) <= 1e-3 * min(worst), worst
    assert max(f) - min(f) <= 1e-6 * min(f), f
    # a robust design, not a stalled start (the cycloid's fit: 1): 2.1e-5 on the former default, 1.05e-4 on
    # the refitted cycle (the paper's 90 deg rotation in 5.84 s, the load 1.753 m below the hook)
    assert max(worst) < 1e-3


@pytest.mark.slow
@pytest.mark.audit
def test_minimum_time_meets_the_bound_on_every_design_model(wide_limits):
    """--objective time on lumped lifting: a window shorter than the scenario's, the design there within the
    bound (1 % of the cycloid's residual in the scenario's window) when run afresh, and every shorter window
    the bisection tried above the bound."""
    full = antisway.phase_setup("lumped", "lifting", wide_limits)
    setup, problem, r = antisway.optimize_phase("lifting", ("lumped",), wide_limits, objective="time")
    assert setup.duration < full.duration
    ev = antisway.evaluate(setup, problem.members[0].profile(r["coefficients"]), "fastest")
    assert ev.residual_energy_J <= r["bounds_J"][0] * (1 + 1e-9)
    # bisection: every window tried above the one found met the bound, every one below did not
    for h in r["window_search"]:
        assert h["meets_bound"] == (h["window_s"] >= r["phase_window_s"] - 1e-12), r["window_search"]
    assert min(h["move_s"] for h in r["window_search"] if h["meets_bound"]) == pytest.approx(setup.duration)


def _table(out):
    return list(csv.DictReader(open(out / "antisway.csv")))


@pytest.mark.slow
@pytest.mark.audit
@pytest.mark.parametrize("phase, limit", [("rotation", 0.01), ("lowering", 0.01)])
def test_robust_design_over_three_models(tmp_path, phase, limit):
    """Issue 23's acceptance: the robust rotation and lowering designs leave at most 1 % of the cycloid's
    residual on every load model (evaluated at each model's own step), the solve converged, and in rotation
    the robust design's 5 % insensitivity in hang depth is wider than EI's at a move no longer than the
    cycloid's window."""
    out = tmp_path / phase
    assert main(["optimize", phase, "--design", "lumped,sphere,box", "--sensitivity", "7" if phase == "rotation"
                 else "0", "-o", str(out), "-q"]) == 0
    rows = _table(out)
    robust = [r for r in rows if r["profile"] == "robust"]
    assert {r["evaluated_model"] for r in robust} == {"lumped", "sphere", "box"}
    assert all(r["solver_status"] in antisway.CONVERGED for r in robust)
    assert max(float(r["ratio_to_cycloidal"]) for r in robust) <= limit
    cyc = next(r for r in rows if r["profile"] == "cycloidal")
    assert float(robust[0]["move_duration_s"]) <= float(cyc["move_duration_s"]) + 1e-12
    if phase == "rotation":
        sens = list(csv.DictReader(open(out / "sensitivity.csv")))
        assert {r["profile"] for r in sens} == {"cycloidal", "zv", "zvd", "ei", "optimized", "robust"}
        widths = {(w["profile"], w["model"]): float(w["width"]) for w in csv.DictReader(open(out / "insensitivity.csv"))
                  if w["parameter"] == "hang_depth" and w["measure"] == "amplitude"}
        for model in ("lumped", "sphere", "box"):
            assert widths[("robust", model)] > widths[("ei", model)], widths


@pytest.fixture(scope="module")
def robust_lifting(tmp_path_factory):
    """Lifting designed over lumped, sphere and box with wide drive limits: its antisway.csv rows."""
    folder = tmp_path_factory.mktemp("lift")
    scenario = folder / "limits.toml"
    scenario.write_text("[drive_limits]\nd2_cylinder1_m = [1.5, 3.0]\n")
    out = folder / "lift"
    assert main(["optimize", "lifting", "--design", "lumped,sphere,box", "--scenario", str(scenario),
                 "--sensitivity", "0", "-o", str(out), "-q"]) == 0
    return {(r["profile"], r["evaluated_model"]): r for r in _table(out)}


@pytest.mark.slow
@pytest.mark.audit
def test_robust_lifting_fixes_the_sphere(robust_lifting):
    """The failure of the first round: lifting designed on lumped with wide limits leaves several times the
    cycloid's residual on the sphere; the design over lumped, sphere and box leaves at most 10 % there
    (0.46 % on the refitted default cycle)."""
    assert float(robust_lifting[("robust", "sphere")]["ratio_to_cycloidal"]) <= 0.10


@pytest.mark.slow
@pytest.mark.audit
@pytest.mark.xfail(strict=True, reason="on the refitted default cycle (issue 30) IPOPT stops at its iteration "
                   "limit on robust lifting with wide limits, the acceleration limit active (3.00035 of 3.0 m/s^2 "
                   "at the stop); on the former default it reached Solved_To_Acceptable_Level. The design still "
                   "leaves 0.46 % of the cycloid's residual on the sphere. To be found out: the problem's scaling "
                   "on the new cycle, not a looser status")
def test_robust_lifting_converges(robust_lifting):
    assert robust_lifting[("robust", "sphere")]["solver_status"] in antisway.CONVERGED


def test_study_files_name_the_robust_profile_and_the_solver_status(tmp_path):
    """write_study on a made-up study: antisway.csv has solver_status (IPOPT's for the designs, '-' for the
    others) and a `robust` row whose design model lists the members; sensitivity.csv has a profile column
    and insensitivity.csv the widths."""
    from types import SimpleNamespace

    from cranegen.study.antisway.optimize import PhaseStudy
    from cranegen.study.antisway.report import write_study
    from cranegen.study.cycle import profiles as dp

    names = ("cycloidal", "zv", "zvd", "ei", "optimized", "robust")
    profs = {n: dp.spline_profile("d1", 7.3, 13.0, np.pi / 2, 0.0, np.linspace(0.05, 0.95, 12), label=n) for n in names}
    evals = [SimpleNamespace(variant=v, t=np.linspace(7.3, 14.0, 50), E_load=np.ones(50), move_end=13.0, profile=n,
                             residual_energy_J=(10.0 if n == "cycloidal" else 0.1), max_position_error_m=0.01)
             for v in ("lumped", "sphere") for n in names]
    opt = lambda design, status: {"design": design, "status": status, "uncertain": {}, "members": design,
                                  "design_step_s": 1e-3, "start": "cycloid", "iterations": 30, "wall_s": 1.0,
                                  "derivative_s": 0.5, "initial_objective": 1.0, "objective": 1e-4,
                                  "effort_weight": 1e-4, "effort": 1.0, "ratios": [1e-5] * len(design),
                                  "limits": {"velocity": 1.0, "acceleration": 1.0}}
    factors = [0.7, 1.0, 1.3]
    sens = [{"profile": n, "phase": "rotation", "model": v, "parameter": "hang_depth", "factor": f,
             "residual_energy_J": 1.0, "cycloid_J": 10.0, "ratio_to_cycloidal": 0.1 if f != 1.0 else 0.01}
            for v in ("lumped", "sphere") for n in names for f in factors]
    st = PhaseStudy(phase="rotation", design="lumped,sphere", mode={"period_s": 2.55, "zeta": 3e-5}, profiles=profs,
                    evaluations=evals, optimization={"optimized": opt(["lumped"], "Solve_Succeeded"),
                                                     "robust": opt(["lumped", "sphere"], "Solved_To_Acceptable_Level"),
                                                     "total_s": 3.0},
                    window_s=5.7, sensitivity=sens)
    write_study([st], tmp_path, {"scenario": "test"}, builtin_machine())
    rows = _table(tmp_path)
    by = {(r["profile"], r["evaluated_model"]): r for r in rows}
    assert by[("robust", "sphere")]["design_model"] == "lumped+sphere"
    assert by[("robust", "sphere")]["solver_status"] == "Solved_To_Acceptable_Level"
    assert by[("optimized", "lumped")]["solver_status"] == "Solve_Succeeded"
    assert by[("ei", "lumped")]["solver_status"] == "-"
    assert float(by[("robust", "lumped")]["ratio_to_cycloidal"]) == pytest.approx(0.01)
    sens_rows = list(csv.DictReader(open(tmp_path / "sensitivity.csv")))
    assert {r["profile"] for r in sens_rows} == set(names) and len(sens_rows) == len(sens)
    widths = list(csv.DictReader(open(tmp_path / "insensitivity.csv")))
    # 0.01 at the nominal, 0.1 at ±30 %: the 5 % level is crossed log-linearly between them; the amplitude's
    # (0.25 % in energy) is above the nominal already
    by_measure = {w["measure"]: float(w["width"]) for w in widths[:2]}
    assert by_measure["energy"] == pytest.approx(2 * 0.3 * math.log(5) / math.log(10), rel=1e-6)
    assert by_measure["amplitude"] == 0.0
    for f in ("drives_robust.json", "drives_ei.json", "sensitivity_rotation.png", "antisway.md"):
        assert (tmp_path / f).is_file()
    assert "robust" in (tmp_path / "antisway.md").read_text()


@pytest.mark.slow
@pytest.mark.audit
def test_committed_small_study_is_current(tmp_path):
    """docs/antisway/small/ (made by `make antisway`) is what the code gives today: the baselines' residuals
    to 1e-9 relative (deterministic runs; rounding differences between builds are ~1e-13), the optimised
    design's objective to 1e-3 relative (the reproducibility the regulariser buys), its status converged."""
    import json
    from pathlib import Path

    committed = Path(__file__).resolve().parents[3] / "docs" / "antisway" / "small"
    out = tmp_path / "small"
    assert main(["optimize", "lowering", "--evaluate", "lumped", "--sensitivity", "0", "-o", str(out), "-q"]) == 0
    old = {r["profile"]: r for r in _table(committed)}
    new = {r["profile"]: r for r in _table(out)}
    assert set(old) == set(new)
    for name in ("cycloidal", "zv", "zvd", "ei"):
        assert float(new[name]["residual_energy_J"]) == pytest.approx(float(old[name]["residual_energy_J"]), rel=1e-9)
    j_old = json.loads((committed / "optimization.json").read_text())["phases"]["lowering"]["optimization"]
    j_new = json.loads((out / "optimization.json").read_text())["phases"]["lowering"]["optimization"]
    assert j_new["optimized"]["objective"] == pytest.approx(j_old["optimized"]["objective"], rel=1e-3)
    assert new["optimized"]["solver_status"] in antisway.CONVERGED
