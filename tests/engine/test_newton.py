"""engine/newton.py on problems with known answers: a root it must find (quadratically), one it cannot
(no root: not converged, with the residual it stalled at), a singular Jacobian (named unknowns)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cranegen.engine.newton import SingularJacobian, newton


def circle_and_line(z):
    """``x² + y² = 4`` and ``y = x``: the root (√2, √2) from the first quadrant; ``w`` held (not solved)."""
    x, y, w = z
    R = np.array([x * x + y * y - 4.0, y - x, w - 7.0])
    J = np.array([[2 * x, 2 * y, 0.0], [-1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    return R, J


def test_finds_a_known_root_quadratically():
    res = newton(circle_and_line, np.array([3.0, 0.5, 1.0]), free=np.array([0, 1]), scale=np.ones(2),
                 tol=1e-14, max_iter=30)
    assert res.converged
    np.testing.assert_allclose(res.z[:2], [math.sqrt(2), math.sqrt(2)], rtol=0, atol=1e-14)
    assert res.z[2] == 1.0  # an unknown outside ``free`` is not touched, its equation not solved
    assert res.norm <= 1e-14 and res.iterations == len(res.history) - 1 <= 8
    h = [v for v in res.history if v > 1e-12]
    # quadratic convergence: each residual about the square of the one before, once close
    assert any(b < 10 * a * a for a, b in zip(h[-3:], h[-2:])), res.history


def test_the_scale_judges_each_row():
    """Convergence is ``max |R_i| / scale_i <= tol``: a large scale accepts a larger residual sooner."""
    z0 = np.array([3.0, 0.5, 1.0])
    loose = newton(circle_and_line, z0, np.array([0, 1]), np.array([1e6, 1e6]), tol=1e-9, max_iter=30)
    tight = newton(circle_and_line, z0, np.array([0, 1]), np.ones(2), tol=1e-9, max_iter=30)
    assert loose.converged and tight.converged and loose.iterations < tight.iterations


def test_no_root_is_a_clear_failure():
    """``x² + 1 = 0`` has no real root: after max_iter the result says not converged, with the residual."""
    def no_root(z):
        return np.array([z[0] ** 2 + 1.0]), np.array([[2 * z[0]]])

    res = newton(no_root, np.array([0.7]), free=np.array([0]), scale=np.ones(1), tol=1e-10, max_iter=25)
    assert not res.converged
    assert res.iterations == 25 and len(res.history) == 26
    assert res.norm >= 1.0  # x² + 1 >= 1 everywhere: the best it can do
    assert res.residual[0] == pytest.approx(res.z[0] ** 2 + 1.0)


def test_a_non_finite_residual_stops_at_once():
    def blows_up(z):
        return np.array([math.nan]), np.array([[1.0]])

    res = newton(blows_up, np.array([0.0]), np.array([0]), np.ones(1), tol=1e-10, max_iter=25)
    assert not res.converged and res.iterations == 0


def test_singular_jacobian_names_the_equation_that_depends_on_no_unknown():
    """A row of the free block that is all zero (an equation no solved unknown moves) is named in ``dead``."""
    def dead_second(z):
        x, y = z
        return np.array([x - 1.0, 5.0]), np.array([[1.0, 0.0], [0.0, 0.0]])

    with pytest.raises(SingularJacobian) as err:
        newton(dead_second, np.array([0.0, 0.0]), np.array([0, 1]), np.ones(2), tol=1e-12, max_iter=10)
    assert (err.value.iteration, err.value.norm, err.value.dead) == (0, 5.0, [1])


def test_line_search_keeps_a_step_from_overshooting():
    """``atan(x) = 0`` from x0 = 2: the full Newton step diverges (|x| grows); halving keeps it converging."""
    def atan(z):
        return np.array([math.atan(z[0])]), np.array([[1.0 / (1.0 + z[0] ** 2)]])

    res = newton(atan, np.array([2.0]), np.array([0]), np.ones(1), tol=1e-13, max_iter=40)
    assert res.converged and abs(res.z[0]) < 1e-13
    assert all(b < a for a, b in zip(res.history, res.history[1:]))  # every accepted step decreased |R|
