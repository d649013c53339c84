"""Spatial vectors in body-local frames, and the rigid steps between frames (docs/spec.md §1).

Shared by the recursions of :mod:`.rnea` (``e``) and :mod:`.crba` (``M``).
Featherstone's convention, written as pairs of 3-vectors (tuples of three
SymPy scalars), each in the frame that carries it:

* motion ``(ω, v)``: angular velocity (rad/s) and the velocity of the
  frame's origin (m/s), both in the frame's own axes;
* force ``(n, F)``: moment about the frame's origin (N·m) and force (N).

Between a frame ``P`` and a frame ``C`` at ``T_PC = [R | p]`` (``C`` in ``P``):

``ω_C = Rᵀ ω_P``, ``v_C = Rᵀ (v_P + ω_P × p)`` (motion, ``P → C``),
``F_P = R F_C``, ``n_P = R n_C + p × F_P`` (force, ``C → P``).

A body's chain of steps is its constant transform ``B``, then one step per
elementary joint (``Rk``: ``R = R_k(q)``, ``p = 0``; ``Tk``: ``R = 1``,
``p = q e_k``), whose motion axis ``s = (e_k, 0)`` or ``(0, e_k)`` is a unit
vector: a joint's share of a force is one component of it.
"""

from __future__ import annotations

import sympy as sp

from ..model.elements import Body, Joint
from ..model.transforms import constant_transform, rotation
from .kinematics import Symbols
from .lower import hold

Vec = tuple  # three SymPy scalars
ZERO = (sp.Integer(0),) * 3


def held(v: Vec) -> Vec:
    """``v`` with each component held (:func:`.lower.hold`)."""
    return tuple(hold(x) for x in v)


def add(a: Vec, b: Vec) -> Vec:
    return tuple(x + y for x, y in zip(a, b))


def cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def scale(s: sp.Expr, a: Vec) -> Vec:
    return tuple(s * x for x in a)


def mul(R: sp.Matrix, a: Vec) -> Vec:
    """``R a`` (3×3 times 3-vector), skipping the zero entries of ``R``."""
    return tuple(sp.Add(*[R[r, c] * a[c] for c in range(3) if R[r, c] != 0]) for r in range(3))


def unit(k: int, s: sp.Expr) -> Vec:
    """``s e_k``."""
    u = [sp.Integer(0)] * 3
    u[k] = s
    return tuple(u)


class Step:
    """One rigid step ``T_PC = [R | p]`` between a parent frame and a child frame."""

    def __init__(self, R: sp.Matrix, p: Vec):
        self.R = R
        self.p = p
        self.identity = R == sp.eye(3)

    def motion(self, w: Vec, v: Vec) -> tuple[Vec, Vec]:
        """``(ω, v)`` from the parent's axes and origin to the child's."""
        v = add(v, cross(w, self.p))
        if self.identity:
            return w, v
        return mul(self.R.T, w), mul(self.R.T, v)

    def force(self, n: Vec, F: Vec) -> tuple[Vec, Vec]:
        """``(n, F)`` from the child's axes and origin to the parent's."""
        if not self.identity:
            n, F = mul(self.R, n), mul(self.R, F)
        return add(n, cross(self.p, F)), F


def axis(joint: Joint) -> tuple[int, bool]:
    """``(k, rotational)`` of an elementary joint ``Rk`` / ``Tk``: its axis index and whether it turns."""
    return "xyz".index(joint.kind[1].lower()), joint.kind[0] == "R"


def joint_share(joint: Joint, n: Vec, F: Vec) -> sp.Expr:
    """``s_jᵀ (n, F)`` at the joint's frame: the moment about its axis or the force along it."""
    k, rotational = axis(joint)
    return n[k] if rotational else F[k]


def body_chain(body: Body, sym: Symbols) -> list[tuple[Step, Joint | None]]:
    """The steps from the parent's frame to ``body``'s: ``B`` (joint None), then one per joint."""
    qs = {s.name: s for s in sym.q}
    B = constant_transform(body.constant, sym.expr)
    chain = [(Step(B[:3, :3], tuple(B[:3, 3])), None)]
    for j in body.joints:
        k, rotational = axis(j)
        q = qs[j.coordinate]
        chain.append((Step(rotation(j.kind[1].lower(), q)[:3, :3], ZERO) if rotational
                      else Step(sp.eye(3), unit(k, q)), j))
    return chain
