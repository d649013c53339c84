"""Exact elementary transforms of the model (docs/spec.md §1), in SymPy.

A body's transform is ``T_i = T_parent · B_i · D(q)``: ``B_i`` is a product
of constant translations ``Tr(x, y, z)`` (m) and rotations ``Rx Ry Rz`` by
multiples of 90° (written in degrees), ``D`` an elementary joint ``Rx Ry Rz``
(angle in rad) or ``Tx Ty Tz`` (displacement in m).  Everything is exact:
decimal model numbers become rationals, ``sp.rad`` keeps 90° exact, so the
same model always gives the same expressions.

The derivation multiplies these symbolic transforms along the tree; the
description evaluates ``B`` to floats (exactly, without SymPy, for numbers
and quarter turns; through :func:`constant_transform` otherwise).  SymPy is
imported by the functions, not by this module: the model as data stays light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    import sympy as sp


def exact(x) -> sp.Expr:
    """A model number as an exact SymPy number (its decimal repr is exact).

    ``0.35`` becomes ``7/20``, ``2`` and ``2.0`` become ``Integer(2)``; a
    SymPy expression passes through unchanged.
    """
    import sympy as sp

    if isinstance(x, (int, float)):
        return sp.Rational(repr(float(x))) if not float(x).is_integer() else sp.Integer(int(x))
    return x


def rotation(axis: str, angle) -> sp.Matrix:
    """``Rx``, ``Ry`` or ``Rz`` (``axis`` "x", "y", "z") by ``angle`` (rad), 4×4."""
    import sympy as sp

    c, s = sp.cos(angle), sp.sin(angle)
    if axis == "x":
        R = [[1, 0, 0], [0, c, -s], [0, s, c]]
    elif axis == "y":
        R = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    else:
        R = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T = sp.eye(4)
    T[:3, :3] = sp.Matrix(R)
    return T


def translation(x, y, z) -> sp.Matrix:
    """``Tr(x, y, z)`` (m), 4×4."""
    import sympy as sp

    T = sp.eye(4)
    T[0, 3], T[1, 3], T[2, 3] = x, y, z
    return T


def constant_transform(ops: tuple[tuple, ...], number=exact) -> sp.Matrix:
    """``B`` as the product of its elementary operations, exactly.

    ``("Tr", x, y, z)`` is a translation (m), ``("Rx"|"Ry"|"Rz", deg)`` a
    rotation in degrees (``sp.rad`` keeps multiples of 90° exact).  An entry
    may be an expression in parameter names (a string): ``number`` turns
    every entry into SymPy — :func:`exact` for numbers only; the derivation
    passes its parameter symbols, the description the parameter defaults.
    """
    import sympy as sp

    B = sp.eye(4)
    for op in ops:
        if op[0] == "Tr":
            B = B * translation(*(number(v) for v in op[1:]))
        else:
            B = B * rotation(op[0][1].lower(), sp.rad(number(op[1])))
    return B


def joint_transform(kind: str, q: sp.Symbol) -> sp.Matrix:
    """``D(q)`` of an elementary joint: ``Rx Ry Rz`` rotate (rad), ``Tx Ty Tz`` slide (m)."""
    axis = kind[1].lower()
    if kind[0] == "R":
        return rotation(axis, q)
    v = {"x": (q, 0, 0), "y": (0, q, 0), "z": (0, 0, q)}[axis]
    return translation(*v)
