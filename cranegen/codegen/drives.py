"""Drives: the prescribed motion of d1..d4 (docs/spec.md §7).

A drive holds its coordinate at ``r(t)``: ``start`` before ``t_start``,
``end`` from ``t_end`` on, and in the window ``[t_start, t_end)``

``r = start + (end − start) s(τ)``, ``τ = (t − t_start)/(t_end − t_start)``,

with the normalised profile ``s`` chosen at run time by the parameter
``drive_law`` (the index into the model's ``drive_laws``).  The constraint
row of a drive is ``Φ = q_i − r(t)`` (m | rad).

Every branch of a law is evaluated at every call: CasADi's ``SX`` graphs,
and so the generated C, have no jumps (``if_else(c, a, b)`` is
``(c?a:0) + (!c?b:0)``; CasADi 3.8.2 writes the same code with its
``short_circuit`` flag, and expands a ``Function.conditional`` called on
``SX`` into the same sum).  What a branch costs is therefore paid on every
drive at every ``rhs`` call, whichever law the run chose.  The costly part
of the trigonometric laws is their sine and cosine, so a drive evaluates
them once, of the one angle its chosen law needs (:func:`law_angle`); each
branch's formula then reads that angle's sine and cosine, which under the
branch's own condition are the sine and cosine of the branch's angle.  The
numbers are those of a separate sine and cosine per branch, bit for bit
(the angle is selected, not recomputed).
"""

from __future__ import annotations

import sympy as sp

from .kinematics import Symbols
from .lower import hold

_HALF, _THREE_HALVES, _FIVE_HALVES = sp.Rational(1, 2), sp.Rational(3, 2), sp.Rational(5, 2)


def ramp_angle(tau, ramp):
    """The angle of the ramped law's sine and cosine: ``kτ`` on the rise (τ < r), ``k(1 − τ)`` after it (rad).

    ``k = π/r``; the cruise between the ramps uses neither.
    """
    k = sp.pi / ramp
    return sp.Piecewise((k * tau, tau < ramp), (k * (1 - tau), True))


def law_angle(tau, law, ramp=None):
    """The one angle ``θ`` (rad) whose sine and cosine the drive's law ``law`` needs at ``τ``.

    ``2πτ`` for the cycloidal law (``law`` < ½), ``πτ`` for the harmonic
    and the quintic (which needs none), and, where the drive has a ramped law
    (``ramp`` given, ``law`` ≥ 5/2), :func:`ramp_angle`.
    """
    shared = ((2 * sp.pi * tau, law < _HALF), (sp.pi * tau, law < _FIVE_HALVES if ramp is not None else True))
    if ramp is None:
        return sp.Piecewise(*shared)
    return sp.Piecewise(*shared, *ramp_angle(tau, ramp).args)


def _sin_cos(angle):
    return sp.sin(angle), sp.cos(angle)


def quintic(tau):
    """The quintic ``s = 10τ³ − 15τ⁴ + 6τ⁵``, ``s' = 30τ²(1 − τ)²``, ``s'' = 60τ(1 − τ)(1 − 2τ)`` in factored form.

    ``τ`` is held (:func:`.lower.hold`), so the generated code computes the
    three from the one ``τ`` in 15 operations: 16 fewer a drive than SymPy's
    expansion in ``t − t_start`` and powers of the window length.  (It rounds
    differently from that expansion, by a unit in the last place.)
    """
    x = hold(tau)
    w = 1 - x
    return x**3 * (10 + x * (6 * x - 15)), 30 * x**2 * w**2, 60 * x * w * (1 - 2 * x)


