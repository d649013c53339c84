"""One-sided pads checked by physics: closed-form pad forces, a hand moment balance, energy and step convergence."""

from __future__ import annotations

import numpy as np
import pytest

from cranegen.engine.statics import solve_statics
from cranegen.study.stability.chart import Point, _guess, _parameters, static_point

OUTRIGGERS = "examples/models/paper-crane-outriggers.toml"
PADS = ("outrigger1", "outrigger2", "outrigger3", "outrigger4")


@pytest.fixture(scope="module")
def module():
    from cranegen.packages import resolve
    from cranegen.study.cycle.machine import Machine

    return Machine.load(resolve(OUTRIGGERS, None, log=lambda text: None)).module("lumped")


def _equilibrium(module, point, mass, **set_):
    p = _parameters(module, module.parameters(**set_), point, mass)
    st = solve_statics(module, p, q0=_guess(module, point, p))
    n = len(module.COORDINATES)
    y = module.outputs(np.concatenate([st.q, np.zeros(n), [0.0, 0.0]]), 0.0, p)
    col = {k: y[i] for i, k in enumerate(module.OUTPUTS)}
    return st, col


def _known_and_pads(col):
    """Vertical force, and moments about the world x and y axes, of every force but the pads'; and the pads' points."""
    prefixes = sorted({k[:-3] for k in col if k.endswith("_Fz") and f"{k[:-3]}_x" in col})
    known = np.zeros(3)
    for pre in prefixes:
        if pre in {f"support_{p}" for p in PADS}:
            continue
        r = np.array([col[f"{pre}_{c}"] for c in "xyz"])
        F = np.array([col[f"{pre}_F{c}"] for c in "xyz"])
        m = np.cross(r, F)
        known += [F[2], m[0], m[1]]
    xy = {p: (col[f"support_{p}_x"], col[f"support_{p}_y"]) for p in PADS}
    return known, xy


def test_three_pads_after_one_lifts_equal_the_closed_form(module):
    """8000 kg slewed to the side: outrigger4 lifts and the other three are statically determinate."""
    st, col = _equilibrium(module, Point(90.0, 0.0), 8000.0)
    N = {p: col[f"pad_{p}"] for p in PADS}
    assert N["outrigger4"] == 0.0 and all(N[p] > 0 for p in PADS[:3]), N
    known, xy = _known_and_pads(col)
    live = PADS[:3]
    # Σ N_i = −F_z, Σ y_i N_i = −M_x, −Σ x_i N_i = −M_y (the pads' vertical forces balance everything else)
    A = np.array([[1.0] * 3, [xy[p][1] for p in live], [-xy[p][0] for p in live]])
    closed = np.linalg.solve(A, -known)
    for p, want in zip(live, closed):
        assert abs(N[p] - want) <= 1e-9 * abs(want), (p, N[p], want)


def test_four_pads_equal_the_closed_form_of_a_rigid_base_on_equal_springs(module):
    """All four pads press: a rigid base on equal springs, N_i = α + β x_i + γ y_i exactly (x_i, y_i in the base)."""
    st, col = _equilibrium(module, Point(90.0, 0.0), 1000.0)
    N = np.array([col[f"pad_{p}"] for p in PADS])
    assert np.all(N > 0)
    known, xyw = _known_and_pads(col)
    body = {"outrigger1": (0.0, 2.3), "outrigger2": (0.0, -2.3), "outrigger3": (4.5, 2.3), "outrigger4": (4.5, -2.3)}
    B = np.array([[1.0, *body[p]] for p in PADS])  # N = B @ (α, β, γ)
    E = np.array([[1.0] * 4, [xyw[p][1] for p in PADS], [-xyw[p][0] for p in PADS]])
    abc = np.linalg.solve(E @ B, -known)
    closed = B @ abc
    assert np.max(np.abs(N - closed) / np.abs(closed)) <= 1e-9, (N, closed)


def _rigid_pose(module, point):
    """The machine's weight W (N), centre of mass c and hook h (m) with the base put back at its rest (a rigid crane).

    The crane's links are rigid in the lumped variant, so the pose of every body relative to the base is the
    statics' at any load (here 100 kg); only the base moves on its pads.
    """
    st, _col = _equilibrium(module, point, 100.0)
    q = st.q.copy()
    coords = list(module.COORDINATES)
    for c in ("base_x", "base_y", "base_z", "base_psi", "base_theta", "base_phi"):
        q[coords.index(c)] = 0.0
    p = _parameters(module, module.parameters(), point, 100.0)
    y = module.outputs(np.concatenate([q, np.zeros(len(q)), [0.0, 0.0]]), 0.0, p)
    col = {k: y[i] for i, k in enumerate(module.OUTPUTS)}
    return (-col["machine_weight_Fz"], np.array([col[f"machine_weight_{k}"] for k in "xyz"]),
            np.array([col[f"rope_rope_{k}"] for k in "xyz"]))


