"""Hoisting (issue 20): a rope on a winch, ``ℓ0 = L − R θ``, on the tower crane of ``examples/models``.

The winch drum is a body of the machine turning on a driven coordinate, so
the drum's drive reaction is the winch torque and its power enters the
constraint work: the energy balance ``ΔE_mechanical = W_constraint −
W_dissipated`` includes the winch's work with no term of its own.

* A 2 t load reeled in 5 m at a constant drum speed (after a smooth 1 s
  ramp): once the rope's axial vibration has died out the tension is
  ``m g`` to 1e-6 — at constant speed the load does not accelerate, and the
  damper acts on the stretch rate only (a damper on ``ℓ̇`` would add
  ``c v`` = 1 % of the weight here).
* The same while the jib slews: the tension equals ``m |a − g|`` of the
  load's recorded acceleration (Newton's law for the point load) to 1e-6.
* The default cycle (trolley out, hoist 5 m, slew 90°, swing): the energy
  balance holds to 1e-9 of the constraint work, which is the winch's lift
  ``m g Δh`` to within the kinetic energies.
* With the drum held at two lengths, the load's small free swing has the
  period ``2π √(ℓ/g)`` of the stretched rope (ℓ = ℓ0 (1 + m g / EA)) to 0.5 %.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cranegen.engine import Grid, run as engine_run
from cranegen.engine.statics import solve_statics

# physics-grade, and each builds a model: `make audit` and CI run these, `make test` leaves them out
pytestmark = pytest.mark.audit

MODEL = Path(__file__).resolve().parents[2] / "examples" / "models" / "tower-crane.toml"
G = 9.81
M_LOAD = 2000.0
R_DRUM = 0.30
V_HOIST = 0.5  # m/s of rope reeled in
RAMP = 1.0  # s
T0 = 0.5  # s, the drum starts
T_END = 11.0  # s: 0.5 m/s for 10 s less half the ramp = 5.0 m


@pytest.fixture(scope="module")
def module():
    import cranegen

    return cranegen.load(MODEL).lumped


def _ramp(t, t0, rate, ramp):
    """A coordinate that starts at 0 at ``t0`` and reaches ``rate`` per s in a smooth ``ramp``: (r, ṙ, r̈)."""
    tau = np.clip((t - t0) / ramp, 0.0, 1.0)
    v = rate * (tau - np.sin(2 * np.pi * tau) / (2 * np.pi))
    a = np.where((t > t0) & (t < t0 + ramp), rate / ramp * (1 - np.cos(2 * np.pi * tau)), 0.0)
    r_ramp = rate * ramp * (tau**2 / 2 + (np.cos(2 * np.pi * tau) - 1) / (4 * np.pi**2))
    r = np.where(t < t0 + ramp, r_ramp, rate * ramp / 2 + rate * (t - t0 - ramp))
    return np.where(t > t0, r, 0.0), np.where(t > t0, v, 0.0), a


def _reference(slew_rate: float):
    """Trolley held at 15 m; drum at V_HOIST / R after its ramp; jib slewing at ``slew_rate`` (rad/s)."""
    def reference(times):
        t = np.asarray(times, dtype=float)
        th, thd, thdd = _ramp(t, T0, V_HOIST / R_DRUM, RAMP)
        sl, sld, sldd = _ramp(t, T0, slew_rate, RAMP)
        zero = np.zeros_like(t)
        # drives d1 (trolley), d2 (winch), d3 (slew): [r; r_dot; r_ddot]
        return np.stack([zero + 15.0, th, sl, zero, thd, sld, zero, thdd, sldd], axis=-1)
    return reference


def _run(module, slew_rate: float, damping: float):
    p = module.parameters(rope_damping=damping)
    return engine_run(module, p, Grid(1e-3, 1e-3, T_END), reference=_reference(slew_rate)), p


@pytest.mark.slow
def test_tension_is_the_weight_at_constant_drum_speed(module):
    # damping ratio ~0.3 of the rope's axial mode: its transient is gone 3 s after the ramp
    run, p = _run(module, 0.0, 4.0e4)
    assert run.complete, run.failure
    t, T = run.t, run.column("tension_hoist")
    z = run.column("load_z")
    assert z[-1] - z[0] == pytest.approx(5.0, abs=0.01)  # lifted 5 m
    steady = t > T0 + RAMP + 3.0
    assert np.max(np.abs(T[steady] / (M_LOAD * G) - 1)) <= 1e-6
    # while the drum accelerates, the rope pulls harder than the weight
    assert np.max(T[(t > T0) & (t < T0 + RAMP)]) > M_LOAD * G * (1 + 0.5 * 0.5 / RAMP / G)
    # the winch torque at rest is the rope's pull on the drum, R (N + w) with the strain energy per metre
    # w = EA s²/(2 l0²) = N²/(2 EA) the drum takes in (4.9e-4 of N here)
    lam = run.column("lambda_d2")
    EA = p[list(module.PARAMETERS).index("rope_EA")]
    assert abs(lam[0]) == pytest.approx(R_DRUM * (T[0] + T[0] ** 2 / (2 * EA)), rel=1e-9)


@pytest.mark.slow
def test_tension_is_newtons_law_while_the_jib_slews(module):
    run, p = _run(module, 0.10, 2.0e3)
    assert run.complete, run.failure
    t, T = run.t, run.column("tension_hoist")
    v = np.stack([run.column(f"load_{c}_dot") for c in "xyz"], axis=1)
    h = t[1] - t[0]
    a = (v[:-4] - 8 * v[1:-3] + 8 * v[3:-1] - v[4:]) / (12 * h)  # five-point central differences, O(h⁴)
    need = M_LOAD * np.linalg.norm(a - np.array([0.0, 0.0, -G]), axis=1)
    inner = slice(2, -2)
    assert np.max(np.abs(T[inner] / need - 1)) <= 1e-6
    x, y = run.column("load_x"), run.column("load_y")
    assert math.hypot(x[-1], y[-1]) > 14.0 and math.atan2(y[-1], x[-1]) > 0.9  # it went round with the jib


@pytest.mark.slow
def test_energy_balance_of_the_cycle_includes_the_winch(module):
    p = module.parameters()
    run = engine_run(module, p, Grid(1e-3, 1e-3, 36.0))
    assert run.complete, run.failure
    audit = run.audit()
    assert audit["energy_balance_relative"] <= 1e-9, audit
    t, W = run.t, run.column("W_constraint")
    i, j = np.searchsorted(t, [6.0, 16.0])  # the hoisting phase: only the winch moves
    work = W[j] - W[i]
    change = run.column("E_mechanical")[j] - run.column("E_mechanical")[i] \
        + run.column("W_dissipated")[j] - run.column("W_dissipated")[i]
    assert work == pytest.approx(change, rel=1e-9)
    assert work == pytest.approx(M_LOAD * G * 5.0, rel=0.03)  # the winch's work is the lift, and the swing it changes


def _swing_period(module, theta: float) -> tuple[float, float]:
    # every drive held: the trolley at 15 m, the jib at 0, the drum at theta
    p = module.parameters(d1_end=15.0, d2_start=theta, d2_end=theta, d3_end=0.0, rope_damping=0.0)
    st = solve_statics(module, p)
    names = list(module.PARAMETERS)
    l0 = p[names.index("rope_length")] - R_DRUM * theta
    length = l0 * (1 + st.tensions["hoist"] / p[names.index("rope_EA")])
    a = math.radians(1.0)
    initial = {"load_x": (length * math.sin(a), 0.0), "load_z": (length * (1 - math.cos(a)), 0.0)}
    run = engine_run(module, p, Grid(1e-3, 1e-3, 4.0 * 2 * math.pi * math.sqrt(length / G)), initial=initial)
    assert run.complete, run.failure
    x = run.column("load_x") - st.q[list(module.COORDINATES).index("load_x")]
    idx = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = run.t[idx] - x[idx] * (run.t[idx + 1] - run.t[idx]) / (x[idx + 1] - x[idx])
    return float(np.mean(np.diff(tc))), 2 * math.pi * math.sqrt(length / G)


@pytest.mark.slow
def test_pendulum_period_follows_the_rope_length(module):
    """Drum at 0 (15 m of rope) and reeled in 5 m (10 m): the period of the stretched length's pendulum."""
    periods = [_swing_period(module, theta) for theta in (0.0, 5.0 / R_DRUM)]
    for measured, analytic in periods:
        assert measured == pytest.approx(analytic, rel=5e-3)
        # what remains is the 1° swing's finite amplitude, T = T0 (1 + a²/16 + ...)
        assert measured / analytic - 1 == pytest.approx(math.radians(1.0) ** 2 / 16, abs=1e-6)
    assert periods[0][0] / periods[1][0] == pytest.approx(math.sqrt(15.0 / 10.0), rel=5e-3)
