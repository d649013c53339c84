"""Stage 2 — derive the equations of motion with SymPy (docs/spec.md §5–6).

Joint coordinates with homogeneous transformation matrices, in the paper's
block form

``M q̈ + Cᵀλ = f``, ``f = Q − e``, ``C q̈ = d``,

assembled from one module per contribution:

* :mod:`.kinematics` — ``T_i``, the world twists of the joints, ``V_i`` and ``A_i`` along the tree;
* :mod:`.energies` — gravity, kinetic and potential energy by composite bodies
  (the crane's terms derived once and shared by every load variant), with
  ``M`` from :mod:`.crba` (composite rigid bodies in body-local frames, on the
  spatial vectors of :mod:`.spatial`) and ``e`` from :mod:`.rnea` (recursive
  Newton–Euler in body-local frames), each about a third of the operations
  of the world-frame composite sums;
* :mod:`.supports`, :mod:`.ropes` — the force elements, as world wrenches (:mod:`.forces`);
* :mod:`.joint_springs` — spring-dampers on joint coordinates (rigid finite elements);
* :mod:`.wind` — drag on a load that declares wind;
* :mod:`.drives` — the prescribed motion ``r(t)`` of d1..d4;
* :mod:`.constraints` — ``Φ`` and its time derivatives (``C``, ``Φ̇``, ``d`` with
  Baumgarte terms follow after lowering, by algorithmic differentiation:
  :func:`.constraints.constraint_terms`);
* :mod:`.statics_residual` — the terms of the residual of the initial equilibrium.

Nothing is expanded or simplified: the expression trees stay shared and the
lowering stage turns shared sub-trees into shared CasADi nodes.  The result,
:class:`Derivation`, is plain SymPy matrices.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..model.elements import Model
from .constraints import constraint_equations, cut_joint_residuals, sympy_constraint_terms, ConstraintEquations
from .drives import drive_reference
from .forces import AppliedForces, add_contribution, wrench_forces
from .joint_springs import joint_spring_forces
from .wind import wind_forces
from .energies import crane_inertial_terms, inertial_terms, world_pseudo_inertia
from .kinematics import Symbols
from .ropes import rope_forces
from .statics_residual import statics_terms
from .supports import support_forces


@dataclass
class Derivation:
    """All symbolic results for one load variant (SI units).

    ``M q̈ + Cᵀλ = f`` with ``f = Q − e``; ``C q̈ = d``.  ``C``, ``Φ̇`` and ``d`` are not
    among them: the lowering takes them from ``Φ`` by algorithmic differentiation
    (:func:`.constraints.constraint_terms`); :meth:`sympy_constraint_terms` takes them in SymPy.
    """

    model: Model
    sym: Symbols
    M: sp.Matrix  # n×n mass matrix, kg / kg·m / kg·m²
    e: sp.Matrix  # Coriolis, gyroscopic, centrifugal terms
    Q: sp.Matrix  # generalized applied forces (gravity, supports, ropes)
    f: sp.Matrix  # Q − e
    Phi: sp.Matrix  # constraints: 4 cut-joint rows, then 4 drive rows
    Phi_t: sp.Matrix  # ∂Φ/∂t
    minus_Phi_tt: sp.Matrix  # −∂²Φ/∂t²
    drive_reference: sp.Matrix  # 4×3: r, ṙ, r̈ per drive
    kinetic_energy: sp.Expr
    load_kinetic_energy: sp.Expr
    potential_gravity: sp.Expr
    potential_elastic: sp.Expr
    dissipated_power: sp.Expr  # ≥ 0, W
    tensions: sp.Matrix  # rope / sling forces, N
    pads: sp.Matrix  # one-sided supports' vertical forces, N (empty without them)
    acting: list  # (name, p, F) of every support and machine-end rope, world m and N (empty without pads)
    support_forces: list  # (name, F) of every support: its force on the machine, N (issue 32's outputs)
    Q_static: sp.Matrix  # the statics forces at rest (q̇ = 0, t = 0); residual [Q_static − Cᵀλ; Φ(q, 0)]
    Phi_static: sp.Matrix  # Φ(q, 0)
    lambdas: list  # λ symbols of the statics unknowns [q; λ]
    drive_index: list  # coordinate index of each drive d1..d4

    @property
    def n(self) -> int:
        return len(self.sym.q)

    def sympy_constraint_terms(self) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
        """``C``, ``Φ̇``, ``d`` by SymPy's Jacobians (:func:`.constraints.sympy_constraint_terms`).

        The reference the generated ones are checked against; seconds to
        minutes for the paper's rigid crane, hours with flexible booms.
        """
        return sympy_constraint_terms(ConstraintEquations(self.Phi, self.Phi_t, self.minus_Phi_tt), self.sym)

    def __repr__(self) -> str:
        # the dataclass repr would print every expression tree: minutes for pytest's report of a
        # failed assert that has a Derivation among its arguments
        return f"Derivation({self.model.variant!r}, n={self.n}, constraints={self.Phi.shape[0]})"


def _load_rows(m: sp.Matrix, ncr: int, n: int) -> sp.Matrix:
    """The load's rows of a term derived over all of ``q`` (the crane's rows are zero)."""
    return m[ncr:, :] if m.shape[0] == n else m


def derive(model: Model) -> Derivation:
    """Derive every expression the generated code needs for ``model``."""
    coords = model.coordinates
    sym = Symbols(coords, [p.name for p in model.parameters])
    n, ncr = len(coords), len(model.crane_coordinates)
    index = {c: i for i, c in enumerate(coords)}

    # Inertia and gravity; the crane and the load couple only through the
    # ropes, so M is block-diagonal.
    crane = tuple(b for b in model.bodies if b.name in model.crane_bodies)
    load = tuple(b for b in model.bodies if b.name not in model.crane_bodies)
    ic = crane_inertial_terms(crane, tuple(model.crane_coordinates), tuple(model.crane_parameters))
    il = inertial_terms(load, sym)
    kin = {**ic.kinematics, **il.kinematics}
    M = sp.zeros(n, n)
    M[:ncr, :ncr] = ic.M
    M[ncr:, ncr:] = il.M[ncr:, ncr:] if il.M.shape[0] == n else il.M
    e = sp.Matrix.vstack(ic.e, _load_rows(il.e, ncr, n))
    Q_gravity = sp.Matrix.vstack(ic.Q_gravity, _load_rows(il.Q_gravity, ncr, n))
    assert M.shape == (n, n) and e.shape == (n, 1) and n - ncr == len(model.load_coordinates)

    # Force elements: supports, then ropes, added term by term.
    forces = AppliedForces(Q=Q_gravity.copy(), Q_static=Q_gravity.copy(), index=index)
    add_contribution(forces, support_forces(model, kin, sym))
    add_contribution(forces, rope_forces(model, kin, sym))
    if model.joint_springs:  # only where a model has them: the paper's generated code stays as it was
        add_contribution(forces, joint_spring_forces(model, sym))
    if model.wind is not None:  # drag on a load that declares wind (its own parameters)
        add_contribution(forces, wind_forces(model, kin, sym))
    bodies = tuple(model.bodies)
    forces.Q += wrench_forces(bodies, kin, forces.wrenches, index, n)
    forces.Q_static += wrench_forces(bodies, kin, forces.wrenches_static, index, n)

    # Constraints: cut joints (two in-plane components each), then drives.
    drive_index = [index[dr.coordinate] for dr in model.drives]
    refs = [drive_reference(sym, dr.name) for dr in model.drives]
    cons = constraint_equations(sym, cut_joint_residuals(model, sym), drive_index, refs)

    # Statics: Q_static(q) − Cᵀλ = 0 and Φ(q, t=0) = 0 (unknowns q and λ), assembled after lowering.
    Q_static, Phi_static, lambdas = statics_terms(sym, forces.Q_static, cons.Phi)

    Q = forces.Q
    return Derivation(
        model=model, sym=sym, M=M, e=e, Q=Q, f=Q - e, Phi=cons.Phi, Phi_t=cons.Phi_t,
        minus_Phi_tt=cons.minus_Phi_tt,
        drive_reference=sp.Matrix([list(r) for r in refs]),
        kinetic_energy=ic.kinetic_energy + il.kinetic_energy, load_kinetic_energy=il.kinetic_energy,
        potential_gravity=ic.potential_gravity + il.potential_gravity, potential_elastic=forces.potential,
        dissipated_power=forces.dissipation, tensions=sp.Matrix(forces.tensions),
        pads=sp.Matrix(forces.pads), acting=_acting(crane, kin, sym, forces.acting) if forces.pads else [],
        support_forces=[(name, F) for name, _p, F in forces.acting if name.startswith("support_")],
        Q_static=Q_static,
        Phi_static=Phi_static, lambdas=lambdas, drive_index=drive_index,
    )


def _acting(crane: tuple, kin: dict, sym: Symbols, acting: list) -> list:
    """The supports' and ropes' ``(name, p, F)`` and, first, the machine's weight at its centre of mass.

    ``c = Σ m_b c_b / Σ m_b`` (m, world) from each body's world pseudo-inertia
    (its last column holds ``m_b c_b`` and ``m_b``), ``F = (0, 0, −g Σ m_b)`` (N):
    the dead weight a tipping check calls stabilising (docs/stability.md).
    """
    first, mass = sp.zeros(3, 1), sp.Integer(0)
    for b in crane:
        if b.inertia is not None:
            Hw = world_pseudo_inertia(kin[b.name].T, b, sym)
            first += Hw[:3, 3]
            mass += Hw[3, 3]
    g = sym.by_name["gravity"]
    return [("machine_weight", first / mass, sp.Matrix([0, 0, -g * mass])), *acting]
