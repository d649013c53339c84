"""The pseudo-inertia matrix of a rigid body (docs/spec.md §2).

One formula, written over any number type that has ``+ - * /``: floats
(:mod:`cranegen.spec.describe` evaluates it at the parameter defaults) and
SymPy expressions (:mod:`cranegen.codegen.energies` builds the mass matrix
from it).  Sharing it keeps the description and the derivation from
drifting apart.
"""

from __future__ import annotations

from collections.abc import Sequence


def pseudo_inertia(mass, com: Sequence, principal: Sequence) -> list[list]:
    """``H = ∫ r̃ r̃ᵀ dm`` (4×4, nested lists) from mass properties.

    ``H₃ = ½ tr(I_c)·1 − I_c + m c cᵀ``, ``H[:3, 3] = H[3, :3] = m c``,
    ``H[3, 3] = m`` (kg·m², kg·m, kg).

    Parameters
    ----------
    mass
        ``m``, kg.
    com
        Centre of mass ``c`` in the body frame, m.
    principal
        Central moments of inertia about axes parallel to the body axes,
        kg·m² (``I_c`` is diagonal in the body frame).
    """
    m, c, Ic = mass, list(com), list(principal)
    half = (Ic[0] + Ic[1] + Ic[2]) / 2
    H = [[m * c[a] * c[b] + ((half - Ic[a]) if a == b else 0) for b in range(3)] + [m * c[a]]
         for a in range(3)]
    H.append([m * c[0], m * c[1], m * c[2], m])
    return H
