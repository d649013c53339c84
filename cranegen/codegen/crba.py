"""Mass matrix by the composite-rigid-body algorithm in body-local frames (docs/spec.md §5).

The frames, steps and spatial vectors are those of :mod:`.spatial`
(Featherstone's convention as pairs of 3-vectors), as in :mod:`.rnea`.  A spatial inertia in a
frame is ten numbers: the mass ``m`` (kg), the first moment ``h = m c``
about the frame's origin (kg·m) and the rotational inertia ``J`` about the
origin (kg·m², symmetric 3×3).  It maps a motion ``(ω, v)`` to the momentum

``n = J ω + h × v`` (N·m·s), ``F = m v + ω × h`` (N·s).

A body with central inertia ``I_c = diag(I)`` along its axes and centre of
mass ``c`` has, at its frame, ``h = m c`` and
``J = I_c + m (|c|² 1 − c cᵀ)``.  Carried from a child frame ``C`` to its
parent ``P`` at ``T_PC = [R | p]`` (first rotated, ``h' = R h``,
``J' = R J Rᵀ``, then moved to ``P``'s origin):

``h_P = h' + m p``, ``J_P,aa = J'_aa + Σ_(b≠a) p_b (h'_b + h_P,b)``,
``J_P,ab = J'_ab − p_a h_P,b − h'_a p_b`` (``a ≠ b``)

(``J_P = J' − S(p)S(h') − S(h')S(p) − m S(p)S(p)`` with ``S(x) y = x × y``).
An elementary joint is a rotation about a frame axis (one cosine and sine)
or a shift along one; the constant transforms ``B`` are signed permutations
and shifts by model numbers, so a step is cheap.

Backward over the bodies, children before parents, the composite inertia
``I_k`` of everything below a joint ``k`` is formed at the joint's frame;
its column ``F_k = I_k s_k`` is a force (N | N·m) that costs nothing, since
``s_k`` is a unit axis: ``(J e_a, e_a × h)`` for ``Ra``, ``(h × e_a, m e_a)``
for ``Ta``.  Carried up through the force steps of :mod:`.spatial` to
every joint ``j`` on the path to the root,

``M_jk = M_kj = s_jᵀ F_k`` (kg | kg·m | kg·m²)

(one component of ``F_k`` at ``j``'s frame).  Off the path, ``M_jk = 0``.
Nothing here forms a world transform; the world-frame composite
pseudo-inertias of :func:`.inertia.composite_mass_matrix` stay as the
reference the tests compare this with.

Every propagated value is held (:func:`.lower.hold`), as in :mod:`.rnea`:
SymPy would flatten a partial sum into each later one.
"""

from __future__ import annotations

import sympy as sp

from ..model.elements import Body, Joint
from .kinematics import Symbols
from .lower import hold
from .spatial import Step, add, axis, body_chain, cross, held, joint_share, mul, unit


class SpatialInertia:
    """``(m, h, J)`` of a set of bodies in one frame (module docstring): kg, kg·m, kg·m².

    ``J`` is stored as its upper triangle, ``J[(a, b)]`` for ``a ≤ b``.
    """

    def __init__(self, m: sp.Expr, h: tuple, J: dict):
        self.m, self.h, self.J = m, h, J

    def j(self, a: int, b: int) -> sp.Expr:
        return self.J[(a, b)] if a <= b else self.J[(b, a)]

    def held(self) -> "SpatialInertia":
        return SpatialInertia(hold(self.m), held(self.h), {k: hold(v) for k, v in self.J.items()})

    def __add__(self, other: "SpatialInertia") -> "SpatialInertia":
        return SpatialInertia(self.m + other.m, add(self.h, other.h), {k: v + other.J[k] for k, v in self.J.items()})

    def column(self, joint: Joint) -> tuple[tuple, tuple]:
        """``F = I s`` (moment about the origin, force) of the axis ``s`` of an elementary ``joint``."""
        a, rotational = axis(joint)
        e = unit(a, sp.Integer(1))
        if rotational:  # s = (e_a, 0): n = J e_a, F = e_a × h
            return tuple(self.j(r, a) for r in range(3)), cross(e, self.h)
        return cross(self.h, e), tuple(self.m * x for x in e)  # s = (0, e_a)

    def to_parent(self, step: Step) -> "SpatialInertia":
        """The same inertia in the parent frame of ``step`` (``T_PC = [R | p]``; module docstring)."""
        m, h, J = self.m, self.h, self.J
        if not step.identity:
            R = step.R
            h = mul(R, h)
            # R J Rᵀ: the rows of R J first (held, each is used three times), then the upper triangle
            RJ = [[hold(sp.Add(*[R[a, c] * self.j(c, b) for c in range(3) if R[a, c] != 0])) for b in range(3)]
                  for a in range(3)]
            J = {(a, b): sp.Add(*[RJ[a][c] * R[b, c] for c in range(3) if R[b, c] != 0])
                 for a in range(3) for b in range(a, 3)}
        p = step.p
        if all(x == 0 for x in p):
            return SpatialInertia(m, h, J)
        hp = held(tuple(h[a] + m * p[a] for a in range(3)))
        Jp = {}
        for a in range(3):
            for b in range(a, 3):
                if a == b:
                    extra = sp.Add(*[p[c] * (h[c] + hp[c]) for c in range(3) if c != a and p[c] != 0])
                else:
                    extra = -(p[a] * hp[b] + h[a] * p[b])
                Jp[(a, b)] = J[(a, b)] + extra
        return SpatialInertia(m, hp, Jp)


