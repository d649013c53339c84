"""The structured solve of the paper's block system for ``q̈``, ``λj``, ``λd`` (docs/spec.md §5).

``M q̈ + Cᵀλ = f``, ``C q̈ = d`` with ``M = diag(M_c, M_l)`` block-diagonal and
constraints on the crane only, solved numerically inside the generated code
using its structure:

* the drive rows of ``C`` are unit rows, so the driven accelerations are
  ``q̈_D = d_D`` and need no solve;
* the remaining crane coordinates ``F`` (base and the four passive joint
  angles) solve ``M_FF q̈_F + Cj_Fᵀ λj = f_F − M_FD q̈_D``,
  ``Cj_F q̈_F = d_j − Cj_D q̈_D`` by a Cholesky factorisation ``M_FF = L Lᵀ``
  (SPD, as a principal block of the SPD mass matrix) and the 4×4 SPD Schur
  complement ``S = Cj_F M_FF⁻¹ Cj_Fᵀ = YᵀY``, ``Y = L⁻¹ Cj_Fᵀ``;
* the drive multipliers follow from the drive rows:
  ``λd = f_D − M_D· q̈ − Cj_Dᵀ λj`` (N·m | N);
* the load block is independent: ``M_l q̈_l = f_l`` (Cholesky).

No symbolic inverse is ever formed.
"""

from __future__ import annotations

import casadi as ca

from .linalg import backward, cholesky, forward, spd_solve


def structured_accelerations(M: ca.SX, f: ca.SX, C: ca.SX, d: ca.SX, drive_index: list, ncut: int,
                             ncrane: int) -> tuple[ca.SX, ca.SX, ca.SX]:
    """``q̈`` (m/s² | rad/s²), ``λj`` (N), ``λd`` (N·m | N) of the block system.

    Parameters
    ----------
    M, f, C, d
        Mass matrix (n×n), force vector, constraint Jacobian (cut-joint rows,
        then one unit row per drive) and acceleration right-hand side.
    drive_index
        Coordinate index of each drive, in the order of the drive rows.
    ncut
        Number of cut-joint rows.
    ncrane
        Number of crane coordinates; the rest of ``q`` is the load's.
    """
    n = M.shape[0]
    iD = list(drive_index)
    iF = [i for i in range(ncrane) if i not in iD]
    iL = list(range(ncrane, n))
    qdd = [None] * n
    for k, i in enumerate(iD):
        qdd[i] = d[ncut + k]
    rF = [f[i] - sum((M[i, j] * qdd[j] for j in iD), ca.SX(0)) for i in iF]
    rJ = [d[r] - sum((C[r, j] * qdd[j] for j in iD), ca.SX(0)) for r in range(ncut)]
    LF = cholesky(M[iF, iF])
    Y = [forward(LF, [C[r, i] for i in iF]) for r in range(ncut)]  # columns of L⁻¹Cjᵀ
    z = forward(LF, rF)
    S = ca.SX(ncut, ncut)
    for a in range(ncut):
        for b in range(ncut):
            S[a, b] = sum((Y[a][k] * Y[b][k] for k in range(len(iF))), ca.SX(0))
    rhs_l = [sum((Y[a][k] * z[k] for k in range(len(iF))), ca.SX(0)) - rJ[a] for a in range(ncut)]
    lam_j = spd_solve(S, rhs_l)
    w = [z[k] - sum((Y[a][k] * lam_j[a] for a in range(ncut)), ca.SX(0)) for k in range(len(iF))]
    for i, v in zip(iF, backward(LF, w)):
        qdd[i] = v
    lam_d = []
    for k, i in enumerate(iD):
        s = f[i] - sum((M[i, j] * qdd[j] for j in range(ncrane)), ca.SX(0))
        s = s - sum((C[r, i] * lam_j[r] for r in range(ncut)), ca.SX(0))
        lam_d.append(s)
    for i, v in zip(iL, spd_solve(M[iL, iL], [f[i] for i in iL])):
        qdd[i] = v
    return ca.vertcat(*qdd), ca.vertcat(*lam_j), ca.vertcat(*lam_d)
