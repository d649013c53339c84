"""Ropes and slings: tension-only Kelvin–Voigt elements (docs/spec.md §4).

Between points ``p_a(q)`` and ``p_b(q)``, length ``ℓ = |p_a − p_b|`` (m),
unstretched length ``ℓ0``, stiffness ``k = EA/ℓ0`` (N/m), damping ``c``
(N·s/m):

``N = k (ℓ − ℓ0) + c ℓ̇`` while ``ℓ > ℓ0`` and that is ``> 0``, else 0 (N);
``Q_j = −N ∂ℓ/∂q_j``; ``V = ½ k (ℓ − ℓ0)²`` while stretched (J);
``P = (N − k (ℓ − ℓ0)⁺) ℓ̇`` (W): ``c ℓ̇²`` while the rope pulls, and
``−k (ℓ − ℓ0) ℓ̇ > 0`` while the damper would push (the rope goes slack).

The statics forces are two-sided, ``−k (ℓ − ℓ0) ∂ℓ/∂q``, so the residual is
smooth for Newton's method.

A rope on a winch (hoisting) has ``ℓ0 = L − R θ``, θ the drum's coordinate:
the stiffness ``k = EA/ℓ0`` is the current free length's and the damper acts
on the stretch rate ``ṡ = ℓ̇ − ℓ̇0`` (``ℓ̇0 = −R θ̇``), so a rope reeled in at
constant speed carries no damper force.  ``V = EA s²/(2 ℓ0)`` (s = ℓ − ℓ0)
now depends on θ too: the drum gets ``Q_θ = −∂V/∂θ − c ṡ ∂s/∂θ =
−R (N + w)``, ``w = EA s²/(2 ℓ0²)`` the strain energy per metre of rope
that the drum takes in.  With it ``E_mechanical`` (drum included) changes
by exactly the winch drive's work minus the damper's: the drive's
reaction is the winch torque and ``P_drive`` its power.
"""

from __future__ import annotations

import sympy as sp
from sympy.functions.elementary.piecewise import ExprCondPair

from ..model.elements import Model
from .forces import ForceContribution, point_wrench
from .kinematics import FrameKinematics, Symbols, point_position, point_velocity
from .lower import hold_entries


def _positive(x: sp.Expr) -> sp.Basic:
    """``x > 0``, unevaluated (evaluating asks SymPy's assumptions of the whole tree of ``x``)."""
    return sp.StrictGreaterThan(x, 0, evaluate=False)


def _both(a: sp.Basic, b: sp.Basic) -> sp.Basic:
    """``a ∧ b`` as written: SymPy's ``And`` sorts and canonicalises its arguments by walking them as trees."""
    out = sp.Basic.__new__(sp.And, a, b)
    out._argset = frozenset((a, b))
    return out


def _where(expr: sp.Expr, cond: sp.Basic) -> sp.Expr:
    """``expr`` where ``cond`` holds, else 0: ``Piecewise((expr, cond), (0, True))`` as written.

    SymPy's own construction of it walks ``expr`` and ``cond`` as trees,
    visiting a shared sub-tree once per path to it (the rope's length at the
    tip of booms in 8 parts: longer than the rest of the derivation); the
    pieces here need none of its simplifications.
    """
    return sp.Basic.__new__(sp.Piecewise, sp.Tuple.__new__(ExprCondPair, expr, cond),
                            sp.Tuple.__new__(ExprCondPair, sp.Integer(0), sp.true))


def rope_forces(model: Model, kin: dict[str, FrameKinematics], sym: Symbols) -> ForceContribution:
    """Generalized forces (as wrenches on the two bodies), stored energy, dissipation and tension of every rope.

    With ``u = (p_a − p_b)/ℓ``: ``ℓ̇ = u·(ṗ_a − ṗ_b)``, the rope pulls ``p_a`` with
    ``−N u`` and ``p_b`` with ``+N u``, so ``Q_j = −N ∂ℓ/∂q_j``.
    """
    P = sym.by_name
    out = ForceContribution()
    for rope in model.ropes:
        pa_, pb_ = model.point(rope.point_a), model.point(rope.point_b)
        fa, fb = kin[pa_.body], kin[pb_.body]
        pa = point_position(fa, [sym.expr(v) for v in pa_.position])
        pb = point_position(fb, [sym.expr(v) for v in pb_.position])
        dvec = pa - pb
        length = sp.sqrt((dvec.T * dvec)[0, 0])
        # u and the force N u are held: SymPy would flatten their products into
        # every product that uses them (ℓ̇, the moments p × F) and repeat them there
        u = hold_entries(dvec / length)
        ldot = (u.T * (point_velocity(fa, pa) - point_velocity(fb, pb)))[0, 0]
        l0 = sym.expr(rope.length)
        rate = ldot  # the stretch rate
        if rope.winch is not None:
            theta, R = P[rope.winch.coordinate], sym.expr(rope.winch.radius)
            l0 = l0 - R * theta
            rate = ldot + R * P[f"{rope.winch.coordinate}_dot"]
        k_ax = P[rope.axial_stiffness] / l0
        stretch = length - l0
        n_lin = k_ax * stretch + P[rope.damping] * rate
        taut = _positive(stretch)
        N = _where(n_lin, _both(taut, _positive(n_lin)))
        elastic = _where(k_ax * stretch, taut)
        N_static = k_ax * stretch  # two-sided while solving statics
        pull, pull_static = hold_entries(N * u), hold_entries(N_static * u)
        for body, p, sign in ((pa_.body, pa, -1), (pb_.body, pb, 1)):
            out.wrenches.append(point_wrench(body, p, sign * pull))
            out.wrenches_static.append(point_wrench(body, p, sign * pull_static))
            if body in model.crane_bodies:  # the load's pull on the machine, for the stability outputs
                out.acting.append((f"rope_{rope.name}", p, sign * pull))
        out.potential.append(_where(k_ax * stretch**2 / 2, taut))
        out.dissipation.append((N - elastic) * rate)
        out.tensions.append(N)
        if rope.winch is not None:  # the drum's share: −R (N + w), w the strain energy per metre taken in
            w = P[rope.axial_stiffness] * stretch**2 / (2 * l0**2)
            out.Q.append((rope.winch.coordinate, -R * (N + _where(w, taut))))
            out.Q_static.append((rope.winch.coordinate, -R * (N_static + w)))
    return out
