"""Mass properties of the crane's links from their cross-sections (docs/spec.md §2).

Every link is a straight steel prism of length ``L`` along its link axis,
running from 0 to ``L`` from its frame origin.  The first section dimension
lies in the boom plane (``u``), the second along the joint axis (``v``).

All functions return SI values: m, m², m⁴, kg, kg·m².
"""

from __future__ import annotations

import math
from dataclasses import dataclass

STEEL_DENSITY = 7850.0  # kg/m³


@dataclass(frozen=True)
class Section:
    """A cross-section: area ``A`` and area second moments ``J_u``, ``J_v``.

    ``J_u = ∫u² dA`` (m⁴) is taken about the section centre along the first
    dimension, ``J_v = ∫v² dA`` along the second.
    """

    label: str
    area: float
    J_u: float
    J_v: float


def rhs(b: float, h: float, t: float) -> Section:
    """Rectangular hollow section ``b × h × t`` (m); ``b`` lies along ``u``.

    ``A = bh − (b−2t)(h−2t)``, ``J_u = [b³h − (b−2t)³(h−2t)]/12``,
    ``J_v = [bh³ − (b−2t)(h−2t)³]/12`` (sharp corners).
    """
    bi, hi = b - 2 * t, h - 2 * t
    return Section(
        label=f"RHS {b * 1e3:g}x{h * 1e3:g}x{t * 1e3:g}",
        area=b * h - bi * hi,
        J_u=(b**3 * h - bi**3 * hi) / 12.0,
        J_v=(b * h**3 - bi * hi**3) / 12.0,
    )


def chs(d: float, t: float) -> Section:
    """Circular hollow section of outer diameter ``d`` and wall ``t`` (m).

    ``A = π(D² − d_i²)/4``, ``J_u = J_v = π(D⁴ − d_i⁴)/64``.
    """
    di = d - 2 * t
    j = math.pi * (d**4 - di**4) / 64.0
    return Section(f"CHS {d * 1e3:g}x{t * 1e3:g}", math.pi * (d**2 - di**2) / 4.0, j, j)


def cs(d: float) -> Section:
    """Solid circular section of diameter ``d`` (m): ``A = πd²/4``, ``J = πd⁴/64``."""
    j = math.pi * d**4 / 64.0
    return Section(f"CS {d * 1e3:g}", math.pi * d**2 / 4.0, j, j)


@dataclass(frozen=True)
class PrismInertia:
    """Mass properties of a prism about its own frame.

    ``mass`` (kg); ``com`` the distance of the centre of mass along the link
    axis (m); ``I_axial``, ``I_u``, ``I_v`` the principal moments about the
    centre of mass (kg·m²) about the link axis, the in-plane normal ``u`` and
    the joint-axis direction ``v``.
    """

    mass: float
    com: float
    I_axial: float
    I_u: float
    I_v: float


def prism_inertia(section: Section, length: float, density: float = STEEL_DENSITY) -> PrismInertia:
    """Mass, centre of mass and central principal moments of a prism.

    ``m = ρAL``, centre at ``L/2``; about the centre
    ``I_axial = ρL(J_u + J_v)``, ``I_u = mL²/12 + ρL J_v`` (rotation about the
    u axis sweeps the axial and v directions), ``I_v = mL²/12 + ρL J_u``.
    These reproduce the spec's pseudo-inertia ``H_aa = ρAL³/3``,
    ``H_uu = ρL J_u``, ``H_vv = ρL J_v`` through
    ``H₃ = ½ tr(I_c)·1 − I_c + m c cᵀ``.
    """
    m = density * section.area * length
    return PrismInertia(
        mass=m,
        com=length / 2.0,
        I_axial=density * length * (section.J_u + section.J_v),
        I_u=m * length**2 / 12.0 + density * length * section.J_v,
        I_v=m * length**2 / 12.0 + density * length * section.J_u,
    )
