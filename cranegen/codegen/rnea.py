"""Bias forces by the recursive Newton–Euler algorithm in body-local frames (docs/spec.md §5).

Lagrange's terms at ``q̈ = 0``, ``e = C(q, q̇) q̇`` (N | N·m), are the joint
forces of an inverse-dynamics pass with zero joint accelerations.  Every
quantity is a spatial vector in the frame that carries it, stepped between
frames as :mod:`.spatial` writes (Featherstone's convention as pairs of
3-vectors: motion ``(ω, v)``, force ``(n, F)``).

Each elementary joint ``j`` (``Rk`` or ``Tk`` about / along the local axis
``e_k``) is one such step with ``R = R_k(q_j), p = 0`` or ``R = 1, p = q_j e_k``
and adds its motion ``s_j q̇_j``, ``s_j = (e_k, 0)`` or ``(0, e_k)``, which is
the same vector before and after the joint.  Forward, from the world (at
rest, or accelerating by ``+g e_z`` to bring gravity in):

``V_C = X V_P + s_j q̇_j``, ``A_C = X A_P + (X V_P) ×ₘ s_j q̇_j``

(``A`` the spatial acceleration at ``q̈ = 0``, ``(ω, v) ×ₘ (ω', v') =
(ω × ω', ω × v' + v × ω')``).  At a body with mass ``m``, centre of mass
``c`` and central inertia ``I_c = diag(I)`` along its axes (kg, m, kg·m²):

``v_c = v + ω × c``, ``a_c = a + α × c + ω × v_c`` (the classical
acceleration of the centre of mass, m/s²), ``F = m a_c``,
``n = I_c α + ω × (I_c ω) + c × F``.

Backward, children before parents, the body's wrench plus its subtree's
passes through the body's joints in reverse; ``e_j = s_j · (n, F)`` there
(one component, since ``s_j`` is a unit vector).  The constant transforms
``B`` are mostly signed permutations, the joint transforms hold one cosine
and sine, so a step costs a few dozen operations and no world quantity is
formed — against the world-frame composite sums of :mod:`.energies`, which
remain the reference route (the tests compare the two).

SymPy flattens a sum inside a sum, so a recursion of plain expressions
would repeat every partial sum in every later one; each propagated
component is held (:class:`.lower.Held`, a node the lowering maps to its
argument), so the lowered graph shares it instead.
"""

from __future__ import annotations

import sympy as sp

from ..model.elements import Body
from .kinematics import Symbols
from .spatial import ZERO, Vec, add, axis, body_chain, cross, held, joint_share, scale, unit


def _body_wrench(body: Body, sym: Symbols, w: Vec, v: Vec, aw: Vec, av: Vec) -> tuple[Vec, Vec]:
    """Newton–Euler wrench ``(n, F)`` about the body frame's origin (module docstring)."""
    inertia = body.inertia
    m = sym.expr(inertia.mass)
    c = tuple(sym.expr(x) for x in inertia.com)
    I = [sym.expr(x) for x in inertia.principal]
    vc = held(add(v, cross(w, c)))
    ac = held(add(add(av, cross(aw, c)), cross(w, vc)))
    F = held(scale(m, ac))
    if inertia.has_products:  # the full central tensor: (I_c x)_k = Σ_l I_kl x_l
        Ic = [[sym.expr(inertia.tensor_entry(k, l)) for l in range(3)] for k in range(3)]
        Iw = tuple(sp.Add(*[Ic[k][l] * w[l] for l in range(3)]) for k in range(3))
        Iaw = tuple(sp.Add(*[Ic[k][l] * aw[l] for l in range(3)]) for k in range(3))
    else:
        Iw = tuple(I[k] * w[k] for k in range(3))
        Iaw = tuple(I[k] * aw[k] for k in range(3))
    n = add(add(Iaw, cross(w, Iw)), cross(c, F))
    return held(n), F


def bias_forces(bodies: tuple[Body, ...], sym: Symbols, gravity: sp.Expr | None = None) -> sp.Matrix:
    """``e`` (n×1 over ``sym.q``; N | N·m) of ``bodies`` by recursive Newton–Euler (module docstring).

    Parameters
    ----------
    bodies
        A set of whole subtrees of the model, parents first.
    sym
        Symbols of the coordinates (rows of the result), velocities and parameters.
    gravity
        ``g`` (m/s², along −z): the world then accelerates by ``+g e_z``, and the
        result is ``e − Q_g``.  ``None``: no gravity, the result is ``e``.
    """
    qds = sym.qd_by_name
    index = {s.name: i for i, s in enumerate(sym.q)}
    world_a = unit(2, gravity) if gravity is not None else ZERO
    state = {"world": (ZERO, ZERO, ZERO, world_a)}  # frame -> (ω, v, α, a) of its last frame
    steps: dict[str, list] = {}  # body -> [(step, joint or None)], root first
    wrench: dict[str, tuple] = {}
    for b in bodies:
        w, v, aw, av = state[b.parent]
        chain = body_chain(b, sym)
        for step, j in chain:
            w, v = step.motion(w, v)
            aw, av = step.motion(aw, av)
            if j is not None:
                k, rotational = axis(j)
                s = unit(k, qds[j.coordinate])
                if rotational:  # (ω, v) ×ₘ (s, 0) = (ω × s, v × s)
                    aw, av = add(aw, cross(w, s)), add(av, cross(v, s))
                    w = add(w, s)
                else:  # (ω, v) ×ₘ (0, s) = (0, ω × s)
                    av = add(av, cross(w, s))
                    v = add(v, s)
            w, v, aw, av = held(w), held(v), held(aw), held(av)
        state[b.name] = (w, v, aw, av)
        steps[b.name] = chain
        if b.inertia is not None:
            wrench[b.name] = _body_wrench(b, sym, w, v, aw, av)

    e = sp.zeros(len(sym.q), 1)
    for b in reversed(bodies):
        if b.name not in wrench:
            continue  # nothing with mass below this body
        n, F = wrench[b.name]
        for step, j in reversed(steps[b.name]):
            if j is not None:
                e[index[j.coordinate]] = joint_share(j, n, F)
            n, F = (held(x) for x in step.force(n, F))
        if b.parent != "world":
            if b.parent in wrench:
                pn, pF = wrench[b.parent]
                wrench[b.parent] = (held(add(pn, n)), held(add(pF, F)))
            else:
                wrench[b.parent] = (n, F)
    return e
