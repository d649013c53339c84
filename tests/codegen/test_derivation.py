"""The generated equations of motion against independent routes (docs/spec.md §5–6).

* ``M``, ``e``, ``Q`` and the kinetic energies against a forward kinematics
  written here in CasADi from ``describe()`` alone (``conftest.ReferenceModel``):
  ``M = ∂²E_k/∂q̇²``, ``e = Ṁq̇ − ∂E_k/∂q``, ``Q`` from gravity, supports and
  ropes as the spec states them;
* ``C``, ``Φ̇``, ``d`` and the statics Jacobian against finite differences of
  the generated residuals;
* the compiled functions against a direct SymPy evaluation (``lambdify``) of
  the derivation they were generated from, with perturbed parameters (``C``
  and ``d`` by SymPy's Jacobians, which the generated code takes by AD).

States are seeded: configurations around the initial guess, random velocities
and times over the whole work cycle.
"""

import numpy as np
import pytest
import sympy as sp
from sympy.functions.elementary.piecewise import ExprCondPair

from conftest import VARIANTS, generated, random_states, rel_err
from cranegen.codegen.derive import derive
from cranegen.model.file.reader import build_model

N_STATES = 24


@pytest.fixture(scope="module", params=VARIANTS)
def case(request, reference):
    v = request.param
    mod = generated(v)
    seed = 1000 + VARIANTS.index(v)
    return mod, reference(v), random_states(mod, N_STATES, seed)


def _full(x):
    return np.asarray(x.full() if hasattr(x, "full") else x, dtype=float)


# --- mass matrix ---------------------------------------------------------------

def test_mass_matrix_symmetric_positive_definite(case):
    mod, _, states = case
    for q, _, _ in states:
        M = mod.mass_matrix(q)
        assert M.shape == (len(mod.COORDINATES),) * 2
        assert np.max(np.abs(M - M.T)) <= 1e-14 * np.max(np.abs(M))
        np.linalg.cholesky(M)  # raises unless positive definite
        w = np.linalg.eigvalsh(M)
        assert w[0] > 1e-9 * w[-1], w[:3]


def test_mass_matrix_is_hessian_of_kinetic_energy(case):
    """M = ∂²E_k/∂q̇², E_k = ½ Σ tr(Ṫ H Ṫᵀ) by the independent kinematics."""
    mod, ref, states = case
    for q, _, _ in states:
        M = mod.mass_matrix(q)
        M_ref = _full(ref.mass_matrix(q))
        assert rel_err(M, M_ref) <= 1e-10
        # and entry by entry on the scale of the coordinates: |ΔM_jk| ≤ 1e-10 √(M_jj M_kk)
        s = np.sqrt(np.diag(M_ref))
        assert np.max(np.abs(M - M_ref) / np.outer(s, s)) <= 1e-10
        # dynamics() returns the same matrix
        assert np.array_equal(mod.dynamics(q, np.zeros_like(q), 0.0)[0], M)


def test_kinetic_energies_match_independent_route(case):
    mod, ref, states = case
    for q, qd, _ in states:
        E, E_load = mod.energy(q, qd)
        E_ref, E_load_ref = (float(x) for x in ref.kinetic_energy(q, qd))
        assert E == pytest.approx(E_ref, rel=1e-12)
        assert E_load == pytest.approx(E_load_ref, rel=1e-12)
        assert E == pytest.approx(0.5 * qd @ mod.mass_matrix(q) @ qd, rel=1e-12)


# --- Coriolis, applied forces ----------------------------------------------------

def test_coriolis_is_Mdot_qd_minus_dEk_dq(case):
    """e = Ṁq̇ − ∂E_k/∂q, with Ṁq̇ = ∂(M q̇)/∂q · q̇ from the independent route."""
    mod, ref, states = case
    ncr = len(mod.CRANE_COORDINATES)
    for q, qd, _ in states:
        e, _ = mod.coriolis(q, qd)
        e_ref = _full(ref.coriolis(q, qd)).ravel()
        assert rel_err(e, e_ref) <= 1e-9
        # the load block on its own scale (it is much smaller than the crane's)
        if mod.VARIANT == "lumped":
            assert np.all(e[ncr:] == 0.0), "a point mass has no Coriolis terms (docs/spec.md §5: e(l) = 0)"
        else:
            assert rel_err(e[ncr:], e_ref[ncr:]) <= 1e-9


