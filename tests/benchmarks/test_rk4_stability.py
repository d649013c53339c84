"""``benchmarks/rk4_stability.py``: RK4's stability limit from the eigenvalues of the linearised motion.

* an undamped mode λ = ±iω is stable up to hω = 2√2 (|R(iy)|² = 1 − y⁶/72 + y⁸/576);
* a real decay λ = −a up to ha = 2.785… (where R(−ha) = 1 again);
* the Jacobian by central differences of ``accelerations`` of a damped oscillator
  q̈ = −ω² q − c q̇ has its eigenvalues (−c ± √(c² − 4ω²))/2;
* the step dividing the recording interval is the largest interval/k within the limit.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from benchmarks.rk4_stability import (  # noqa: E402
    analyse, damped_mode_limit, largest_dividing_step, stability_limit)


def test_undamped_mode_limit_is_2_sqrt_2_over_omega():
    omega = 2.9e4
    h = stability_limit(np.array([1j * omega, -1j * omega, 0.0, -3.0]))
    assert h == pytest.approx(2 * math.sqrt(2) / omega, rel=2e-6)


def test_real_decay_limit():
    # R(-x) = 1 again at x = 2.785293563405...: the real root of -1 + x/2 - x^2/6 + x^3/24 = 0
    roots = np.roots([1 / 24, -1 / 6, 1 / 2, -1])
    x = min(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0)
    assert stability_limit(np.array([-1000.0])) == pytest.approx(x / 1000.0, rel=2e-6)


def test_jacobian_of_a_damped_oscillator():
    omega, c = 300.0, 40.0
    fake = SimpleNamespace(accelerations=lambda q, qd, t, p: (-(omega**2) * q - c * qd,))
    out = analyse(fake, np.zeros(0), np.zeros(1))
    lam = (-c + np.sqrt(complex(c**2 - 4 * omega**2))) / 2
    assert out["fastest_abs_lambda"] == pytest.approx(abs(lam), rel=1e-6)
    assert out["fastest_damping_ratio"] == pytest.approx(c / (2 * omega), rel=1e-5)
    assert out["h_max_s"] == pytest.approx(stability_limit(np.array([lam, lam.conjugate()])), rel=1e-5)


def test_largest_dividing_step():
    assert largest_dividing_step(9.7e-5, 1e-3) == pytest.approx(1e-3 / 11, rel=1e-15)
    assert largest_dividing_step(1e-4, 1e-3) == pytest.approx(1e-4, rel=1e-15)  # exactly at the limit
    assert largest_dividing_step(5e-3, 1e-3) == 1e-3


def test_damped_mode_limit():
    # zeta = 0: the undamped limit; damping widens it (the region reaches further left than up)
    assert damped_mode_limit(1e4, 0.0) == pytest.approx(2 * math.sqrt(2) / 1e4, rel=2e-6)
    assert damped_mode_limit(1e4, 5e-5) > damped_mode_limit(1e4, 0.0)
    # an overdamped mode: the faster real root sets the limit, 2.785... / |lambda_fast|
    omega, beta = 1e4, 4e-4  # zeta = 2
    fast = omega * (2 + math.sqrt(3))
    assert damped_mode_limit(omega, beta) == pytest.approx(stability_limit(np.array([-fast])), rel=1e-12)
