"""Drives: the prescribed motion of d1..d4 (docs/spec.md §7).

A drive holds its coordinate at ``r(t)``: ``start`` before ``t_start``,
``end`` from ``t_end`` on, and in the window ``[t_start, t_end)``

``r = start + (end − start) s(τ)``, ``τ = (t − t_start)/(t_end − t_start)``,

with the normalised profile ``s`` chosen at run time by the parameter
``drive_law`` (the index into the model's ``drive_laws``).  The constraint
row of a drive is ``Φ = q_i − r(t)`` (m | rad).
"""

from __future__ import annotations

import sympy as sp

from .kinematics import Symbols


def drive_law(tau, law):
    """Normalised profile ``s(τ)``, ``s'(τ)``, ``s''(τ)`` for τ in [0, 1].

    law 0 cycloidal ``s = τ − sin(2πτ)/(2π)`` (zero velocity and acceleration
    at both ends); 1 harmonic ``s = (1 − cos πτ)/2``; 2 quintic
    ``s = 10τ³ − 15τ⁴ + 6τ⁵``.  ``law`` is a real parameter, so the branch
    is chosen by rounding (< ½, < 3/2, else).
    """
    pi2 = 2 * sp.pi
    cyc = (tau - sp.sin(pi2 * tau) / pi2, 1 - sp.cos(pi2 * tau), pi2 * sp.sin(pi2 * tau))
    har = ((1 - sp.cos(sp.pi * tau)) / 2, sp.pi / 2 * sp.sin(sp.pi * tau), sp.pi**2 / 2 * sp.cos(sp.pi * tau))
    pol = (10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4,
           60 * tau - 180 * tau**2 + 120 * tau**3)
    return [sp.Piecewise((c, law < sp.Rational(1, 2)), (h, law < sp.Rational(3, 2)), (p, True))
            for c, h, p in zip(cyc, har, pol)]


def ramped_law(tau, ramp):
    """Normalised ``s(τ)``, ``s'(τ)``, ``s''(τ)`` of the ramped law: cycloidal ramps and a constant speed.

    The speed rises as ``s' = v (1 − cos(πτ/r))/2`` over the first fraction
    ``r`` of the window, stays at ``v = 1/(1 − r)`` and falls symmetrically
    over the last ``r``, so ``s(1) = 1`` and speed and acceleration are zero
    at both ends (the acceleration is continuous, the jerk jumps at the ramp
    ends).  ``r = ½`` is the cycloidal law; a smaller ``r`` is the trapezoidal
    speed profile of a hydraulic drive that reaches its set flow.  The load's
    kinetic energy of a drive-dominated move, ``∝ s'²``, has the mean-to-peak
    ratio ``1 − 5r/4``.
    """
    v = 1 / (1 - ramp)
    k = sp.pi / ramp
    u = 1 - tau
    rise = (v * (tau / 2 - sp.sin(k * tau) / (2 * k)), v * (1 - sp.cos(k * tau)) / 2, v * k / 2 * sp.sin(k * tau))
    cruise = (v * (ramp / 2 + tau - ramp), v, sp.Integer(0))
    fall = (1 - v * (u / 2 - sp.sin(k * u) / (2 * k)), v * (1 - sp.cos(k * u)) / 2, -v * k / 2 * sp.sin(k * u))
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
    s, sd, sdd = drive_law(tau, law)
    if f"{name}_ramp" in P:
        ramped = ramped_law(tau, P[f"{name}_ramp"])
        s, sd, sdd = (sp.Piecewise((a, law < sp.Rational(5, 2)), (b, True)) for a, b in zip((s, sd, sdd), ramped))
    # the window is half-open, [t0, t1): at t1 the drive has arrived (the RK4 block evaluates the
    # last stage of a step just below the step's end, so a step ending at t1 still moves inside)
    inside = sp.And(t >= t0, t < t1)
    r = r0 + (r1 - r0) * sp.Piecewise((0, t < t0), (1, t >= t1), (s, True))
    rd = sp.Piecewise(((r1 - r0) * sd / T, inside), (0, True))
    rdd = sp.Piecewise(((r1 - r0) * sdd / T**2, inside), (0, True))
    return r, rd, rdd
