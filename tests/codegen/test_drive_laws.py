"""The drive profile laws: boundary values, continuity, derivatives, and the per-drive law choice."""

import math

import numpy as np
import pytest
import sympy as sp

from cranegen.codegen.drives import drive_law, drive_reference, ramped_law
from cranegen.codegen.kinematics import Symbols

tau = sp.Symbol("tau", real=True)


def _numeric(exprs, **subs):
    fns = [sp.lambdify(tau, e.subs(subs), "numpy") for e in exprs]
    return lambda x: [np.broadcast_to(np.asarray(f(x), dtype=float), np.shape(x)) for f in fns]


@pytest.mark.parametrize("ramp", [0.5, 0.4, 0.25, 0.1])
def test_ramped_law_starts_and_ends_at_rest_and_arrives(ramp):
    s, sd, sdd = _numeric(ramped_law(tau, sp.Float(ramp)))(np.array([0.0, 1.0]))
    assert s[0] == pytest.approx(0, abs=1e-15) and s[1] == pytest.approx(1, abs=1e-14)
    assert np.allclose(sd, 0, atol=1e-14) and np.allclose(sdd, 0, atol=1e-12)


@pytest.mark.parametrize("ramp", [0.4, 0.25, 0.1])
def test_ramped_law_is_continuous_with_consistent_derivatives(ramp):
    f = _numeric(ramped_law(tau, sp.Float(ramp)))
    eps = 1e-9
    for joint in (ramp, 1 - ramp):  # position, speed and acceleration are continuous at the ramp ends
        left, right = f(np.array([joint - eps])), f(np.array([joint + eps]))
        for a, b in zip(left, right):
            assert a[0] == pytest.approx(b[0], abs=1e-6)
    x = np.linspace(0.01, 0.99, 97)
    h = 1e-6
    s_p, sd_p, _ = f(x + h)
    s_m, sd_m, _ = f(x - h)
    _, sd, sdd = f(x)
    assert np.allclose((s_p - s_m) / (2 * h), sd, atol=1e-6)
    assert np.allclose((sd_p - sd_m) / (2 * h), sdd, atol=1e-4 * (1 + np.max(np.abs(sdd))))


def test_ramped_law_with_half_ramps_is_the_cycloid():
    x = np.linspace(0, 1, 201)
    ramped = _numeric(ramped_law(tau, sp.Rational(1, 2)))(x)
    cycloid = _numeric(drive_law(tau, 0))(x)
    for a, b in zip(ramped, cycloid):
        assert np.allclose(a, b, atol=1e-12)


@pytest.mark.parametrize("ramp", [0.5, 0.45, 0.3, 0.15])
def test_ramped_law_energy_mean_to_peak_is_one_minus_five_quarters_ramp(ramp):
    """A drive-dominated move's kinetic energy ∝ s'²: its mean over the window is (1 − 5r/4) of its peak."""
    x = (np.arange(200000) + 0.5) / 200000
    _, sd, _ = _numeric(ramped_law(tau, sp.Float(ramp)))(x)
    assert np.mean(sd**2) / np.max(sd**2) == pytest.approx(1 - 1.25 * ramp, rel=1e-6)


def test_a_drive_with_its_own_law_parameter_uses_it_and_others_share_drive_law():
    params = ["drive_law", "d1_law", "d1_ramp"] + [f"{d}_{k}" for d in ("d1", "d2")
                                                    for k in ("start", "end", "t_start", "t_end")]
    sym = Symbols(["q"], params)
    P = sym.by_name
    own = drive_reference(sym, "d1")
    shared = drive_reference(sym, "d2")
    assert P["d1_law"] in own[0].free_symbols and P["d1_ramp"] in own[0].free_symbols
    assert P["drive_law"] not in own[0].free_symbols
    assert P["drive_law"] in shared[0].free_symbols and P["d1_law"] not in shared[0].free_symbols
    values = {P["d1_start"]: 0.0, P["d1_end"]: 2.0, P["d1_t_start"]: 1.0, P["d1_t_end"]: 3.0, P["d1_ramp"]: 0.3,
              sym.t: 1.4}
    for law, expected in ((3, ramped_law(tau, sp.Float(0.3))), (0, drive_law(tau, 0))):
        r = float(own[0].subs({**values, P["d1_law"]: law}))
        assert r == pytest.approx(2.0 * float(expected[0].subs(tau, 0.2)), abs=1e-14)
    assert math.isfinite(float(shared[0].subs({P["drive_law"]: 0, P["d2_start"]: 0, P["d2_end"]: 1,
                                               P["d2_t_start"]: 0, P["d2_t_end"]: 1, sym.t: 0.5})))