def body_inertia(body: Body, sym: Symbols) -> SpatialInertia:
    """``(m, m c, I_c + m (|c|² 1 − c cᵀ))`` of ``body`` at its frame (kg, kg·m, kg·m²)."""
    inertia = body.inertia
    m = sym.expr(inertia.mass)
    c = tuple(sym.expr(x) for x in inertia.com)
    I = [sym.expr(x) for x in inertia.principal]
    h = tuple(hold(m * x) for x in c)
    J = {}
    for a in range(3):
        for b in range(a, 3):
            if a == b:  # I_a + m (c_b² + c_c²) = I_a + Σ_(b≠a) h_b c_b
                J[(a, a)] = I[a] + sp.Add(*[h[k] * c[k] for k in range(3) if k != a])
            else:
                J[(a, b)] = -h[a] * c[b]
                if inertia.has_products:  # the central tensor's off-diagonal entry
                    J[(a, b)] += sym.expr(inertia.tensor_entry(a, b))
    return SpatialInertia(m, h, J)


def mass_matrix(bodies: tuple[Body, ...], sym: Symbols) -> sp.Matrix:
    """``M`` (n×n over ``sym.q``; kg | kg·m | kg·m²) of ``bodies`` by composite rigid bodies (module docstring).

    Parameters
    ----------
    bodies
        A set of whole subtrees of the model, parents first.
    sym
        Symbols of the coordinates (rows and columns of the result) and parameters.
    """
    index = {s.name: i for i, s in enumerate(sym.q)}
    by_name = {b.name: b for b in bodies}
    chains = {b.name: body_chain(b, sym) for b in bodies}
    composite: dict[str, SpatialInertia] = {}
    columns = []  # (body, position in its chain, joint, F_k at the joint's frame)
    for b in reversed(bodies):
        if b.inertia is not None:
            own = body_inertia(b, sym)
            composite[b.name] = (own + composite[b.name]).held() if b.name in composite else own.held()
        if b.name not in composite:
            continue  # nothing with mass below this body: its joints' rows and columns are zero
        I = composite[b.name]
        chain = chains[b.name]
        for pos in range(len(chain) - 1, -1, -1):
            step, j = chain[pos]
            if j is not None:
                columns.append((b, pos, j, I.column(j)))
            if pos > 0 or b.parent != "world":
                I = I.to_parent(step).held()
        if b.parent != "world":
            composite[b.parent] = (composite[b.parent] + I).held() if b.parent in composite else I

    M = sp.zeros(len(sym.q), len(sym.q))
    for b, pos, k, (n, F) in columns:
        ik = index[k.coordinate]
        body = b
        while True:
            chain = chains[body.name]
            for step, j in reversed(chain[:pos + 1]):
                if j is not None:
                    M[index[j.coordinate], ik] = M[ik, index[j.coordinate]] = joint_share(j, n, F)
                n, F = (held(x) for x in step.force(n, F))
            if body.parent == "world":
                break
            body = by_name[body.parent]
            pos = len(chains[body.name]) - 1
    return M