def drive_law(tau, law, trig=None):
    """Normalised profile ``s(τ)``, ``s'(τ)``, ``s''(τ)`` for τ in [0, 1].

    law 0 cycloidal ``s = τ − sin(2πτ)/(2π)`` (zero velocity and acceleration
    at both ends); 1 harmonic ``s = (1 − cos πτ)/2``; 2 quintic
    ``s = 10τ³ − 15τ⁴ + 6τ⁵``.  ``law`` is a real parameter, so the branch
    is chosen by rounding (< ½, < 3/2, else).  ``trig`` is ``(sin θ, cos θ)``
    of the drive's :func:`law_angle` (by default that of this function's
    three laws).
    """
    S, C = trig if trig is not None else _sin_cos(law_angle(tau, law))
    pi2 = 2 * sp.pi
    cyc = (tau - S / pi2, 1 - C, pi2 * S)
    har = ((1 - C) / 2, sp.pi / 2 * S, sp.pi**2 / 2 * C)
    pol = quintic(tau)
    return [sp.Piecewise((c, law < _HALF), (h, law < _THREE_HALVES), (p, True))
            for c, h, p in zip(cyc, har, pol)]


def ramped_law(tau, ramp, trig=None):
    """Normalised ``s(τ)``, ``s'(τ)``, ``s''(τ)`` of the ramped law: cycloidal ramps and a constant speed.

    The speed rises as ``s' = v (1 − cos(πτ/r))/2`` over the first fraction
    ``r`` of the window, stays at ``v = 1/(1 − r)`` and falls symmetrically
    over the last ``r``, so ``s(1) = 1`` and speed and acceleration are zero
    at both ends (the acceleration is continuous, the jerk jumps at the ramp
    ends).  ``r = ½`` is the cycloidal law; a smaller ``r`` is the trapezoidal
    speed profile of a hydraulic drive that reaches its set flow.  The load's
    kinetic energy of a drive-dominated move, ``∝ s'²``, has the mean-to-peak
    ratio ``1 − 5r/4``.  ``trig`` is ``(sin θ, cos θ)`` of the drive's
    :func:`law_angle` (by default of :func:`ramp_angle`).
    """
    S, C = trig if trig is not None else _sin_cos(ramp_angle(tau, ramp))
    v = 1 / (1 - ramp)
    k = sp.pi / ramp
    u = 1 - tau
    rise = (v * (tau / 2 - S / (2 * k)), v * (1 - C) / 2, v * k / 2 * S)
    cruise = (v * (ramp / 2 + tau - ramp), v, sp.Integer(0))
    fall = (1 - v * (u / 2 - S / (2 * k)), v * (1 - C) / 2, -v * k / 2 * S)
    return [sp.Piecewise((a, tau < ramp), (b, tau < 1 - ramp), (c, True)) for a, b, c in zip(rise, cruise, fall)]


def drive_reference(sym: Symbols, name: str):
    """Reference ``r(t)``, ``ṙ``, ``r̈`` of drive ``name``: it holds ``start``
    before ``t_start``, ``end`` after ``t_end`` and follows the profile law
    in between (units of the coordinate, per s, per s²)."""
    P = sym.by_name
    t = sym.t
    r0, r1, t0, t1 = P[f"{name}_start"], P[f"{name}_end"], P[f"{name}_t_start"], P[f"{name}_t_end"]
    T = t1 - t0
    tau = (t - t0) / T
    # A model may give a drive its own law (parameter <name>_law, an index into the model's drive_laws)
    # and the ramped law's ramp fraction (<name>_ramp); without them the code is that of the shared law.
    law = P.get(f"{name}_law", P["drive_law"])
    ramp = P.get(f"{name}_ramp")
    trig = _sin_cos(law_angle(tau, law, ramp))  # one sine and cosine per drive, whichever law runs
    s, sd, sdd = drive_law(tau, law, trig)
    if ramp is not None:
        ramped = ramped_law(tau, ramp, trig)
        s, sd, sdd = (sp.Piecewise((a, law < _FIVE_HALVES), (b, True)) for a, b in zip((s, sd, sdd), ramped))
    # the window is half-open, [t0, t1): at t1 the drive has arrived (the RK4 block evaluates the
    # last stage of a step just below the step's end, so a step ending at t1 still moves inside)
    inside = sp.And(t >= t0, t < t1)
    r = r0 + (r1 - r0) * sp.Piecewise((0, t < t0), (1, t >= t1), (s, True))
    rd = sp.Piecewise(((r1 - r0) * sd / T, inside), (0, True))
    rdd = sp.Piecewise(((r1 - r0) * sdd / T**2, inside), (0, True))
    return r, rd, rdd