def test_coriolis_is_quadratic_in_velocity(case):
    mod, _, states = case
    for q, qd, _ in states[:6]:
        e1, _ = mod.coriolis(q, qd)
        e3, _ = mod.coriolis(q, 3.0 * qd)
        assert rel_err(e3, 9.0 * e1) <= 1e-12
        assert np.all(mod.coriolis(q, np.zeros_like(qd))[0] == 0.0)


def test_applied_forces_match_independent_route(case):
    """Q: gravity, supports F = −Kδ − Cδ̇, tension-only Kelvin–Voigt ropes."""
    mod, ref, states = case
    taut = slack = 0
    for q, qd, _ in states:
        _, Q = mod.coriolis(q, qd)
        Q_ref = _full(ref.applied_forces(q, qd)).ravel()
        np.testing.assert_allclose(Q, Q_ref, rtol=1e-9, atol=1e-12 * np.max(np.abs(Q_ref)))
        y = mod.outputs(np.concatenate([q, qd, [0.0, 0.0]]), 0.0)
        tension = np.array([y[mod.OUTPUTS.index(f"tension_{r}")] for r in mod.ROPES])
        taut += int(np.any(tension > 0))
        slack += int(np.any(tension == 0))
    assert taut and slack, "the sample must cover taut and slack ropes"


def test_force_vector_is_Q_minus_e(case):
    mod, _, states = case
    for q, qd, t in states:
        _, f, _, _ = mod.dynamics(q, qd, t)
        e, Q = mod.coriolis(q, qd)
        assert rel_err(f, Q - e) <= 1e-14


# --- constraints ---------------------------------------------------------------

def _rowwise_close(A, B, rtol):
    """Each row of A equals that of B to rtol of the row's largest entry."""
    scale = np.max(np.abs(B), axis=1, keepdims=True)
    bad = np.abs(A - B) > rtol * np.maximum(scale, 1e-300)
    return not bad.any(), np.argwhere(bad)[:5]


def test_constraint_jacobian_equals_finite_differences(case):
    mod, _, states = case
    n = len(mod.COORDINATES)
    h = 1e-6
    for q, qd, t in states:
        _, _, C, _ = mod.dynamics(q, qd, t)
        C_fd = np.empty_like(C)
        for k in range(n):
            dq = np.zeros(n)
            dq[k] = h
            C_fd[:, k] = (mod.constraints(q + dq, qd, t)[0] - mod.constraints(q - dq, qd, t)[0]) / (2 * h)
        ok, where = _rowwise_close(C, C_fd, 1e-6)
        assert ok, f"C differs from finite differences of Phi at (row, col) {where.tolist()}"


def test_constraint_rate_and_acceleration_rhs_along_a_path(case):
    """Along q(τ) = q + q̇τ (q̈ = 0), t + τ: Φ̇ = dΦ/dτ and, with α = β = 0,
    d = C q̈ − Φ̈ = −d²Φ/dτ² (the definition of d, docs/spec.md §5)."""
    mod, _, states = case
    p = mod.parameters(baumgarte_alpha=0.0, baumgarte_beta=0.0)
    h = 1e-4
    for q, qd, t in states[:12]:
        phi = lambda tau: mod.constraints(q + qd * tau, qd, t + tau, p)[0]
        _, Phi_dot = mod.constraints(q, qd, t, p)
        _, _, _, d = mod.dynamics(q, qd, t, p)
        rate = (phi(h) - phi(-h)) / (2 * h)
        accel = (phi(h) - 2 * phi(0.0) + phi(-h)) / h**2
        scale = max(1.0, np.max(np.abs(d)))
        assert np.max(np.abs(Phi_dot - rate)) <= 1e-6 * max(1.0, np.max(np.abs(Phi_dot)))
        assert np.max(np.abs(-d - accel)) <= 1e-6 * scale, (d, -accel)


