"""The pseudo-inertia matrix of a rigid body (docs/spec.md §2).

One formula, written over any number type that has ``+ - * /``: floats
(:mod:`cranegen.model.describe` evaluates it at the parameter defaults) and
SymPy expressions (:mod:`cranegen.codegen.energies` builds the mass matrix
from it).  Sharing it keeps the description and the derivation from
drifting apart.
"""

from __future__ import annotations

from collections.abc import Sequence


def pseudo_inertia(mass, com: Sequence, principal: Sequence, products: Sequence = (0, 0, 0)) -> list[list]:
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
        kg·m² (the diagonal of ``I_c``).
    products
        The off-diagonal entries ``(I_xy, I_xz, I_yz)`` of ``I_c``, kg·m²
        (default zeros: ``I_c`` diagonal in the body frame); they enter
        ``H₃`` with the opposite sign.
    """
    m, c, Ic = mass, list(com), list(principal)
    off = {(0, 1): products[0], (0, 2): products[1], (1, 2): products[2]}
    half = (Ic[0] + Ic[1] + Ic[2]) / 2
    H = [[m * c[a] * c[b] + ((half - Ic[a]) if a == b else 0) for b in range(3)] + [m * c[a]]
         for a in range(3)]
    for (a, b), P in off.items():
        if not (isinstance(P, (int, float)) and P == 0):  # zero products leave H as it was, bit for bit
            H[a][b] = H[a][b] - P
            H[b][a] = H[b][a] - P
    H.append([m * c[0], m * c[1], m * c[2], m])
    return H
