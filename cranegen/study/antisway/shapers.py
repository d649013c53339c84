"""Input shapers of the cycloid (ZV, ZVD, EI) on the load's pendulum mode at the phase start."""

from __future__ import annotations

import math

import numpy as np

from ...errors import UserError
from ..cycle import profiles as dp
from .phase import PhaseSetup


SHAPERS = ("zv", "zvd", "ei")
EI_TOLERANCE = 0.05  # the EI shaper's vibration tolerance V (residual amplitude at the design frequency)


# -- baselines: the law and the input shapers -----------------------------------------

def pendulum_mode(setup: PhaseSetup) -> dict:
    """The lightly damped mode the phase's drive excites most: ``ω_n`` (rad/s), ``ζ``, ``T_d`` (s).

    The driven dynamics ``ẋ = f(x, u)`` linearised at the start equilibrium by
    central differences, ``A = ∂f/∂x``, ``b = ∂f/∂r̈`` of the moving drive;
    among the two oscillatory modes of lowest frequency (the load's swing in
    two directions) the one with the largest ``|w_iᵀ b|`` (left eigenvectors,
    unit length).
    """
    module = setup.module
    rhs = module.compiled.function("rhs_driven")
    nd = len(setup.drive_names)
    u0 = np.concatenate([[setup.held[d] for d in setup.drive_names], np.zeros(2 * nd)])
    x0 = setup.x_start
    f = lambda x, u: np.asarray(rhs(x, u, setup.p)).ravel()
    nx = x0.size
    A = np.zeros((nx, nx))
    for i in range(nx):
        e = np.zeros(nx)
        e[i] = 1e-6 * max(1.0, abs(x0[i]))
        A[:, i] = (f(x0 + e, u0) - f(x0 - e, u0)) / (2 * e[i])
    du = np.zeros(3 * nd)
    du[2 * nd + setup.drive_names.index(setup.drive)] = 1e-3
    b = (f(x0, u0 + du) - f(x0, u0 - du)) / 2e-3
    lam, W = np.linalg.eig(A.T)  # left eigenvectors of A
    cand = [i for i in range(nx) if lam[i].imag > 1e-3 and -lam[i].real < 0.5 * abs(lam[i])]
    cand = sorted(cand, key=lambda i: lam[i].imag)[:2]
    if not cand:
        raise UserError(f"{module.VARIANT}: no lightly damped oscillation at the start of {setup.phase}")
    best = max(cand, key=lambda i: abs(W[:, i] @ b) / np.linalg.norm(W[:, i]))
    wn = abs(lam[best])
    zeta = -lam[best].real / wn
    wd = lam[best].imag
    return {"omega_n_rad_s": float(wn), "zeta": float(zeta), "period_s": float(2 * math.pi / wd),
            "candidates_period_s": [float(2 * math.pi / lam[i].imag) for i in cand]}


def shaper(kind: str, mode: dict, tolerance: float = EI_TOLERANCE) -> list[tuple[float, float]]:
    """ZV, ZVD or EI impulses ``(t_i, A_i)`` for a mode of damping ``ζ`` and damped period ``T_d``.

    ``K = exp(−ζπ/√(1 − ζ²))``; ZV: ``[1, K]/(1 + K)`` at ``0, T_d/2``;
    ZVD: ``[1, 2K, K²]/(1 + K)²`` at ``0, T_d/2, T_d``;
    EI (extra-insensitive, vibration tolerance ``V``, Singhose's closed form
    for an undamped mode): ``[(1 + V)/4, (1 − V)/2, (1 + V)/4]`` at
    ``0, T_d/2, T_d``.  Its residual amplitude at the design frequency is
    ``V`` (not 0): the design trades that for a wider band where it stays
    below ``V``.  The undamped form is used as it stands, because the modes
    here have ``ζ ≈ 3e-5``: damping changes the exact amplitudes by ``O(ζ)``.
    """
    z, Td = mode["zeta"], mode["period_s"]
    K = math.exp(-z * math.pi / math.sqrt(1 - z * z))
    if kind == "zv":
        return [(0.0, 1 / (1 + K)), (Td / 2, K / (1 + K))]
    if kind == "zvd":
        s = (1 + K) ** 2
        return [(0.0, 1 / s), (Td / 2, 2 * K / s), (Td, K * K / s)]
    if kind == "ei":
        V = tolerance
        return [(0.0, (1 + V) / 4), (Td / 2, (1 - V) / 2), (Td, (1 + V) / 4)]
    raise ValueError(kind)


def baselines(setup: PhaseSetup, mode: dict) -> dict[str, dp.Profile]:
    """The cycloidal law over the window, and that command through the ZV, ZVD and EI shapers."""
    out = {"cycloidal": dp.law_profile(setup.drive, "cycloidal", setup.t_start, setup.t_end, setup.start, setup.end)}
    for kind in SHAPERS:
        out[kind] = dp.Profile(setup.drive, "shaped", setup.t_start, setup.start, setup.end, law="cycloidal",
                               base_duration=setup.duration, impulses=shaper(kind, mode), label=kind)
    return out