def test_baumgarte_terms(case):
    """d(α, β) = d(0, 0) − 2αΦ̇ − β²Φ."""
    mod, _, states = case
    for q, qd, t in states[:6]:
        p0 = mod.parameters(baumgarte_alpha=0.0, baumgarte_beta=0.0)
        p1 = mod.parameters(baumgarte_alpha=7.0, baumgarte_beta=11.0)
        Phi, Phi_dot = mod.constraints(q, qd, t)
        d0, d1 = mod.dynamics(q, qd, t, p0)[3], mod.dynamics(q, qd, t, p1)[3]
        want = d0 - 14.0 * Phi_dot - 121.0 * Phi
        assert np.max(np.abs(d1 - want)) <= 1e-12 * max(1.0, np.max(np.abs(want)))


# --- statics ---------------------------------------------------------------------

def _statics_points(mod, states, seed):
    rng = np.random.default_rng(seed)
    return [np.concatenate([q, rng.normal(0.0, 1e4, len(mod.CONSTRAINTS))]) for q, _, _ in states]


def test_statics_jacobian_equals_finite_differences(case):
    mod, _, states = case
    for z in _statics_points(mod, states, 7):
        R, J = mod.statics(z)
        assert J.shape == (z.size, z.size)
        J_fd = np.empty_like(J)
        for k in range(z.size):
            h = 1e-6 * max(1.0, abs(z[k]))
            dz = np.zeros(z.size)
            dz[k] = h
            J_fd[:, k] = (mod.statics(z + dz)[0] - mod.statics(z - dz)[0]) / (2 * h)
        ok, where = _rowwise_close(J, J_fd, 1e-6)
        assert ok, f"statics Jacobian differs from finite differences at (row, col) {where.tolist()}"


def test_statics_residual_is_static_balance(case):
    """docs/spec.md §6: residual = [f(q, 0) − Cᵀλ; Φ(q, t=0)] (ropes taut here, so the
    two-sided ropes of the statics equal the tension-only ones)."""
    mod, _, states = case
    n = len(mod.COORDINATES)
    checked = 0
    for z in _statics_points(mod, states, 8):
        q, lam = z[:n], z[n:]
        zero = np.zeros(n)
        y = mod.outputs(np.concatenate([q, zero, [0.0, 0.0]]), 0.0)
        if not all(y[mod.OUTPUTS.index(f"tension_{r}")] > 0 for r in mod.ROPES):
            continue
        _, f, C, _ = mod.dynamics(q, zero, 0.0)
        Phi, _ = mod.constraints(q, zero, 0.0)
        R, _ = mod.statics(z)
        want = f - C.T @ lam
        assert np.max(np.abs(R[:n] - want)) <= 1e-12 * np.max(np.abs(want))
        assert np.max(np.abs(R[n:] - Phi)) <= 1e-14
        checked += 1
    assert checked >= 3


# --- compiled code against a direct SymPy evaluation ------------------------------

def shared_subexpressions(exprs):
    """``(replacements, reduced)`` as :func:`sympy.cse` returns them, in linear time.

    Every compound node with two or more parents becomes one replacement
    symbol; nothing else is rewritten.  ``sympy.cse`` looks for more (it
    also splits sums and products) and costs 17 s on the box's ``M, f, C, d``;
    this costs 0.1 s and leaves lambdify's printer as the independent route
    it is meant to be.  Piecewise branches and conditions stay in place.
    """
    parents: dict = {}
    todo = []
    for e in exprs:
        for item in (list(e) if isinstance(e, sp.MatrixBase) else [e]):
            todo.append(item)
            while todo:
                node = todo.pop()
                for a in node.args:
                    if a.args:
                        parents[a] = parents.get(a, 0) + 1
                        if parents[a] == 1:
                            todo.append(a)
    names = sp.numbered_symbols("_shared")
    replacements, memo = [], {}

    def rebuild(root):
        stack = [(root, False)]
        while stack:  # children first, without recursion (the trees are deep)
            node, ready = stack.pop()
            if node in memo or not node.args:
                continue
            if not ready:
                stack.append((node, True))
                stack.extend((a, False) for a in node.args if a.args and a not in memo)
                continue
            args = [memo.get(a, a) for a in node.args]
            new = node.func(*args, evaluate=False) if isinstance(node, (sp.Add, sp.Mul, sp.Pow)) else node.func(*args)
            if parents.get(node, 0) >= 2 and isinstance(node, sp.Expr) and not isinstance(node, ExprCondPair):
                symbol = next(names)
                replacements.append((symbol, new))
                memo[node] = symbol
            else:
                memo[node] = new
        return memo.get(root, root)

    reduced = [sp.Matrix(e.shape[0], e.shape[1], [rebuild(x) for x in e]) if isinstance(e, sp.MatrixBase)
               else rebuild(e) for e in exprs]
    return replacements, reduced


