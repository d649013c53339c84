"""Bias forces by the recursive Newton–Euler algorithm in body-local frames (spec section 5).

Lagrange's terms at ``q̈ = 0``, ``e = C(q, q̇) q̇`` (N | N·m), are the joint
forces of an inverse-dynamics pass with zero joint accelerations.  Every
quantity is a spatial vector in the frame that carries it (Featherstone's
convention, written as pairs of 3-vectors):

* motion ``(ω, v)``: angular velocity (rad/s) and the velocity of the
  frame's origin (m/s), both in the frame's own axes;
* force ``(n, F)``: moment about the frame's origin (N·m) and force (N).

Between a frame ``P`` and a frame ``C`` at ``T_PC = [R | p]`` (``C`` in ``P``):

``ω_C = Rᵀ ω_P``, ``v_C = Rᵀ (v_P + ω_P × p)`` (motion, ``P → C``),
``F_P = R F_C``, ``n_P = R n_C + p × F_P`` (force, ``C → P``).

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
formed — against the world-frame composite sums of :mod:`.inertia`, which
remain the reference route (the tests compare the two).

SymPy flattens a sum inside a sum, so a recursion of plain expressions
would repeat every partial sum in every later one; each propagated
component is held (:class:`.lower.Held`, a node the lowering maps to its
argument), so the lowered graph shares it instead.
"""

from __future__ import annotations

import sympy as sp

from ..spec.model import Body
from ..spec.transforms import constant_transform, rotation
from .kinematics import Symbols
from .lower import hold

Vec = tuple  # three SymPy scalars
_ZERO = (sp.Integer(0),) * 3


def _held(v: Vec) -> Vec:
    return tuple(hold(x) for x in v)


def _add(a: Vec, b: Vec) -> Vec:
    return tuple(x + y for x, y in zip(a, b))


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _scale(s: sp.Expr, a: Vec) -> Vec:
    return tuple(s * x for x in a)


def _mul(R: sp.Matrix, a: Vec) -> Vec:
    """``R a`` (3×3 times 3-vector), skipping the zero entries of ``R``."""
    return tuple(sp.Add(*[R[r, c] * a[c] for c in range(3) if R[r, c] != 0]) for r in range(3))


def _tmul(R: sp.Matrix, a: Vec) -> Vec:
    """``Rᵀ a``."""
    return _mul(R.T, a)


class _Step:
    """One rigid step ``T_PC = [R | p]`` between a parent frame and a child frame."""

    def __init__(self, R: sp.Matrix, p: Vec):
        self.R = R
        self.p = p
        self.identity = R == sp.eye(3)

    def motion(self, w: Vec, v: Vec) -> tuple[Vec, Vec]:
        """``(ω, v)`` from the parent's axes and origin to the child's."""
        v = _add(v, _cross(w, self.p))
        if self.identity:
            return w, v
        return _tmul(self.R, w), _tmul(self.R, v)

    def force(self, n: Vec, F: Vec) -> tuple[Vec, Vec]:
        """``(n, F)`` from the child's axes and origin to the parent's."""
        if not self.identity:
            n, F = _mul(self.R, n), _mul(self.R, F)
        return _add(n, _cross(self.p, F)), F


def _constant_step(body: Body, sym: Symbols) -> _Step:
    B = constant_transform(body.constant, sym.expr)
    return _Step(B[:3, :3], tuple(B[:3, 3]))


def _joint_step(kind: str, q: sp.Symbol) -> _Step:
    k = "xyz".index(kind[1].lower())
    if kind[0] == "R":
        return _Step(rotation(kind[1].lower(), q)[:3, :3], _ZERO)
    p = [sp.Integer(0)] * 3
    p[k] = q
    return _Step(sp.eye(3), tuple(p))


def _unit(k: int, s: sp.Expr) -> Vec:
    u = [sp.Integer(0)] * 3
    u[k] = s
    return tuple(u)


def _body_wrench(body: Body, sym: Symbols, w: Vec, v: Vec, aw: Vec, av: Vec) -> tuple[Vec, Vec]:
    """Newton–Euler wrench ``(n, F)`` about the body frame's origin (module docstring)."""
    inertia = body.inertia
    m = sym.expr(inertia.mass)
    c = tuple(sym.expr(x) for x in inertia.com)
    I = [sym.expr(x) for x in inertia.principal]
    vc = _held(_add(v, _cross(w, c)))
    ac = _held(_add(_add(av, _cross(aw, c)), _cross(w, vc)))
    F = _held(_scale(m, ac))
    Iw = tuple(I[k] * w[k] for k in range(3))
    n = _add(_add(tuple(I[k] * aw[k] for k in range(3)), _cross(w, Iw)), _cross(c, F))
    return _held(n), F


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
    qs = {s.name: s for s in sym.q}
    qds = sym.qd_by_name
    index = {s.name: i for i, s in enumerate(sym.q)}
    world_a = _unit(2, gravity) if gravity is not None else _ZERO
    state = {"world": (_ZERO, _ZERO, _ZERO, world_a)}  # frame -> (ω, v, α, a) of its last frame
    steps: dict[str, list] = {}  # body -> [(step, joint or None)], root first
    wrench: dict[str, tuple] = {}
    for b in bodies:
        w, v, aw, av = state[b.parent]
        chain = [(_constant_step(b, sym), None)] + [(_joint_step(j.kind, qs[j.coordinate]), j) for j in b.joints]
        for step, j in chain:
            w, v = step.motion(w, v)
            aw, av = step.motion(aw, av)
            if j is not None:
                k = "xyz".index(j.kind[1].lower())
                s = _unit(k, qds[j.coordinate])
                if j.kind[0] == "R":  # (ω, v) ×ₘ (s, 0) = (ω × s, v × s)
                    aw, av = _add(aw, _cross(w, s)), _add(av, _cross(v, s))
                    w = _add(w, s)
                else:  # (ω, v) ×ₘ (0, s) = (0, ω × s)
                    av = _add(av, _cross(w, s))
                    v = _add(v, s)
            w, v, aw, av = _held(w), _held(v), _held(aw), _held(av)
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
                k = "xyz".index(j.kind[1].lower())
                e[index[j.coordinate]] = n[k] if j.kind[0] == "R" else F[k]
            n, F = (_held(x) for x in step.force(n, F))
        if b.parent != "world":
            if b.parent in wrench:
                pn, pF = wrench[b.parent]
                wrench[b.parent] = (_held(_add(pn, n)), _held(_add(pF, F)))
            else:
                wrench[b.parent] = (n, F)
    return e
