"""Physics audits of the runtime: statics, energy balance, constraints, pendulum limits.

These run the compiled code (marked slow where a whole cycle is simulated).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from cranegen.engine.statics import solve_statics
from cranegen.engine.variant import load_variant
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.cycle.simulation import simulate
from cranegen.study.cycle.machine import builtin_machine

# physics-grade: `make audit` and CI run these, `make test` leaves them out (pyproject markers)
pytestmark = pytest.mark.audit

VARIANTS = ("lumped", "sphere", "box")


def _statics(variant, **overrides):
    m = load_variant(variant)
    p = m.parameters({**default_scenario(builtin_machine()).parameter_overrides(), **overrides})
    return m, p, solve_statics(m, p)


# -- statics ------------------------------------------------------------------------

def _constraint_jacobian(ref):
    """``C = ∂Φ/∂q`` of the cut joints and drives, rebuilt from the description.

    Cut joint rows ``(R_frameᵀ (p_a − p_b))_k`` for its in-plane components
    ``k``; drive rows ``q_d − r(t)``.  Returns the row names (``loopN_x``,
    ``dN``) and a function of ``q``; none of it comes from the generator.
    """
    desc, q = ref.desc, ref.q_sx
    points = {p["name"]: p for p in desc["points"]}

    def position(name):
        pt = points[name]
        return ca.mtimes(ref.frames[pt["body"]], ca.DM([*pt["position"], 1.0]))[:3]

    names, rows = [], []
    for c in desc["cut_joints"]:
        R = ref.frames[c["frame"]][:3, :3]
        gap = ca.mtimes(R.T, position(c["point_a"]) - position(c["point_b"]))
        for k in c["components"]:
            names.append(f"{c['name']}_{'xyz'[k]}")
            rows.append(gap[k])
    for dr in desc["drives"]:
        names.append(dr["name"])
        rows.append(q[desc["coordinates"].index(dr["coordinate"])])
    return names, ca.Function("C", [q], [ca.jacobian(ca.vertcat(*rows), q)])


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_statics_is_an_equilibrium_checked_from_outside(variant, reference):
    """The solver's ``(q, λ)`` balances forces computed without the generator.

    The reference model of ``conftest.py`` rebuilds, from ``describe()`` alone,
    the applied forces ``Q(q)`` (gravity, supports, ropes), the constraint
    Jacobian ``C(q)`` and the support and rope forces; the generated code
    contributes nothing but the solution.  At rest:

    * generalized forces: ``Q(q) − C(q)ᵀ λ = 0`` in every coordinate;
    * the whole machine: the support forces ``Σ −K δ`` carry the total weight
      ``W = g Σ m`` (no other external force acts);
    * the load: the rope forces ``Σ N u`` carry its weight, ``N = EA/ℓ0 (ℓ − ℓ0)``,
      and equal the generated ``tension_*`` outputs.
    """
    m, p, st = _statics(variant)
    assert st.iterations <= 10  # Newton with the exact Jacobian converges quadratically
    ref = reference(variant)
    desc = ref.desc
    names = list(m.PARAMETERS)
    np.testing.assert_array_equal(p, m.parameters(), err_msg="the reference model is built at the defaults")
    g = p[names.index("gravity")]
    total_weight = g * sum(p[i] for i, k in enumerate(names) if k.endswith("_mass"))
    assert total_weight == pytest.approx(g * sum(b.get("mass", 0.0) for b in desc["bodies"]), rel=1e-14)
    q = np.asarray(st.q, dtype=float)

    # generalized forces
    rows, C = _constraint_jacobian(ref)
    assert rows == list(m.CONSTRAINTS) and len(st.lambdas) == len(rows)
    Q = np.asarray(ref.applied_forces(q, np.zeros_like(q))).ravel()
    imbalance = Q - np.asarray(C(q)).T @ np.asarray(st.lambdas)
    worst = int(np.argmax(np.abs(imbalance)))
    assert abs(imbalance[worst]) <= 1e-9 * total_weight, \
        f"Q − Cᵀλ = {imbalance[worst]:.3e} in {desc['coordinates'][worst]} (W = {total_weight:.6g} N)"

    # the supports carry the whole weight: Σ F = (0, 0, W)
    support = np.zeros(3)
    for s in desc["supports"]:
        where = (ref.transform(s["body"], q) @ np.array([*s["position"], 1.0]))[:3]
        support += -np.asarray(s["stiffness"]) * (where - np.asarray(s["position"]))
    np.testing.assert_allclose(support, [0.0, 0.0, total_weight], rtol=0, atol=1e-9 * total_weight)

    # stiffness-weighted mean vertical deflection of the supports = W / Σk_z
    base = desc["bodies"][0]
    assert base["name"] == "base"
    qs = dict(zip(m.COORDINATES, st.q))
    cpsi, spsi = math.cos(qs["base_psi"]), math.sin(qs["base_psi"])
    cth, sth = math.cos(qs["base_theta"]), math.sin(qs["base_theta"])
    cph, sph = math.cos(qs["base_phi"]), math.sin(qs["base_phi"])
    R = np.array([[cpsi, -spsi, 0], [spsi, cpsi, 0], [0, 0, 1]]) @ \
        np.array([[cth, 0, sth], [0, 1, 0], [-sth, 0, cth]]) @ np.array([[1, 0, 0], [0, cph, -sph], [0, sph, cph]])
    origin = np.array([qs["base_x"], qs["base_y"], qs["base_z"]])
    kz = np.array([s["stiffness"][2] for s in desc["supports"]])
    dz = np.array([(origin + R @ np.array(s["position"]))[2] - s["position"][2] for s in desc["supports"]])
    mean_sag = float(kz @ dz / kz.sum())
    assert mean_sag == pytest.approx(-total_weight / kz.sum(), rel=0.05)

    # the ropes carry the load's weight
    load_weight = g * p[names.index("load_mass")]
    x = np.concatenate([st.q, np.zeros(len(st.q)), [0, 0]])
    y = np.asarray(m.outputs(x, 0.0, p)).ravel()
    tensions = np.array([y[list(m.OUTPUTS).index(f"tension_{r}")] for r in m.ROPES])
    assert np.all(tensions > 0)
    assert [r["name"] for r in desc["ropes"]] == list(m.ROPES)
    on_load = np.zeros(3)
    for r, tension in zip(desc["ropes"], tensions):
        a, b = ref.point(r["point_a"], q), ref.point(r["point_b"], q)  # a on the crane, b on the load
        length = np.linalg.norm(a - b)
        assert tension == pytest.approx(r["EA"] / r["length"] * (length - r["length"]), rel=1e-9)
        on_load += tension * (a - b) / length
    np.testing.assert_allclose(on_load, [0.0, 0.0, load_weight], rtol=0, atol=1e-9 * load_weight)
    if variant == "lumped":
        assert tensions.sum() == pytest.approx(load_weight, rel=1e-3)
    else:
        assert tensions.sum() >= load_weight * (1 - 1e-3)  # slings lean: sum of tensions ≥ weight


@pytest.mark.slow
def test_statics_failure_names_residual_and_iterations(monkeypatch):
    from cranegen.engine import statics
    from cranegen.errors import NumericalFailure

    m = load_variant("lumped")
    p = m.parameters(**default_scenario(builtin_machine()).parameter_overrides())
    # one Newton iteration is not enough; the globalised solve takes over and finds the same equilibrium
    # (to what its stopping rule, a residual of 1e-9 of the weight, implies: ~1e-8 m of the load's position)
    st = solve_statics(m, p, max_iter=1)
    assert st.method == "pseudo-transient" and st.newton_iterations == 1 and st.residual_norm <= 1e-9
    assert np.max(np.abs(st.q - solve_statics(m, p).q)) <= 1e-7
    # when both fail, the message names the variant, the worst equation and both attempts
    monkeypatch.setattr(statics, "PSEUDO_TRANSIENT_ITERATIONS", 1)
    with pytest.raises(NumericalFailure, match=r"^lumped: statics did not converge: .* \(largest in the \w+ equation\) "
                                               r"after 1 pseudo-transient iterations.*before it, Newton: .* after 1 "
                                               r"iterations"):
        solve_statics(m, p, max_iter=1)


# -- full cycle audits ------------------------------------------------------------

@pytest.fixture(scope="module")
def lumped_run():
    return simulate("lumped", default_scenario(builtin_machine()))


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
    run = lumped_run if variant == "lumped" else simulate(variant, default_scenario(builtin_machine()))
    assert run.complete
    residual = run.audit()["max_constraint_residual"]
    if variant != "lumped":
        assert residual <= 1e-8
        return
    # The lumped mass runs at 1 ms, ten times the rigid loads' step. The calibrated drives' ramped laws have
    # jerk jumps at their ramp ends (a fifth of the move at least: the former tenth left 1.7e-8 m); RK4
    # across them leaves |Phi| = 4.5e-9 m at 1 ms, within the rigid loads' bound. What must hold is that it
    # is integration error: it falls with the step (3.5 x per halving measured, second order across the
    # jumps), not a floor.
    half = simulate(variant, default_scenario(builtin_machine()), step=5e-4)
    finer = half.audit()["max_constraint_residual"]
    assert residual <= 1e-8 and residual / finer >= 3, (residual, finer)


@pytest.mark.slow
def test_conservative_system_keeps_its_energy():
    """No damping, drives held: the mechanical energy stays constant (RK4 only)."""
    sc = default_scenario(builtin_machine())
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
    sc = default_scenario(builtin_machine())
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
    # the calibrated crane gives its ropes their lengths from the hang depth D (lumped: D; sphere: D − R)
    D = p[names.index("hang_depth")]
    if variant == "lumped":
        expected = 2 * math.pi * math.sqrt(D / g)
    else:
        R = p[names.index("sphere_radius")]
        d = D  # hook to the centre of the sphere
        Ic = 0.4 * R**2  # per unit mass
        expected = 2 * math.pi * math.sqrt((Ic + d**2) / (g * d))
    assert period == pytest.approx(expected, rel=5e-3)


# -- the C time stepper against CasADi's own evaluation ------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("variant", ["lumped", "box"])
def test_c_rk4_block_equals_the_casadi_fallback(variant):
    """templates/rk4_block.in.c steps exactly as RK4 over the serialized rhs does."""
    from cranegen.engine.backends import CasadiBackend

    m = load_variant(variant)
    p = m.parameters(default_scenario(builtin_machine()).parameter_overrides() | {"load_mass": 1000.0})
    st = solve_statics(m, p)
    n = len(m.COORDINATES)
    x0 = np.concatenate([st.q, np.zeros(n), [0, 0]])
    h, substeps, n_out = 1e-4, 10, 30  # 30 ms of lifting, where the drives move
    xc = x0.copy()
    got, Xc, Yc = m.rk4_block(xc, 0.0, 0, h, substeps, n_out, p)
    assert got == n_out
    fallback = CasadiBackend.for_module(vars(m))
    xf = x0.copy()
    Xf, Yf = np.empty_like(Xc), np.empty_like(Yc)
    got_f = fallback.rk4_block(xf, 0.0, 0, h, substeps, n_out, p, np.inf, Xf, Yf)
    assert got_f == n_out
    scale = np.maximum(np.abs(Xf).max(axis=0), 1e-3)
    assert np.max(np.abs(Xc - Xf) / scale) <= 1e-10
    assert np.max(np.abs(Yc - Yf) / np.maximum(np.abs(Yf).max(axis=0), 1e-6)) <= 1e-8