@pytest.fixture(scope="module")
def lambdified():
    cache = {}

    def get(variant):
        if variant not in cache:
            D = derive(build_model(variant))
            S = D.sym
            C, _, d = D.sympy_constraint_terms()  # SymPy's Jacobians, where the generated code uses AD
            replacements, reduced = shared_subexpressions([D.M, D.f, C, d])
            # lambdify is given the reduced expressions: it walks what it is given as a tree
            # (searching for implemented functions), which on the full DAG takes half a minute
            cache[variant] = sp.lambdify([S.q, S.qd, S.t, S.p], reduced, modules="numpy",
                                         cse=lambda _exprs: (replacements, reduced))
        return cache[variant]

    return get


# a minutes-long cross-check under load: `make audit` (CI runs it too), so `make test` stays within 3 min
@pytest.mark.audit
@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_compiled_equals_sympy_evaluation(variant, lambdified):
    """(M, f, C, d) from the compiled C equal lambdify of the Derivation (``C`` and ``d`` by SymPy's
    own Jacobians, :meth:`Derivation.sympy_constraint_terms`, where the generated code uses AD), with
    every parameter perturbed by up to ±5 % (so a parameter mix-up shows) and
    the drive law varied."""
    mod = generated(variant)
    fn = lambdified(variant)
    rng = np.random.default_rng(2000 + VARIANTS.index(variant))
    p0 = mod.parameters()
    law = list(mod.PARAMETERS).index("drive_law")
    for q, qd, t in random_states(mod, 20, 3000 + VARIANTS.index(variant)):
        p = p0 * (1 + 0.05 * rng.uniform(-1, 1, p0.size))
        p[law] = rng.integers(0, 3)
        got = mod.dynamics(q, qd, t, p)
        want = fn(q, qd, t, p)
        for name, g, w in zip("MfCd", got, want):
            w = np.asarray(w, dtype=float).reshape(g.shape)
            assert rel_err(g, w) <= 1e-10, (name, t, rel_err(g, w))


def test_world_pseudo_inertia_equals_the_congruence():
    """``Ĥ = T H Tᵀ`` as the derivation builds it (by structure) equals the plain product, for every body."""
    from cranegen.codegen.energies import world_pseudo_inertia
    from cranegen.model.inertia import pseudo_inertia
    from cranegen.model.file.fields import _evaluate
    from cranegen.model.transforms import rotation, translation

    model = build_model("box")
    values = {p.name: p.default for p in model.parameters}

    class AtDefaults:  # the derivation's Symbols, but every expression at the parameter defaults
        @staticmethod
        def expr(v):
            return sp.Float(_evaluate(v, values), 17)

    T = translation(0.3, -1.2, 2.0) * rotation("z", 0.4) * rotation("y", -1.1) * rotation("x", 2.3)
    T = T.evalf(17)
    for body in model.bodies:
        if body.inertia is None:
            continue
        inert = body.inertia
        H = sp.Matrix(pseudo_inertia(AtDefaults.expr(inert.mass), [AtDefaults.expr(v) for v in inert.com],
                                     [AtDefaults.expr(v) for v in inert.principal]))
        plain = np.array((T * H * T.T).evalf(), dtype=float)
        built = np.array(world_pseudo_inertia(T, body, AtDefaults).evalf(), dtype=float)
        assert rel_err(built, plain) <= 1e-14, body.name
