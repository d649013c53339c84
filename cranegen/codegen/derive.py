"""Stage 2 — derive the equations of motion with SymPy (spec sections 5–6).

Joint coordinates with homogeneous transformation matrices.  For every body
``i`` with pseudo-inertia ``H_i`` and transform ``T_i(q)``:

* kinetic energy ``E_k = ½ Σ_i tr(Ṫ_i H_i Ṫ_iᵀ)``;
* mass matrix ``M_jk = Σ_i tr(T_i,j H_i T_i,kᵀ)``, ``T_i,j = ∂T_i/∂q_j``;
* Coriolis, gyroscopic and centrifugal terms ``e_j = Σ_i tr(T_i,j H_i Ä_iᵀ)``,
  where ``Ä_i`` is ``T̈_i`` at ``q̈ = 0``.  This is Lagrange's
  ``d/dt ∂E/∂q̇_j − ∂E/∂q_j`` minus ``(M q̈)_j`` (the ``tr(∂Ṫ/∂q_j H Ṫᵀ)``
  terms cancel), equal to ``Ṁq̇ − ∂E_k/∂q``; the tests check that identity
  by an independent route.

Derivatives of transforms follow from the joint generators ``Ω``
(``∂D(q)/∂q = D(q) Ω``), so ``T_i,j``, ``Ṫ_i`` and ``Ä_i`` are built along the
tree in one pass without symbolic differentiation:

``T = T_p A``, ``T_,j = T_p,j A``, ``T_,q = T Ω``, ``Ṫ = Ṫ_p A + T Ω q̇``,
``Ä = Ä_p A + 2 Ṫ_p A Ω q̇ + T Ω² q̇²``.

Nothing is expanded or simplified: the expression trees stay shared and the
lowering stage turns shared sub-trees into shared CasADi nodes.

The result, :class:`Derivation`, is plain SymPy matrices in the paper's block
form ``M q̈ + Cᵀλ = f``, ``C q̈ = d``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

from ..spec.model import Body, Model, crane_parameters

# ---------------------------------------------------------------------------
# Elementary transforms and joint generators
# ---------------------------------------------------------------------------

_ZERO4 = sp.zeros(4, 4)


def _exact(x) -> sp.Expr:
    """A model number as an exact SymPy number (decimal strings are exact)."""
    if isinstance(x, (int, float)):
        return sp.Rational(repr(float(x))) if not float(x).is_integer() else sp.Integer(int(x))
    return x


def _rotation(axis: str, angle) -> sp.Matrix:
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


def _translation(x, y, z) -> sp.Matrix:
    T = sp.eye(4)
    T[0, 3], T[1, 3], T[2, 3] = x, y, z
    return T


def constant_transform(ops: tuple[tuple, ...]) -> sp.Matrix:
    """``B`` as the product of its elementary operations, exactly.

    ``("Tr", x, y, z)`` is a translation (m), ``("Rx"|"Ry"|"Rz", deg)`` a
    rotation in degrees (``sp.rad`` keeps multiples of 90° exact).
    """
    B = sp.eye(4)
    for op in ops:
        if op[0] == "Tr":
            B = B * _translation(*(_exact(v) for v in op[1:]))
        else:
            B = B * _rotation(op[0][1].lower(), sp.rad(_exact(op[1])))
    return B


def joint_transform(kind: str, q: sp.Symbol) -> sp.Matrix:
    """``D(q)`` of an elementary joint: ``Rx Ry Rz`` rotate, ``Tx Ty Tz`` slide."""
    axis = kind[1].lower()
    if kind[0] == "R":
        return _rotation(axis, q)
    v = {"x": (q, 0, 0), "y": (0, q, 0), "z": (0, 0, q)}[axis]
    return _translation(*v)


def joint_generator(kind: str) -> sp.Matrix:
    """``Ω`` with ``∂D/∂q = D Ω`` (= ``Ω D`` for elementary joints)."""
    G = sp.zeros(4, 4)
    a = "xyz".index(kind[1].lower())
    if kind[0] == "T":
        G[a, 3] = 1
    else:
        i, j = [(1, 2), (2, 0), (0, 1)][a]  # rotation about a: e_i -> e_j
        G[j, i], G[i, j] = 1, -1
    return G


# ---------------------------------------------------------------------------
# Kinematics along the tree
# ---------------------------------------------------------------------------

@dataclass
class FrameKinematics:
    """``T``, its partial derivatives ``dT[q]``, ``Ṫ`` and ``Ä`` (``T̈`` at ``q̈=0``)."""

    T: sp.Matrix
    dT: dict  # coordinate name -> ∂T/∂q (insertion order = tree order)
    Td: sp.Matrix
    Tqv: sp.Matrix


class Symbols:
    """The symbols of one model: coordinates, velocities, time, parameters."""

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
        return _exact(value)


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
    """Kinematics of every body frame, parents first."""
    qs = {s.name: s for s in sym.q}
    qds = dict(zip([s.name for s in sym.q], sym.qd))
    world = FrameKinematics(sp.eye(4), {}, _ZERO4, _ZERO4)
    out: dict[str, FrameKinematics] = {}
    for b in bodies:
        fk = world if b.parent == "world" else out[b.parent]
        fk = _mul_const(fk, constant_transform(b.constant))
        for j in b.joints:
            fk = _mul_joint(fk, j.kind, qs[j.coordinate], qds[j.coordinate])
        out[b.name] = fk
    return out


def relative_transform(bodies: tuple[Body, ...], frame: str, body: str, sym: Symbols) -> sp.Matrix:
    """``T_frame⁻¹ T_body`` for a ``body`` below ``frame`` in the tree."""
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
        T = T * constant_transform(b.constant)
        for j in b.joints:
            T = T * joint_transform(j.kind, qs[j.coordinate])
    return T


def pseudo_inertia(body: Body, sym: Symbols) -> sp.Matrix:
    """``H = ∫ r̃ r̃ᵀ dm`` from mass, centre of mass and central moments.

    ``H₃ = ½ tr(I_c)·1 − I_c + m c cᵀ``, ``H[:3, 3] = m c``, ``H[3, 3] = m``
    (kg·m², kg·m, kg), with ``I_c`` diagonal in the body axes.
    """
    inertia = body.inertia
    m = sym.expr(inertia.mass)
    c = [sym.expr(v) for v in inertia.com]
    Ic = [sym.expr(v) for v in inertia.principal]
    half = (Ic[0] + Ic[1] + Ic[2]) / 2
    H = sp.zeros(4, 4)
    for a in range(3):
        for b in range(3):
            H[a, b] = m * c[a] * c[b] + ((half - Ic[a]) if a == b else 0)
        H[a, 3] = H[3, a] = m * c[a]
    H[3, 3] = m
    return H


def _trace_product(A: sp.Matrix, H: sp.Matrix, B: sp.Matrix) -> sp.Expr:
    """``tr(A H Bᵀ)`` for transform derivatives (last rows zero)."""
    AH = A[:3, :] * H
    return sp.Add(*[AH[a, c] * B[a, c] for a in range(3) for c in range(4)])


def _point(fk: FrameKinematics, r: list) -> tuple[sp.Matrix, dict]:
    """Position ``p = T r̃`` and its Jacobian columns ``∂p/∂q_j = T_,j r̃``."""
    rt = sp.Matrix([*r, 1])
    return (fk.T * rt)[:3, 0], {k: (v * rt)[:3, 0] for k, v in fk.dT.items()}


def _velocity(jac: dict, qd_by_name: dict) -> sp.Matrix:
    v = sp.zeros(3, 1)
    for k, col in jac.items():
        v += col * qd_by_name[k]
    return v


# ---------------------------------------------------------------------------
# The derivation
# ---------------------------------------------------------------------------

@dataclass
class Derivation:
    """All symbolic results for one load variant (SI units).

    ``M q̈ + Cᵀλ = f`` with ``f = Q − e``; ``C q̈ = d``.
    """

    model: Model
    sym: Symbols
    M: sp.Matrix  # n×n mass matrix, kg / kg·m / kg·m²
    e: sp.Matrix  # Coriolis, gyroscopic, centrifugal terms
    Q: sp.Matrix  # generalized applied forces (gravity, supports, ropes)
    f: sp.Matrix  # Q − e
    Phi: sp.Matrix  # constraints: 4 cut-joint rows, then 4 drive rows
    C: sp.Matrix  # ∂Φ/∂q
    d: sp.Matrix  # acceleration right-hand side with Baumgarte terms
    Phi_dot: sp.Matrix  # Φ̇ = C q̇ + ∂Φ/∂t
    drive_reference: sp.Matrix  # 4×3: r, ṙ, r̈ per drive
    kinetic_energy: sp.Expr
    load_kinetic_energy: sp.Expr
    potential_gravity: sp.Expr
    potential_elastic: sp.Expr
    dissipated_power: sp.Expr  # ≥ 0, W
    tensions: sp.Matrix  # rope / sling forces, N
    statics_residual: sp.Matrix  # [Q_static − Cᵀλ; Φ(t=0)], unknowns [q; λ]
    lambdas: list  # λ symbols of the statics unknowns
    drive_index: list  # coordinate index of each drive d1..d4

    @property
    def n(self) -> int:
        return len(self.sym.q)


@functools.lru_cache(maxsize=None)
def _crane_dynamics(bodies: tuple[Body, ...], coordinates: tuple[str, ...], parameters: tuple[str, ...]):
    """Mass matrix, Coriolis and gravity terms of the crane bodies — derived once
    and shared by every load variant (the cache key is the crane's data)."""
    sym = Symbols(list(coordinates), list(parameters))
    return _inertial_terms(bodies, sym)


def _inertial_terms(bodies, sym: Symbols):
    kin = body_kinematics(bodies, sym)
    names = [s.name for s in sym.q]
    index = {n: i for i, n in enumerate(names)}
    n = len(names)
    M = sp.zeros(n, n)
    e = sp.zeros(n, 1)
    Qg = sp.zeros(n, 1)
    Ek = sp.Integer(0)
    Vg = sp.Integer(0)
    g = sp.Symbol("gravity", real=True)
    for b in bodies:
        if b.inertia is None:
            continue
        fk = kin[b.name]
        H = pseudo_inertia(b, sym)
        cols = list(fk.dT.items())
        for a, (ka, A) in enumerate(cols):
            ia = index[ka]
            AH = A[:3, :] * H
            e[ia] += sp.Add(*[AH[r, c] * fk.Tqv[r, c] for r in range(3) for c in range(4)])
            # gravity: Q_g,j = −g · e_zᵀ T_,j H e_4 (the z row of T_,j m c̃)
            Qg[ia] += -g * AH[2, 3]
            for kb, B in cols[a:]:
                ib = index[kb]
                val = sp.Add(*[AH[r, c] * B[r, c] for r in range(3) for c in range(4)])
                M[ia, ib] += val
                if ia != ib:
                    M[ib, ia] += val
        Ek += _trace_product(fk.Td, H, fk.Td) / 2
        Vg += g * (fk.T[2, :] * H[:, 3])[0, 0]
    return kin, M, e, Qg, Ek, Vg


def _drive_law(tau, law):
    """Normalised profile ``s(τ)``, ``s'(τ)``, ``s''(τ)`` for τ in [0, 1].

    law 0 cycloidal ``s = τ − sin(2πτ)/(2π)`` (zero velocity and acceleration
    at both ends); 1 harmonic ``s = (1 − cos πτ)/2``; 2 quintic
    ``s = 10τ³ − 15τ⁴ + 6τ⁵``.
    """
    pi2 = 2 * sp.pi
    cyc = (tau - sp.sin(pi2 * tau) / pi2, 1 - sp.cos(pi2 * tau), pi2 * sp.sin(pi2 * tau))
    har = ((1 - sp.cos(sp.pi * tau)) / 2, sp.pi / 2 * sp.sin(sp.pi * tau), sp.pi**2 / 2 * sp.cos(sp.pi * tau))
    pol = (10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4,
           60 * tau - 180 * tau**2 + 120 * tau**3)
    return [sp.Piecewise((c, law < sp.Rational(1, 2)), (h, law < sp.Rational(3, 2)), (p, True))
            for c, h, p in zip(cyc, har, pol)]


def drive_reference(sym: Symbols, name: str):
    """Reference ``r(t)``, ``ṙ``, ``r̈`` of drive ``name``: it holds ``start``
    before ``t_start``, ``end`` after ``t_end`` and follows the profile law
    in between (units of the coordinate, per s, per s²)."""
    P = sym.by_name
    t = sym.t
    r0, r1, t0, t1 = P[f"{name}_start"], P[f"{name}_end"], P[f"{name}_t_start"], P[f"{name}_t_end"]
    T = t1 - t0
    tau = (t - t0) / T
    s, sd, sdd = _drive_law(tau, P["drive_law"])
    inside = sp.And(t >= t0, t <= t1)
    r = r0 + (r1 - r0) * sp.Piecewise((0, t < t0), (1, t > t1), (s, True))
    rd = sp.Piecewise(((r1 - r0) * sd / T, inside), (0, True))
    rdd = sp.Piecewise(((r1 - r0) * sdd / T**2, inside), (0, True))
    return r, rd, rdd


def derive(model: Model) -> Derivation:
    """Derive every expression the generated code needs for ``model``."""
    coords = model.coordinates
    params = [p.name for p in model.parameters]
    sym = Symbols(coords, params)
    n = len(coords)
    index = {c: i for i, c in enumerate(coords)}
    qd_by_name = dict(zip(coords, sym.qd))
    P = sym.by_name

    crane = tuple(b for b in model.bodies if b.name in model.crane_bodies)
    load = tuple(b for b in model.bodies if b.name not in model.crane_bodies)
    ncr = len(model.crane_coordinates)
    crane_params = tuple(p.name for p in crane_parameters())
    kin_c, Mc, ec, Qgc, Ekc, Vgc = _crane_dynamics(crane, tuple(model.crane_coordinates), crane_params)
    kin_l, Ml, el, Qgl, Ekl, Vgl = _inertial_terms(load, sym)
    kin = {**kin_c, **kin_l}

    # The crane and the load couple only through the ropes: block-diagonal M.
    nl = n - ncr
    M = sp.zeros(n, n)
    M[:ncr, :ncr] = Mc
    M[ncr:, ncr:] = Ml[ncr:, ncr:] if Ml.shape[0] == n else Ml
    e = sp.Matrix.vstack(ec, el[ncr:, :] if el.shape[0] == n else el)
    Q = sp.Matrix.vstack(Qgc, Qgl[ncr:, :] if Qgl.shape[0] == n else Qgl)
    assert M.shape == (n, n) and e.shape == (n, 1) and nl == len(model.load_coordinates)

    Qstat = Q.copy()  # gravity; supports and two-sided ropes added below
    Vel = sp.Integer(0)
    Pdiss = sp.Integer(0)

    # Supports: F = −K δ − C δ̇ along the inertial axes, δ = p(q) − p(0).
    for s in model.supports:
        p, jac = _point(kin[s.body], [_exact(v) for v in s.position])
        delta = p - sp.Matrix([_exact(v) for v in s.position])
        vel = _velocity(jac, qd_by_name)
        K = [P[k] for k in s.stiffness]
        Cd = [P[c] for c in s.damping]
        F = sp.Matrix([-K[a] * delta[a] - Cd[a] * vel[a] for a in range(3)])
        Fs = sp.Matrix([-K[a] * delta[a] for a in range(3)])
        for k, col in jac.items():
            Q[index[k]] += (col.T * F)[0, 0]
            Qstat[index[k]] += (col.T * Fs)[0, 0]
        Vel += sp.Add(*[K[a] * delta[a] ** 2 for a in range(3)]) / 2
        Pdiss += sp.Add(*[Cd[a] * vel[a] ** 2 for a in range(3)])

    # Ropes: tension-only Kelvin–Voigt, Q = −N ∂ℓ/∂q.
    tensions = []
    for rope in model.ropes:
        pa_, pb_ = model.point(rope.point_a), model.point(rope.point_b)
        pa, ja = _point(kin[pa_.body], [sym.expr(v) for v in pa_.position])
        pb, jb = _point(kin[pb_.body], [sym.expr(v) for v in pb_.position])
        dvec = pa - pb
        length = sp.sqrt((dvec.T * dvec)[0, 0])
        grad = {}
        for k, col in ja.items():
            grad[k] = grad[k] + col if k in grad else col
        for k, col in jb.items():
            grad[k] = grad[k] - col if k in grad else -col
        grad = {k: (dvec.T * v)[0, 0] / length for k, v in grad.items()}  # ∂ℓ/∂q_k
        ldot = sp.Add(*[g * qd_by_name[k] for k, g in grad.items()])
        l0 = sym.expr(rope.length)
        k_ax = P[rope.axial_stiffness] / l0
        stretch = length - l0
        n_lin = k_ax * stretch + P[rope.damping] * ldot
        N = sp.Piecewise((n_lin, sp.And(stretch > 0, n_lin > 0)), (0, True))
        elastic = sp.Piecewise((k_ax * stretch, stretch > 0), (0, True))
        for k, g in grad.items():
            Q[index[k]] += -N * g
            Qstat[index[k]] += -(k_ax * stretch) * g  # two-sided while solving statics
        Vel += sp.Piecewise((k_ax * stretch**2 / 2, stretch > 0), (0, True))
        # power into the rope minus the rate of its stored energy: c ℓ̇² while
        # it pulls, −k(ℓ−ℓ0)ℓ̇ (> 0) while the damper would push
        Pdiss += (N - elastic) * ldot
        tensions.append(N)

    # Constraints: cut joints (two in-plane components each), then drives.
    phi_rows = []
    for cj in model.cut_joints:
        a, b = model.point(cj.point_a), model.point(cj.point_b)
        Ta = relative_transform(model.bodies, cj.frame, a.body, sym)
        Tb = relative_transform(model.bodies, cj.frame, b.body, sym)
        ra = Ta * sp.Matrix([*(sym.expr(v) for v in a.position), 1])
        rb = Tb * sp.Matrix([*(sym.expr(v) for v in b.position), 1])
        phi_rows += [ra[c] - rb[c] for c in cj.components]
    ncut = len(phi_rows)
    drive_index = [index[dr.coordinate] for dr in model.drives]
    refs = [drive_reference(sym, dr.name) for dr in model.drives]
    phi_rows += [sym.q[i] - r[0] for i, r in zip(drive_index, refs)]
    Phi = sp.Matrix(phi_rows)
    C = Phi.jacobian(sym.q)
    qd = sp.Matrix(sym.qd)
    Cqd = C * qd
    Phi_t = sp.Matrix([0] * ncut + [-r[1] for r in refs])
    Phi_dot = Cqd + Phi_t
    # d = −(∂(Cq̇)/∂q) q̇ − ∂²Φ/∂t² − 2αΦ̇ − β²Φ (cut joints: Φ_t = 0)
    gamma = -(Cqd.jacobian(sym.q) * qd)
    alpha, beta = P["baumgarte_alpha"], P["baumgarte_beta"]
    d = sp.Matrix([gamma[i] + (refs[i - ncut][2] if i >= ncut else 0) for i in range(len(phi_rows))])
    d = d - 2 * alpha * Phi_dot - beta**2 * Phi

    # Statics: f(q, 0) − Cᵀλ = 0 and Φ(q, t=0) = 0 (unknowns q and λ).
    lambdas = [sp.Symbol(f"lambda_{i + 1}", real=True) for i in range(len(phi_rows))]
    lam = sp.Matrix(lambdas)
    at_rest = {**{v: 0 for v in sym.qd}, sym.t: 0}
    Phi0 = Phi.subs(sym.t, 0)
    statics = sp.Matrix.vstack(Qstat - C.T * lam, Phi0).xreplace(at_rest)

    return Derivation(
        model=model, sym=sym, M=M, e=e, Q=Q, f=Q - e, Phi=Phi, C=C, d=d, Phi_dot=Phi_dot,
        drive_reference=sp.Matrix([list(r) for r in refs]),
        kinetic_energy=Ekc + Ekl, load_kinetic_energy=Ekl,
        potential_gravity=Vgc + Vgl, potential_elastic=Vel, dissipated_power=Pdiss,
        tensions=sp.Matrix(tensions), statics_residual=statics, lambdas=lambdas,
        drive_index=drive_index,
    )
