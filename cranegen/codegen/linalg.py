"""Dense numeric linear algebra written out in CasADi ``SX``.

The factorisations are unrolled into the expression graph, so the generated
C solves with plain arithmetic: no dense inverse, no LAPACK call, no
pivoting (the matrices are symmetric positive definite by construction).
Vectors are Python lists of ``SX`` scalars; ``L`` is a list of rows.
"""

from __future__ import annotations

import casadi as ca


def cholesky(A: ca.SX) -> list[list]:
    """Lower-triangular ``L`` with ``A = L Lᵀ`` (A symmetric positive definite).

    ``L_jj = √(A_jj − Σ_k<j L_jk²)``, ``L_ij = (A_ij − Σ_k<j L_ik L_jk)/L_jj``.
    Only the lower triangle of ``A`` is read.
    """
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        L[j][j] = ca.sqrt(s)
        inv = 1 / L[j][j]
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s = s - L[i][k] * L[j][k]
            L[i][j] = s * inv
    return L


def forward(L: list[list], b: list) -> list:
    """Solve ``L y = b`` (lower triangular) by forward substitution."""
    y = []
    for i in range(len(b)):
        s = b[i]
        for k in range(i):
            s = s - L[i][k] * y[k]
        y.append(s / L[i][i])
    return y


def backward(L: list[list], y: list) -> list:
    """Solve ``Lᵀ x = y`` by back substitution."""
    n = len(y)
    x = [None] * n
    for i in reversed(range(n)):
        s = y[i]
        for k in range(i + 1, n):
            s = s - L[k][i] * x[k]
        x[i] = s / L[i][i]
    return x


def spd_solve(A: ca.SX, b: list) -> list:
    """Solve ``A x = b`` for symmetric positive definite ``A`` (Cholesky)."""
    L = cholesky(A)
    return backward(L, forward(L, b))
