"""Physics audits of the runtime: statics, energy balance, constraints, pendulum limits.

These run the compiled code (marked slow where a whole cycle is simulated).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cranegen.spec.describe import describe
from cranegen.spec.model import build_model
from cranegen.study.scenario import default_scenario
from cranegen.engine.integrate import load_variant, simulate
from cranegen.engine.statics import solve_statics

VARIANTS = ("lumped", "sphere", "box")


def _statics(variant, **overrides):
    m = load_variant(variant)
    p = m.parameters({**default_scenario().parameter_overrides(), **overrides})
    return m, p, solve_statics(m, p)


# -- statics ------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_statics_converges_and_balances_the_weight(variant):
    m, p, st = _statics(variant)
    assert st.residual_norm <= 1e-9
    assert st.iterations <= 10
    desc = describe(build_model(variant))
    names = list(m.PARAMETERS)
    g = p[names.index("gravity")]
    total_weight = g * sum(p[i] for i, k in enumerate(names) if k.endswith("_mass"))
    # stiffness-weighted mean vertical deflection of the supports = W / Σk_z
    base = desc["bodies"][0]
    assert base["name"] == "base"
    q = dict(zip(m.COORDINATES, st.q))
    cpsi, spsi = math.cos(q["base_psi"]), math.sin(q["base_psi"])
    cth, sth = math.cos(q["base_theta"]), math.sin(q["base_theta"])
    cph, sph = math.cos(q["base_phi"]), math.sin(q["base_phi"])
    R = np.array([[cpsi, -spsi, 0], [spsi, cpsi, 0], [0, 0, 1]]) @ \
        np.array([[cth, 0, sth], [0, 1, 0], [-sth, 0, cth]]) @ np.array([[1, 0, 0], [0, cph, -sph], [0, sph, cph]])
    origin = np.array([q["base_x"], q["base_y"], q["base_z"]])
    kz = np.array([s["stiffness"][2] for s in desc["supports"]])
    dz = np.array([(origin + R @ np.array(s["position"]))[2] - s["position"][2] for s in desc["supports"]])
    mean_sag = float(kz @ dz / kz.sum())
    assert mean_sag == pytest.approx(-total_weight / kz.sum(), rel=0.05)
    # the ropes carry the load's weight: vertical components of the tensions
    load_weight = g * p[names.index("load_mass")]
    hook = None
    x = np.concatenate([st.q, np.zeros(len(st.q)), [0, 0]])
    y = m.outputs(x, 0.0, p)
    tensions = np.array([y[list(m.OUTPUTS).index(f"tension_{r}")] for r in m.ROPES])
    assert np.all(tensions > 0)
    if variant == "lumped":
        assert tensions.sum() == pytest.approx(load_weight, rel=1e-3)
    else:
        # for the rigid loads the vertical rope components equal the weight; the
        # statics residual of the load's z equation holds exactly, so check it
        R_, _ = m.statics(np.concatenate([st.q, st.lambdas]), p)
        iz = list(m.COORDINATES).index("load_z")
        assert abs(R_[iz]) <= 1e-9 * total_weight
        assert tensions.sum() >= load_weight * (1 - 1e-3)  # slings lean: sum of tensions ≥ weight
    del hook


@pytest.mark.slow
def test_statics_failure_names_residual_and_iterations():
    from cranegen.errors import NumericalFailure

    m = load_variant("lumped")
    p = m.parameters(**default_scenario().parameter_overrides())
    with pytest.raises(NumericalFailure, match=r"after 1 Newton iterations"):
        solve_statics(m, p, max_iter=1)


# -- full cycle audits ------------------------------------------------------------

@pytest.fixture(scope="module")
def lumped_run():
    return simulate("lumped")


@pytest.mark.slow
def test_energy_balance_full_cycle(lumped_run):
    run = lumped_run
    assert run.complete
    E = run.column("E_mechanical")
    W = run.column("W_constraint") - run.column("W_dissipated")
    # the drive work alone, integrated independently on the 1 ms grid (trapezoid)
    drive_work = np.concatenate([[0], np.cumsum(0.5 * (run.column("P_drive")[1:] + run.column("P_drive")[:-1])
                                                * np.diff(run.t))])
    scale = np.max(np.abs(drive_work))
    assert scale > 1e3  # the drives do real work (lifting 1 t by ~2 m is ~20 kJ)
    assert np.max(np.abs(E - E[0] - W)) <= 1e-4 * scale
    # the constraint work is the drives' work: cut joints do (almost) none
    assert np.max(np.abs(run.column("W_constraint") - drive_work)) <= 1e-3 * scale


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_constraint_residual_full_cycle(variant, lumped_run):
    run = lumped_run if variant == "lumped" else simulate(variant)
    assert run.complete
    assert run.audit()["max_constraint_residual"] <= 1e-8


@pytest.mark.slow
def test_conservative_system_keeps_its_energy():
    """No damping, drives held: the mechanical energy stays constant (RK4 only)."""
    sc = default_scenario()
    undamped = {k: 0.0 for k in ("outrigger_cxy", "outrigger_cz", "wheel_cxy", "wheel_cz", "rope_damping")}
    # drives held: every drive window lies after the run
    held = {f"{d}_{s}": 100.0 + i for i, d in enumerate(("d1", "d2", "d3", "d4")) for s in ("t_start",)}
    held.update({f"{d}_t_end": 101.0 + i for i, d in enumerate(("d1", "d2", "d3", "d4"))})
    m = load_variant("lumped")
    p = m.parameters({**sc.parameter_overrides(), **undamped, **held})
    st = solve_statics(m, p)
    n = len(m.COORDINATES)
    x = np.concatenate([st.q, np.zeros(n), [0, 0]])
    ix = list(m.COORDINATES).index("load_x")
    x[n + ix] = 0.5  # push the load sideways: it swings and the crane rocks
    got, X, Y = m.rk4_block(x, 0.0, 0, 1e-3, 1, 10000, p)
    assert got == 10000
    names = list(m.OUTPUTS)
    E = Y[:, names.index("E_mechanical")]
    Ek = Y[:, names.index("E_kinetic")]
    assert Ek.max() > 100.0  # a real swing
    assert abs(Y[:, names.index("W_dissipated")]).max() <= 1e-12
    drift = np.max(np.abs(E - E[0]))
    assert drift <= 1e-6 * abs(E[0])
    assert drift <= 1e-4 * Ek.max()


# -- pendulum limits ----------------------------------------------------------------

def _rigid_crane(variant):
    """Very stiff supports and rope, drives held: the crane is a fixed pivot."""
    held = {f"{d}_t_start": 100.0 for d in ("d1", "d2", "d3", "d4")}
    held.update({f"{d}_t_end": 101.0 for d in ("d1", "d2", "d3", "d4")})
    stiff = {"outrigger_kxy": 1e9, "outrigger_kz": 1e9, "wheel_kxy": 1e9, "wheel_kz": 1e9,
             "outrigger_cxy": 0.0, "outrigger_cz": 0.0, "wheel_cxy": 0.0, "wheel_cz": 0.0, "rope_damping": 0.0}
    if variant == "lumped" or variant == "sphere":
        stiff["rope_EA"] = 1e10
    return {**held, **stiff}


def _period(t, signal):
    """Mean period from the upward zero crossings (linear interpolation)."""
    s = signal - np.mean(signal)
    idx = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    tc = t[idx] - s[idx] * (t[idx + 1] - t[idx]) / (s[idx + 1] - s[idx])
    assert len(tc) >= 3
    return float(np.mean(np.diff(tc)))


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["lumped", "sphere"])
def test_small_swing_period(variant):
    m = load_variant(variant)
    sc = default_scenario()
    p = m.parameters({**sc.parameter_overrides(), **_rigid_crane(variant)})
    st = solve_statics(m, p)
    n = len(m.COORDINATES)
    x = np.concatenate([st.q, np.zeros(n), [0, 0]])
    ix = list(m.COORDINATES).index("load_x")
    x[n + ix] = 0.02  # a small swing across the boom plane
    h = 2e-5  # resolves the stiff rope (~1e4 rad/s)
    got, X, Y = m.rk4_block(x, 0.0, 0, h, 50, 8000, p)  # 8 s, recorded every 1 ms
    assert got == 8000
    t = np.arange(1, got + 1) * 1e-3
    period = _period(t, X[:, n + ix])
    names = list(m.PARAMETERS)
    g = p[names.index("gravity")]
    L = p[names.index("rope_length")]
    if variant == "lumped":
        expected = 2 * math.pi * math.sqrt(L / g)
    else:
        R = p[names.index("sphere_radius")]
        d = L + R  # hook to the centre of the sphere
        Ic = 0.4 * R**2  # per unit mass
        expected = 2 * math.pi * math.sqrt((Ic + d**2) / (g * d))
    assert period == pytest.approx(expected, rel=5e-3)


# -- the C time stepper against CasADi's own evaluation ------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("variant", ["lumped", "box"])
def test_c_rk4_block_equals_the_casadi_fallback(variant):
    """templates/rk4_block.in.c steps exactly as RK4 over the serialized rhs does."""
    import casadi as ca

    from cranegen.engine.variant import CompiledVariant

    m = load_variant(variant)
    p = m.parameters(default_scenario().parameter_overrides() | {"load_mass": 1000.0})
    st = solve_statics(m, p)
    n = len(m.COORDINATES)
    x0 = np.concatenate([st.q, np.zeros(n), [0, 0]])
    h, substeps, n_out = 1e-4, 10, 30  # 30 ms of lifting, where the drives move
    xc = x0.copy()
    got, Xc, Yc = m.rk4_block(xc, 0.0, 0, h, substeps, n_out, p)
    assert got == n_out
    fallback = CompiledVariant(vars(m))
    fns = ca.StringDeserializer(fallback.ser_file.read_text().strip()).unpack()
    fallback._functions = dict(zip(m.FUNCTIONS, fns))
    fallback.backend = "casadi"
    xf = x0.copy()
    got_f, Xf, Yf = fallback.rk4_block(xf, 0.0, 0, h, substeps, n_out, p)
    assert got_f == n_out
    scale = np.maximum(np.abs(Xf).max(axis=0), 1e-3)
    assert np.max(np.abs(Xc - Xf) / scale) <= 1e-10
    assert np.max(np.abs(Yc - Yf) / np.maximum(np.abs(Yf).max(axis=0), 1e-6)) <= 1e-8
