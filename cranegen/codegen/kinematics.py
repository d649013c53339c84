"""Kinematics along the tree: transforms, their derivatives, points (spec section 1).

Every body frame has ``T_i = T_parent · B_i · D(q_i)`` (4×4, m).  Derivatives
follow from the joint generators ``Ω`` (``∂D(q)/∂q = D(q) Ω``), so
``T_i,j = ∂T_i/∂q_j``, ``Ṫ_i`` and ``Ä_i`` (``T̈_i`` at ``q̈ = 0``) are built
along the tree in one pass, without symbolic differentiation.  For a parent
``p`` and one elementary factor ``A``:

``T = T_p A``, ``T_,j = T_p,j A``, ``T_,q = T Ω``, ``Ṫ = Ṫ_p A + T Ω q̇``,
``Ä = Ä_p A + 2 Ṫ_p A Ω q̇ + T Ω² q̇²``.

Nothing is expanded or simplified, so the expression trees stay shared.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..spec.model import Body
from ..spec.transforms import constant_transform, exact, joint_generator, joint_transform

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
    """``T``, its partial derivatives ``dT[q]``, ``Ṫ`` and ``Ä`` (``T̈`` at ``q̈=0``)."""

    T: sp.Matrix
    dT: dict  # coordinate name -> ∂T/∂q (insertion order = tree order)
    Td: sp.Matrix
    Tqv: sp.Matrix


def _mul_joint(fk: FrameKinematics, kind: str, q, qd) -> FrameKinematics:
    D = joint_transform(kind, q)
    G = joint_generator(kind)
    T = fk.T * D
    dT = {k: v * D for k, v in fk.dT.items()}
    TG = T * G
    dT[q.name] = TG
    TdD = fk.Td * D
    Td = TdD + TG * qd
    Tqv = fk.Tqv * D + 2 * qd * (TdD * G) + (qd**2) * (TG * G)
    return FrameKinematics(T, dT, Td, Tqv)


def _mul_const(fk: FrameKinematics, B: sp.Matrix) -> FrameKinematics:
    if B == sp.eye(4):
        return fk
    return FrameKinematics(fk.T * B, {k: v * B for k, v in fk.dT.items()}, fk.Td * B, fk.Tqv * B)


def body_kinematics(bodies: tuple[Body, ...], sym: Symbols) -> dict[str, FrameKinematics]:
    """Kinematics of every body frame, parents first (module docstring)."""
    qs = {s.name: s for s in sym.q}
    qds = sym.qd_by_name
    world = FrameKinematics(sp.eye(4), {}, _ZERO4, _ZERO4)
    out: dict[str, FrameKinematics] = {}
    for b in bodies:
        fk = world if b.parent == "world" else out[b.parent]
        fk = _mul_const(fk, constant_transform(b.constant, sym.expr))
        for j in b.joints:
            fk = _mul_joint(fk, j.kind, qs[j.coordinate], qds[j.coordinate])
        out[b.name] = fk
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


def point_jacobian(fk: FrameKinematics, r: list) -> tuple[sp.Matrix, dict]:
    """Position ``p = T r̃`` (m) of a body point ``r`` and its Jacobian columns
    ``∂p/∂q_j = T_,j r̃`` (coordinate name -> 3×1)."""
    rt = sp.Matrix([*r, 1])
    return (fk.T * rt)[:3, 0], {k: (v * rt)[:3, 0] for k, v in fk.dT.items()}


def point_velocity(jac: dict, qd_by_name: dict) -> sp.Matrix:
    """``ṗ = Σ_j ∂p/∂q_j q̇_j`` (m/s) from the Jacobian columns."""
    v = sp.zeros(3, 1)
    for k, col in jac.items():
        v += col * qd_by_name[k]
    return v
