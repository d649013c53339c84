"""Kinematics along the tree in world twists: transforms, velocities, points (docs/spec.md §1).

Every body frame has ``T_i = T_parent · B_i · D(q_i)`` (4×4, m).  Each
elementary joint ``j`` contributes its *world twist*
``Ω̂_j = T_j Ω_j T_j⁻¹`` (4×4, last row zero): ``[S(ω) | p × ω]`` for a
rotation about the unit axis ``ω`` through ``p``, ``[0 | u]`` for a slide
along ``u``, both read off the frame ``T_j`` that carries the joint.  Then,
for every body ``i`` with the joints ``j`` on its path from the world:

``∂T_i/∂q_j = Ω̂_j T_i``,  ``Ṫ_i = V_i T_i`` with ``V_i = Σ_j Ω̂_j q̇_j``,
``T̈_i|_(q̈=0) = (A_i + V_i²) T_i`` with ``A_i = Σ_j [V_j, Ω̂_j] q̇_j``,

(``[X, Y] = XY − YX``; ``V_j`` the velocity of the frame carrying joint
``j``, since ``d Ω̂_j/dt = [V_j, Ω̂_j]``), all built in one forward pass
without symbolic differentiation and without the ``O(n²)`` products of
``∂T_i/∂q_j`` matrices.  Points ``p = T r̃`` have ``∂p/∂q_j = Ω̂_j p``
and ``ṗ = V p``.  Nothing is expanded or simplified, so the expression
trees stay shared.

SymPy flattens a sum inside a sum (and a product inside a product): the
origin ``p_i = p_parent + R_parent r`` of a transform, and ``V_i``, ``A_i``,
would repeat every partial sum of the path in every later one, and every
point ``T r̃`` and its users (``δ``, ``p_a − p_b``) would repeat the sums of
``T``.  Each entry of ``T`` and each component of ``V`` and ``A`` is
therefore held (:class:`.lower.Held`, a node the lowering maps to its
argument) after every constant and joint step, and so are the points ``p``
and their velocities ``ṗ``: the lowered graph shares the partial sums
along the tree.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..model.elements import Body
from ..model.transforms import constant_transform, exact, joint_transform
from .lower import hold_entries

_ZERO4 = sp.zeros(4, 4)


class Symbols:
    """The symbols of one model: coordinates ``q`` (m | rad), velocities ``q̇``,
    time ``t`` (s) and parameters ``p`` (SI), all real."""

    def __init__(self, coordinates: list[str], parameters: list[str]):
        self.q = [sp.Symbol(c, real=True) for c in coordinates]
        self.qd = [sp.Symbol(f"{c}_dot", real=True) for c in coordinates]
        self.t = sp.Symbol("t", real=True)
        self.p = [sp.Symbol(n, real=True) for n in parameters]
        self.by_name = {s.name: s for s in self.q + self.qd + self.p + [self.t]}

    def expr(self, value) -> sp.Expr:
        """A model expression (number or string of parameter names) in SymPy."""
        if isinstance(value, str):
            return sp.parse_expr(value, local_dict=self.by_name, evaluate=True)
        return exact(value)

    @property
    def qd_by_name(self) -> dict:
        """Coordinate name -> its velocity symbol."""
        return dict(zip([s.name for s in self.q], self.qd))


@dataclass
class FrameKinematics:
    """``T`` of a body frame, the world twists of the joints on its path, and the frame's velocity.

    ``twists`` maps coordinate name -> ``Ω̂_j`` as the vectors ``(ω, v)``, in
    path order (root first); ``velocity`` is ``V`` (``Ṫ = V T``) and ``bias``
    ``A``, the part of ``V̇`` at ``q̈ = 0`` (``T̈ = (A + V²) T`` there), both as
    ``(ω, v)``; :attr:`V` and :attr:`A` give them as 4×4 matrices.  SI.
    """

    T: sp.Matrix
    twists: dict
    velocity: tuple
    bias: tuple

    @property
    def V(self) -> sp.Matrix:
        return twist_matrix(*self.velocity)

    @property
    def A(self) -> sp.Matrix:
        return twist_matrix(*self.bias)


def twist_matrix(w: sp.Matrix, v: sp.Matrix) -> sp.Matrix:
    """``[S(ω) | v]`` over a zero last row (4×4) of the twist ``(ω, v)``."""
    W = sp.zeros(4, 4)
    W[0, 1], W[0, 2], W[1, 0], W[1, 2], W[2, 0], W[2, 1] = -w[2], w[1], w[2], -w[0], -w[1], w[0]
    W[:3, 3] = v
    return W


def world_twist(T: sp.Matrix, kind: str) -> tuple[sp.Matrix, sp.Matrix]:
    """``(ω, v)`` of ``Ω̂ = T Ω T⁻¹`` for an elementary joint carried by frame ``T`` (module docstring)."""
    a = "xyz".index(kind[1].lower())
    axis = T[:3, a]
    if kind[0] == "T":
        return sp.zeros(3, 1), axis
    return axis, T[:3, 3].cross(axis)


def twist_bracket(a: tuple, b: tuple) -> tuple[sp.Matrix, sp.Matrix]:
    """``[A, B] = AB − BA`` of two twists as vectors: ``(ω_a × ω_b, ω_a × v_b − ω_b × v_a)``."""
    (wa, va), (wb, vb) = a, b
    return wa.cross(wb), wa.cross(vb) - wb.cross(va)


def body_kinematics(bodies: tuple[Body, ...], sym: Symbols) -> dict[str, FrameKinematics]:
    """Kinematics of every body frame, parents first (module docstring).

    Twists are carried as vectors ``(ω, v)``: a bracket is three cross products.
    ``T``, ``V`` and ``A`` are held after every step (module docstring): each
    later frame reuses them as single nodes.
    """
    qs = {s.name: s for s in sym.q}
    qds = sym.qd_by_name
    zero = (sp.zeros(3, 1), sp.zeros(3, 1))
    world = FrameKinematics(sp.eye(4), {}, zero, zero)
    out: dict[str, FrameKinematics] = {}
    for b in bodies:
        parent = world if b.parent == "world" else out[b.parent]
        T = hold_entries(parent.T * constant_transform(b.constant, sym.expr))
        twists, V, A = dict(parent.twists), parent.velocity, parent.bias
        for j in b.joints:
            W = world_twist(T, j.kind)
            qd = qds[j.coordinate]
            bw, bv = twist_bracket(V, W)
            A = (hold_entries(A[0] + bw * qd), hold_entries(A[1] + bv * qd))
            V = (hold_entries(V[0] + W[0] * qd), hold_entries(V[1] + W[1] * qd))
            twists[j.coordinate] = W
            T = hold_entries(T * joint_transform(j.kind, qs[j.coordinate]))
        out[b.name] = FrameKinematics(T, twists, V, A)
    return out


def relative_transform(bodies: tuple[Body, ...], frame: str, body: str, sym: Symbols) -> sp.Matrix:
    """``T_frame⁻¹ T_body`` for a ``body`` below ``frame`` in the tree.

    The product of the constant and joint transforms from ``frame`` down to
    ``body``; it holds only the coordinates of that path.
    """
    by_name = {b.name: b for b in bodies}
    chain = []
    name = body
    while name != frame:
        if name == "world":
            raise ValueError(f"body {body!r} is not below frame {frame!r}")
        chain.append(by_name[name])
        name = by_name[name].parent
    qs = {s.name: s for s in sym.q}
    T = sp.eye(4)
    for b in reversed(chain):
        T = T * constant_transform(b.constant, sym.expr)
        for j in b.joints:
            T = T * joint_transform(j.kind, qs[j.coordinate])
    return T


def point_position(fk: FrameKinematics, r: list) -> sp.Matrix:
    """World position ``p = (T r̃)[:3]`` (m) of the body point ``r``, held (module docstring)."""
    return hold_entries((fk.T * sp.Matrix([*r, 1]))[:3, 0])


def point_velocity(fk: FrameKinematics, p: sp.Matrix) -> sp.Matrix:
    """``ṗ = (V p̃)[:3]`` (m/s) of a point at ``p`` (world, m) fixed in the body of ``fk``."""
    w, v = fk.velocity
    return hold_entries(w.cross(p) + v)
