"""Stage 3b — register the named CasADi functions of one load variant.

Every function is registered with its name ``<variant>_<role>``, its named
inputs and outputs and the element order of each array, then emitted in this
fixed order by :mod:`cranegen.codegen.emit` ("register first, emit second").

The accelerations are a numeric, structured solve inside the generated code
(:mod:`cranegen.codegen.solve`); no symbolic inverse is ever formed.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

from .constraints import constraint_terms
from .derive import Derivation
from .lower import SympyToCasadi
from .solve import structured_accelerations
from .statics_residual import statics_residual

#: the recorded components of a force acting on the machine: its point (m) and the force (N), world axes
ACTING_COMPONENTS = ("x", "y", "z", "Fx", "Fy", "Fz")


def drive_span(names) -> str:
    """The model's drives as a docstring names them: ``d1..d4`` for a run of numbered names, else listed.

    >>> drive_span(("d1", "d2", "d3", "d4")), drive_span(("slew", "hoist")), drive_span(())
    ('d1..d4', 'slew, hoist', '(none)')
    """
    names = tuple(names)
    if not names:
        return "(none)"
    head = names[0].rstrip("0123456789")
    numbered = [n[len(head):] for n in names if n.startswith(head) and n[len(head):].isdigit()]
    if len(names) > 2 and len(numbered) == len(names) and \
            [int(k) for k in numbered] == list(range(int(numbered[0]), int(numbered[0]) + len(names))):
        return f"{names[0]}..{names[-1]}"
    return ", ".join(names)


@dataclass(frozen=True)
class Port:
    """A named input or output and the names of its elements, in order."""

    name: str
    elements: tuple[str, ...]
    unit: str = ""
    shape: tuple[int, int] | None = None  # matrices; vectors are (len, 1)

    @property
    def size(self) -> tuple[int, int]:
        return self.shape if self.shape else (len(self.elements), 1)


@dataclass(frozen=True)
class Registered:
    """A CasADi function with its documented ports."""

    role: str
    description: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    function: ca.Function


# -- registration ---------------------------------------------------------------

class FunctionSet:
    """Lower one :class:`~cranegen.codegen.derive.Derivation` and register its functions."""

    def __init__(self, D: Derivation):
        self.D = D
        model = D.model
        self.variant = model.variant
        n = D.n
        coords = model.coordinates
        self.coords = coords
        self.q = ca.SX.sym("q", n)
        self.qd = ca.SX.sym("qd", n)
        self.t = ca.SX.sym("t")
        self.p = ca.SX.sym("p", len(model.parameters))
        self.lam = ca.SX.sym("lam", len(D.lambdas))
        inputs = {}
        for i, s in enumerate(D.sym.q):
            inputs[s] = self.q[i]
        for i, s in enumerate(D.sym.qd):
            inputs[s] = self.qd[i]
        for i, s in enumerate(D.sym.p):
            inputs[s] = self.p[i]
        for i, s in enumerate(D.lambdas):
            inputs[s] = self.lam[i]
        inputs[D.sym.t] = self.t
        self.lower = SympyToCasadi(inputs)
        self.registered: list[Registered] = []

        # ports
        P = [p.name for p in model.parameters]
        self.port_q = Port("q", tuple(coords), "m | rad")
        self.port_qd = Port("qd", tuple(f"{c}_dot" for c in coords), "m/s | rad/s")
        self.port_t = Port("t", ("t",), "s")
        self.port_p = Port("p", tuple(P), "SI")
        ncut = sum(len(cj.components) for cj in model.cut_joints)
        self.cut_names = tuple(f"{cj.name}_{'xyz'[c]}" for cj in model.cut_joints for c in cj.components)
        self.drive_names = tuple(dr.name for dr in model.drives)
        self.ncut = ncut
        self.constraint_names = self.cut_names + self.drive_names

        self._lower_all()
        self._register_all()

    # -- lowering -------------------------------------------------------
    def _lower_all(self):
        D, L = self.D, self.lower
        self.M = L.matrix(D.M, "mass matrix")
        self.f = L.matrix(D.f, "force vector f")
        self.e = L.matrix(D.e, "Coriolis vector e")
        self.Q = L.matrix(D.Q, "applied forces Q")
        self.Phi = L.matrix(D.Phi, "constraints Phi")
        # C = ∂Φ/∂q, Φ̇ and d (its γ = −(∂(Cq̇)/∂q) q̇) by CasADi's AD of the lowered Φ (.constraints)
        self.C, self.Phi_dot, self.d = constraint_terms(
            self.Phi, L.matrix(D.Phi_t, "dPhi/dt"), L.matrix(D.minus_Phi_tt, "-d2Phi/dt2"), self.q, self.qd,
            *self._baumgarte())
        self.ref = L.matrix(D.drive_reference, "drive reference")
        self.Ek = L.scalar(D.kinetic_energy)
        self.Ek_load = L.scalar(D.load_kinetic_energy)
        self.Vg = L.scalar(D.potential_gravity)
        self.Vel = L.scalar(D.potential_elastic)
        self.Pdiss = L.scalar(D.dissipated_power)
        self.tension = L.matrix(D.tensions, "rope tensions")
        self.pad = L.matrix(D.pads, "pad forces") if D.pads.shape[0] else None
        # where each support and rope acts on the machine and with what force: x y z Fx Fy Fz each (issue 31)
        self.acting_names = [f"{name}_{c}" for name, _p, _F in D.acting for c in ACTING_COMPONENTS]
        self.acting = (L.matrix(sp.Matrix([v for _n, p, F in D.acting for v in (*p, *F)]), "acting forces")
                       if D.acting else None)
        # every support's force on the machine (issue 32: an FMU's outputs); a model with pads records them in
        # its acting group already, under the same names
        self.support_names = [f"{name}_F{c}" for name, _F in D.support_forces for c in "xyz"]
        self.support = (L.matrix(sp.Matrix([v for _n, F in D.support_forces for v in F]), "support forces")
                        if D.support_forces and self.acting is None else None)
        self.statics = statics_residual(L.matrix(D.Q_static, "statics forces"),
                                        L.matrix(D.Phi_static, "constraints Phi(q, 0)"), self.q, self.lam)

    def _accelerations(self):
        """``q̈``, ``λj``, ``λd`` by the structured solve of :mod:`cranegen.codegen.solve`."""
        return structured_accelerations(self.M, self.f, self.C, self.d, self.D.drive_index, self.ncut,
                                        len(self.D.model.crane_coordinates))

    def _state_derivative(self, qdd, lam_j, lam_d):
        """``ẋ = [q̇; q̈; P_constraint; P_dissipated]``, ``P_constraint = −λᵀ C q̇`` (W)."""
        lam = ca.vertcat(lam_j, lam_d)
        P_constraint = -ca.dot(lam, ca.mtimes(self.C, self.qd))
        return ca.vertcat(self.qd, qdd, P_constraint, self.Pdiss)

    def _baumgarte(self):
        """The symbols of the Baumgarte gains ``α``, ``β`` (1/s) in the parameter vector ``p``."""
        index = [prm.name for prm in self.D.model.parameters]
        return self.p[index.index("baumgarte_alpha")], self.p[index.index("baumgarte_beta")]

    def _driven_constraints(self, u):
        """``Φ``, ``Φ̇``, ``d`` with the drive rows taken from ``u = [r; ṙ; r̈]``.

        A drive row is ``Φ = q_i − r``, ``Φ̇ = q̇_i − ṙ`` and
        ``d = r̈ − 2αΦ̇ − β²Φ`` (its row of ``C`` is constant, so it has no
        ``∂(Cq̇)/∂q q̇`` term): the rows :func:`.constraints.constraint_terms`
        gives for the law, with the law's ``r(t)`` replaced.
        """
        nd, ncut = len(self.drive_names), self.ncut
        alpha, beta = self._baumgarte()
        Phi, Phi_dot, d = ca.SX(self.Phi), ca.SX(self.Phi_dot), ca.SX(self.d)
        for k, i in enumerate(self.D.drive_index):
            Phi[ncut + k] = self.q[i] - u[k]
            Phi_dot[ncut + k] = self.qd[i] - u[nd + k]
            d[ncut + k] = u[2 * nd + k] - 2 * alpha * Phi_dot[ncut + k] - beta**2 * Phi[ncut + k]
        return Phi, Phi_dot, d

    def _outputs(self, x, lam_j, lam_d, Phi, Phi_dot):
        """The recorded quantities ``y`` of a state, their names and units (one group after the other)."""
        n, qd = self.D.n, self.qd
        lam = ca.vertcat(lam_j, lam_d)
        P_constraint = -ca.dot(lam, ca.mtimes(self.C, qd))
        P_drive = -ca.dot(lam_d, ca.vertcat(*[qd[i] for i in self.D.drive_index]))
        scalars = [
            ("E_load", "J", self.Ek_load), ("E_kinetic", "J", self.Ek), ("V_gravity", "J", self.Vg),
            ("V_elastic", "J", self.Vel), ("E_mechanical", "J", self.Ek + self.Vg + self.Vel),
            ("P_drive", "W", P_drive), ("P_cut_joint", "W", P_constraint - P_drive),
            ("P_dissipated", "W", self.Pdiss),
            ("W_constraint", "J", x[2 * n]), ("W_dissipated", "J", x[2 * n + 1]),
        ]
        # OUTPUT_SLICES declares where each group lies.
        model = self.D.model
        drive_units = [dr.unit for dr in model.drives]
        force = {"m": "N", "rad": "N*m"}  # the multiplier of a length or angle row
        groups = (
            ("scalars", [s[0] for s in scalars], [s[1] for s in scalars], [s[2] for s in scalars]),
            ("lambda_j", [f"lambda_{c}" for c in self.cut_names], ["N"] * self.ncut, [lam_j]),
            ("lambda_d", [f"lambda_{c}" for c in self.drive_names], [force[u] for u in drive_units], [lam_d]),
            ("tensions", [f"tension_{r.name}" for r in model.ropes], ["N"] * len(model.ropes), [self.tension]),
            *((("pads", [f"pad_{s.name}" for s in model.supports if s.one_sided], ["N"] * self.pad.shape[0],
                 [self.pad]),) if self.pad is not None else ()),  # only with one-sided supports (issue 31)
            *((("acting", self.acting_names, ["m", "m", "m", "N", "N", "N"] * len(self.D.acting), [self.acting]),)
              if self.acting is not None else ()),
            ("Phi", [f"Phi_{c}" for c in self.constraint_names], ["m"] * self.ncut + drive_units, [Phi]),
            ("Phi_dot", [f"Phi_dot_{c}" for c in self.constraint_names],
             ["m/s"] * self.ncut + [f"{u}/s" for u in drive_units], [Phi_dot]),
            # last, so every column recorded before them keeps its place
            *((("supports", self.support_names, ["N"] * len(self.support_names), [self.support]),)
              if self.support is not None else ()),
        )
        names, units, parts = [], [], []
        self.output_slices = {}
        for group, gnames, gunits, gparts in groups:
            self.output_slices[group] = (len(names), len(names) + len(gnames))
            names += gnames
            units += gunits
            parts += gparts
        y = ca.vertcat(*parts)
        # a structural zero (a pad's F_x) would be left out of the compiled output vector, shifting every
        # later entry: the recorded vector is dense (the paper's already is, so its code is unchanged)
        return (y if y.is_dense() else ca.densify(y)), names, units

    # -- registration ---------------------------------------------------
    def _at_wind_time(self, expr):
        """``expr`` with the time ``t`` set to the parameter ``wind_time`` (s), for a function without a time input.

        The one applied force that depends on ``t`` is a gust piece's wind
        ``U₀ + U̇ (t − t₀)`` (:mod:`.wind`); a function without ``t`` (coriolis,
        the driven units) takes it at the piece's start ``t = t₀``, i.e. the
        wind ``wind_speed``, ``wind_direction`` — for a steady wind (rates 0)
        the wind at every time.  Without wind ``expr`` has no ``t``: unchanged.
        """
        if not ca.depends_on(expr, self.t):
            return expr
        names = [par.name for par in self.D.model.parameters]
        return ca.substitute(expr, self.t, self.p[names.index("wind_time")])

    def add(self, role, description, inputs, in_sx, outputs, out_sx):
        name = f"{self.variant}_{role}"
        fn = ca.Function(name, list(in_sx), list(out_sx), [p.name for p in inputs], [p.name for p in outputs],
                         {"cse": True})
        self.registered.append(Registered(role, description, tuple(inputs), tuple(outputs), fn))

    def _register_all(self):
        """Register every function, in the order the generated units list them."""
        self._register_blocks()
        # The integrated state carries the work of the constraint forces and
        # the dissipated energy, so the energy audit is as exact as RK4.
        x = ca.vertcat(self.q, self.qd, ca.SX.sym("W", 2))
        xnames = tuple(self.coords) + self.port_qd.elements + ("W_constraint", "W_dissipated")
        Px, Pxdot = Port("x", xnames, "state"), Port("x_dot", tuple(f"d/dt {s}" for s in xnames))
        names = self._register_run(x, Px, Pxdot)
        self._register_driven(x, Px, Pxdot, names)
        self._register_statics()

    def _matrix_port(self, name, unit, rows) -> Port:
        """A matrix port with a row per name of ``rows`` and a column per coordinate (elements row by row)."""
        cols = tuple(self.coords)
        return Port(name, tuple(f"{r}|{c}" for r in rows for c in cols), unit, (len(rows), len(cols)))

    def _register_blocks(self):
        """The blocks of the equations of motion: ``M``, the block form, ``e`` and ``Q``, ``Φ``, ``r``, ``q̈``."""
        q, qd, t, p = self.q, self.qd, self.t, self.p
        Pq, Pqd, Pt, Pp = self.port_q, self.port_qd, self.port_t, self.port_p
        coords = tuple(self.coords)
        Mport = self._matrix_port("M", "kg | kg*m | kg*m^2", coords)
        Cport = self._matrix_port("C", "-", self.constraint_names)
        fport = Port("f", coords, "N | N*m")
        dport = Port("d", self.constraint_names, "m/s^2 | rad/s^2")
        qddport = Port("qdd", tuple(f"{c}_ddot" for c in coords), "m/s^2 | rad/s^2")
        ljport = Port("lambda_j", self.cut_names, "N")
        ldport = Port("lambda_d", self.drive_names, "N*m | N")

        self.add("mass_matrix", "mass matrix M(q), M_jk = sum_i tr(T_i,j H_i T_i,k^T)",
                 [Pq, Pp], [q, p], [Mport], [self.M])
        self.add("dynamics", "the paper's block form: M qdd + C^T lambda = f, C qdd = d",
                 [Pq, Pqd, Pt, Pp], [q, qd, t, p], [Mport, fport, Cport, dport], [self.M, self.f, self.C, self.d])
        self.add("coriolis", "Coriolis, gyroscopic and centrifugal terms e and applied forces Q (f = Q - e)",
                 [Pq, Pqd, Pp], [q, qd, p], [Port("e", coords, "N | N*m"), Port("Q", coords, "N | N*m")],
                 [self.e, self._at_wind_time(self.Q)])
        self.add("constraints", "constraint residual Phi(q, t) and its rate Phi_dot",
                 [Pq, Pqd, Pt, Pp], [q, qd, t, p],
                 [Port("Phi", self.constraint_names, "m | rad"), Port("Phi_dot", self.constraint_names, "m/s | rad/s")],
                 [self.Phi, self.Phi_dot])
        self.add("drive_reference", f"reference r, r_dot, r_ddot of the drives {drive_span(self.drive_names)}",
                 [Pt, Pp], [t, p], [Port("r", self.drive_names), Port("r_dot", self.drive_names),
                                     Port("r_ddot", self.drive_names)],
                 [self.ref[:, 0], self.ref[:, 1], self.ref[:, 2]])
        self.qdd_lam = self._accelerations()
        self.add("accelerations", "structured solve of the block system for qdd, lambda_j, lambda_d",
                 [Pq, Pqd, Pt, Pp], [q, qd, t, p], [qddport, ljport, ldport], list(self.qdd_lam))

    def _register_run(self, x, Px, Pxdot):
        """What a run steps and records: ``rhs``, ``outputs``, ``energy``; returns the output names."""
        q, qd, t, p = self.q, self.qd, self.t, self.p
        qdd, lam_j, lam_d = self.qdd_lam
        rhs = self._state_derivative(qdd, lam_j, lam_d)
        self.add("rhs", "state derivative x_dot = [qd; qdd; P_constraint; P_dissipated]",
                 [Px, self.port_t, self.port_p], [x, t, p], [Pxdot], [rhs])
        y, names, units = self._outputs(x, lam_j, lam_d, self.Phi, self.Phi_dot)
        self.output_units = tuple(units)
        self.add("outputs", "recorded quantities (energies J, powers W, multipliers, tensions N, residuals, "
                 "support forces N)",
                 [Px, self.port_t, self.port_p], [x, t, p], [Port("y", tuple(names), "see OUTPUT_UNITS")], [y])
        self.add("energy", "kinetic energy of the whole system and of the load alone, J",
                 [self.port_q, self.port_qd, self.port_p], [q, qd, p],
                 [Port("E_kinetic", ("E_kinetic",), "J"), Port("E_load", ("E_load",), "J")],
                 [self.Ek, self.Ek_load])
        return names

    def _register_driven(self, x, Px, Pxdot, names):
        """``rhs`` and ``outputs`` with the drive reference as an input, and the mechanical energy.

        Any drive profile (an optimised one, an input shaper's) runs through
        them, and the adjoint unit differentiates them for the optimiser.
        """
        p, Pp = self.p, self.port_p
        nd = len(self.drive_names)
        u = ca.SX.sym("u", 3 * nd)
        Pu = Port("u", tuple(f"{k}_{dr}" for k in ("r", "r_dot", "r_ddot") for dr in self.drive_names),
                  "m | rad, per s, per s^2")
        Phi_u, Phi_dot_u, d_u = self._driven_constraints(u)
        qdd_u, lam_j_u, lam_d_u = structured_accelerations(self.M, self.f, self.C, d_u, self.D.drive_index,
                                                           self.ncut, len(self.D.model.crane_coordinates))
        self.add("rhs_driven", "x_dot of rhs with the drive reference u = [r; r_dot; r_ddot] as an input",
                 [Px, Pu, Pp], [x, u, p], [Pxdot],
                 [self._at_wind_time(self._state_derivative(qdd_u, lam_j_u, lam_d_u))])
        y_u, _, _ = self._outputs(x, lam_j_u, lam_d_u, Phi_u, Phi_dot_u)
        self.add("outputs_driven", "outputs with the drive reference u = [r; r_dot; r_ddot] as an input",
                 [Px, Pu, Pp], [x, u, p], [Port("y", tuple(names), "see OUTPUT_UNITS")], [self._at_wind_time(y_u)])
        self.add("mechanical_energy", "E_mechanical = E_kinetic + V_gravity + V_elastic and E_load (J) of a state",
                 [Px, Pp], [x, p], [Port("E_mechanical", ("E_mechanical",), "J"), Port("E_load", ("E_load",), "J")],
                 [self.Ek + self.Vg + self.Vel, self.Ek_load])

    def _register_statics(self):
        """The statics residual and its exact Jacobian by CasADi's algorithmic differentiation.

        (SymPy's own jacobian took ~40 s per variant.)
        """
        z = ca.vertcat(self.q, self.lam)
        znames = tuple(self.coords) + tuple(f"lambda_{c}" for c in self.constraint_names)
        R = self.statics
        self.add("statics", "statics residual [f(q,0) - C^T lambda; Phi(q,0)] and its Jacobian w.r.t. z = [q; lambda]",
                 [Port("z", znames), self.port_p], [z, self.p],
                 [Port("residual", znames), Port("jacobian", tuple(f"{a}|{b}" for a in znames for b in znames), "",
                                                  (len(znames), len(znames)))],
                 [R, ca.jacobian(R, z)])
