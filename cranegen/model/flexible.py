"""Flexible links by rigid finite elements: the ``segments = n`` shorthand of a model file, expanded.

A straight prism of length ``L`` along its link axis ``a`` (section ``A``,
second moments ``J_u = ∫u² dA``, ``J_v = ∫v² dA``, torsion constant ``J_t``,
Young's modulus ``E``, shear modulus ``G``) is split by the classical
rigid-finite-element division (Kruszewski, Wittbrodt et al.):

* *primary division*: ``n`` equal parts of length ``Δ = L/n``; one
  spring-damper element sits at the middle of each, at ``s_k = (k − ½) Δ``,
  ``k = 1 … n``;
* *secondary division*: the rigid elements lie between those points: element
  0 from 0 to ``Δ/2`` (it keeps the link's own joints, e.g. the luffing
  rotation), elements 1 … n−1 of length ``Δ``, element ``n`` from
  ``L − Δ/2`` to ``L``: ``n + 1`` rigid prisms, each with the mass and
  inertia of its piece of the section (so together exactly the rigid link).

Each spring-damper element is a rotation joint whose stiffness is that of
the part of the beam it stands for, ``k = EJ/Δ``:

* bending in the link's plane, about ``v`` (the joint-axis direction):
  ``k_bend = E J_u / Δ`` (N·m/rad);
* with ``flex = "3d"`` also bending out of the plane, about ``u``:
  ``k_sway = E J_v / Δ``, and torsion about the axis, ``k_twist = G J_t / Δ``.

Why the half elements at the ends: the spring at the middle of its part
carries that part's curvature, and for a cantilever under a tip load ``P``
the tip deflection is then ``Δ/(EJ) Σ_k P (L − s_k)² = PL³/(3EJ) · (1 − 1/(4n²))``
— second order in ``1/n`` — where springs at the element ends give first
order.  The damper is stiffness-proportional, ``c = β k`` (β in s, the
body's ``segment_damping``): a modal damping ratio ``ζ = β ω / 2``.

Everything here is plain data: the expanded bodies and springs are ordinary
:class:`~.model.Body` and :class:`~.model.JointSpring` records; children and
points on the link move to the element that holds their position along the
axis (the translation along ``a`` less the element's start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

FLEX_KINDS = ("plane", "3d")


def torsion_constant(shape: str, dims: dict) -> float:
    """Saint-Venant torsion constant ``J_t`` (m⁴) of a section.

    ``rhs``: Bredt's thin-walled closed section, ``J_t = 4 A_m² t / p_m`` with the
    mid-wall area ``A_m = (b − t)(h − t)`` and perimeter ``p_m = 2(b + h − 2t)``;
    ``chs``: ``π (d⁴ − d_i⁴)/32``, ``d_i = d − 2t``; ``cs``: ``π d⁴/32`` (the polar
    moment: exact for round sections).
    """
    if shape == "rhs":
        b, h, t = dims["b"], dims["h"], dims["t"]
        am = (b - t) * (h - t)
        return 4.0 * am**2 * t / (2.0 * (b + h - 2.0 * t))
    if shape == "chs":
        d, t = dims["d"], dims["t"]
        return math.pi * (d**4 - (d - 2.0 * t) ** 4) / 32.0
    if shape == "cs":
        return math.pi * dims["d"] ** 4 / 32.0
    raise ValueError(f"unknown section shape {shape!r}")


@dataclass(frozen=True)
class Division:
    """The rigid-finite-element division of a link of length ``length`` (m) into ``n`` parts.

    ``starts[i]`` and ``lengths[i]`` (m) of the ``n + 1`` rigid elements along
    the axis; ``joints[k-1] = (k − ½) Δ`` the spring-damper positions.
    """

    length: float
    n: int

    @property
    def exact_part(self) -> Fraction:
        """Δ = L/n as the exact rational of the model's decimal ``L`` (the generated code reads it exactly)."""
        return Fraction(repr(float(self.length))) / self.n

    @property
    def part(self) -> float:
        """Δ = L/n (m): the length a spring-damper stands for."""
        return float(self.exact_part)

    @property
    def exact_starts(self) -> tuple[Fraction, ...]:
        return (Fraction(0),) + tuple((k - Fraction(1, 2)) * self.exact_part for k in range(1, self.n + 1))

    @property
    def starts(self) -> tuple[float, ...]:
        return tuple(float(s) for s in self.exact_starts)

    @property
    def lengths(self) -> tuple[float, ...]:
        half = float(self.exact_part / 2)
        return (half,) + (self.part,) * (self.n - 1) + (half,)

    def element_at(self, s: float) -> int:
        """The rigid element holding the axial position ``s`` (m); a joint point belongs to the outer one."""
        k = math.floor(s / self.part + 0.5)  # element k starts at (k − ½) Δ
        return min(max(k, 0), self.n)


def element_name(body: str, k: int) -> str:
    """Name of rigid element ``k`` of ``body``: element 0 keeps the link's name."""
    return body if k == 0 else f"{body}_e{k}"


def joint_names(body: str, k: int, flex: str) -> list[tuple[str, str]]:
    """``(role, coordinate)`` of the spring-damper joints between elements ``k − 1`` and ``k``."""
    roles = ("bend",) if flex == "plane" else ("bend", "sway", "twist")
    return [(r, f"{body}_{r}{k}") for r in roles]