def hand_tipping_load(W, c, h, K, g=9.81, half_track=2.3, wheelbase=4.5, iterations=20):
    """The load m (kg) that tips the crane about the pads 1 and 3 (y = b = 2.3 m), by hand on the deformed pose.

    At tipping pads 2 and 4 carry nothing, so pads 1 (x = 0) and 3 (x = L = 4.5 m) carry everything:
    ``N3 = (W c_x + m g h_x) / L``, ``N1 = W + m g − N3`` (N).  Pad 1 sinks ``N1 / K`` while pad 2 (at
    y = −b, touching, unloaded) does not: the base rolls ``φ = N1 / (2 b K)`` (rad) towards the load, which
    moves every point at height z outwards by ``φ z`` (the pads, at z = 0, stay).  The moments of the two
    weights about the line then balance:

    ``W (b − c_y − φ c_z) = m g (h_y + φ h_z − b)`` (N·m),

    solved for m by fixed-point iteration from the rigid crane's ``φ = 0``.  The load hangs plumb below the
    hook ``h``; the pitch from N1 ≠ N3 moves points along x only (no arm about a line along x).
    """
    m = 0.0
    for _ in range(iterations):
        N1 = W + m * g - (W * c[0] + m * g * h[0]) / wheelbase
        phi = N1 / (2 * half_track * K)
        m = W * (half_track - c[1] - phi * c[2]) / (g * (h[1] + phi * h[2] - half_track))
    return m, phi


def test_static_tipping_load_against_a_hand_moment_balance(module):
    """Slewed to the side, the crane tips about the pads at y = 2.3 m: the chart's tipping load is the hand's.

    Measured: 9072.2 kg against the hand's 9073.0 kg on the deformed pose (0.01 %; the rigid crane's 9242 kg is
    1.9 % off: the base rolls 10 mrad on the pads at tipping, moving the hook 31 mm and the centre of mass
    11 mm outwards).  Before the upright check the bisection accepted the turned-over root of the statics
    above 9072 kg and found 9420 kg.
    """
    pt = Point(90.0, 0.0)
    res = static_point(module, module.parameters(), pt, 1 / 0.85, rtol=1e-5)
    W, c, h = _rigid_pose(module, pt)
    K = module.parameters()[list(module.PARAMETERS).index("outrigger_kz")]
    hand, phi = hand_tipping_load(W, c, h, K)
    assert 5e-3 < phi < 2e-2  # the roll that matters: ~10 mrad
    assert abs(res["tipping_kg"] - hand) <= 5e-3 * hand, (res["tipping_kg"], hand)
    # just below the tipping load the statics stand upright on three pads, the far side's outrigger2 nearly free
    st, col = _equilibrium(module, pt, 0.999 * res["tipping_kg"])
    assert col["machine_weight_z"] > 0 and col["pad_outrigger4"] == 0.0
    assert 0 < col["pad_outrigger2"] < 1e-2 * col["pad_outrigger1"]
    assert res["rated_kg"] <= res["tipping_kg"]


@pytest.mark.audit
def test_a_pad_lifts_and_lands_energy_and_step_convergence(module):
    """3000 kg through the default cycle: outrigger4 lifts and lands; energy closes; the step error is first order.

    The pad's force jumps by C ċ at touch-down, so every error after it is ``A h g(θ_h)`` (θ_h where the event
    falls in its step, :mod:`cranegen.study.stability.convergence`): halving the step does not halve the error,
    but the error over ``h g(θ_h) − h_r g(θ_r)`` is one constant.  Measured (docs/stability.md): pad_outrigger2
    0.5 s after touch-down, −331.1 N per (s·(−)) at every step from 5e-4 to 3.1e-5 s against 7.8e-6 s.
    """
    from cranegen.packages import resolve
    from cranegen.study.cycle.machine import Machine
    from cranegen.study.cycle.scenario import default_scenario
    from cranegen.study.cycle.simulation import simulate
    from cranegen.study.cycle.stability import stability_summary
    from cranegen.study.stability.convergence import convergence_table, touch_down_time

    machine = Machine.load(resolve(OUTRIGGERS, None, log=lambda text: None))
    sc = default_scenario(machine)
    steps = (5e-4, 2.5e-4, 1.25e-4, 6.25e-5)
    h_ref = 1.5625e-5
    runs = {h: simulate("lumped", sc, step=h, t_end=2.0, parameters={"load_mass": 3000.0})
            for h in (*steps, h_ref)}
    ref = runs.pop(h_ref)
    lifts = stability_summary(ref.t, ref.output_names, ref.Y)["lift_off_s"]["outrigger4"]
    assert lifts and lifts[0][1] < ref.t[-1]  # it lifts and lands again
    for run in (*runs.values(), ref):
        assert run.complete and run.audit()["energy_balance_relative"] <= 1e-6
    z = ref.Y[:, ref.output_names.index("support_outrigger4_z")]
    t_e = touch_down_time(ref.t, z, lifts[0][0])
    assert lifts[0][1] < t_e < lifts[0][1] + 1e-3
    rows = convergence_table(runs, ref, "pad_outrigger2", t_e + 0.5, t_e)
    A = [r["normalised"] for r in rows]
    assert max(A) - min(A) <= 0.01 * abs(np.mean(A)), rows  # one constant: first order in h g(θ)
    for r in rows:
        assert abs(r["error"] - r["predicted"]) <= 0.01 * abs(r["error"]), r
    # before the touch-down (lift-off is a kink, the rest smooth) the errors are below 1 % of the event's
    k = ref.output_names.index("pad_outrigger2")
    before = ref.t < lifts[0][1]
    for h, run in runs.items():
        assert np.max(np.abs(run.Y[before, k] - ref.Y[before, k])) <= 1e-2 * max(abs(r["error"]) for r in rows)
