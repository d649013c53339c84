"""RK4's step error across a pad's touch-down: first order, scaled by where the event falls in its step.

A one-sided pad's force (docs/stability.md) is

``N = max(0, K c + C ċ)`` while ``c > 0``, else 0 (N),

so at touch-down (``c`` crosses 0 with ``ċ > 0``) it jumps from 0 to
``J = C ċ`` (N): the damper acts from the first instant of contact.  Lift-off
is only a kink (``N`` reaches 0 continuously when ``K c + C ċ = 0``).  A jump
of the right-hand side inside one RK4 step, at the fraction ``θ ∈ [0, 1)`` of
the step, integrates ``J`` over ``(1 − θ) h`` exactly but RK4 weighs it by the
stages that lie after the event (weights 1/6, 2/6, 2/6, 1/6 at 0, ½, ½, 1):
5/6 if ``θ < ½``, 1/6 if ``θ ≥ ½``.  The impulse of that one step is off by

``δp = J h g(θ)``,  ``g(θ) = θ − 1/6`` (``θ < ½``), ``θ − 5/6`` (``θ ≥ ½``)   (N·s),

and a velocity error ``δp / m`` then travels with the motion: after the event
every error of the run is ``e(h) = A h g(θ_h)`` to first order (the smooth
parts are fourth order, the lift-off's kink second), ``A`` the same for all
steps.  ``θ_h = frac(t_e / h)`` depends on the step erratically, so the error
does not halve with the step, but ``e(h) / (h g(θ_h))`` is constant: the
convergence table (:func:`convergence_table`) shows both.
"""

from __future__ import annotations

import numpy as np


def rk4_jump_weight(theta) -> np.ndarray:
    """``g(θ)`` (−): RK4's impulse error of a unit jump at the fraction ``θ`` of its step, per ``J h`` (module docstring)."""
    theta = np.asarray(theta, dtype=float)
    return np.where(theta < 0.5, theta - 1 / 6, theta - 5 / 6)


def touch_down_time(t: np.ndarray, z: np.ndarray, after: float) -> float:
    """The first time after ``after`` (s) at which a pad point's height ``z`` (m, rest 0) goes below 0.

    A cubic through the four samples around the sign change (a 1 ms record puts
    the time to ~1e-9 s; the phase within a 1e-5 s step needs ~1e-7 s).
    """
    c = -np.asarray(z)
    k = int(np.flatnonzero((t[1:] > after) & (c[:-1] <= 0) & (c[1:] > 0))[0])
    s = slice(max(k - 1, 0), k + 3)
    poly = np.polyfit(t[s] - t[k], c[s], 3)
    roots = [r.real + t[k] for r in np.roots(poly) if abs(r.imag) < 1e-12 and 0 <= r.real <= t[k + 1] - t[k]]
    return float(roots[0])


def convergence_table(runs: dict, reference, column: str, t_obs: float, t_event: float) -> list[dict]:
    """Per step ``h``: the error of ``column`` at ``t_obs`` against ``reference`` and its first-order prediction.

    ``e(h) = y_h(t_obs) − y_ref(t_obs)``; the prediction is
    ``A (h g(θ_h) − h_r g(θ_r))`` (the reference's own event error subtracted),
    ``A`` fitted by least squares over the rows, ``θ = frac(t_event / h)``.
    Rows: ``step_s``, ``theta``, ``g``, ``error``, ``predicted``, ``normalised``
    (``e / (h g(θ_h) − h_r g(θ_r))``, the estimate of ``A``).
    """
    names = list(reference.output_names)
    j = names.index(column)
    i = int(np.argmin(np.abs(reference.t - t_obs)))
    y_ref = reference.Y[i, j]
    h_r = reference.step
    x_r = h_r * float(rk4_jump_weight((t_event / h_r) % 1.0))
    rows = []
    for h, run in sorted(runs.items(), reverse=True):
        theta = (t_event / h) % 1.0
        x = h * float(rk4_jump_weight(theta)) - x_r
        rows.append({"step_s": h, "theta": theta, "g": float(rk4_jump_weight(theta)),
                     "error": float(run.Y[i, j] - y_ref), "x": x})
    xs = np.array([r["x"] for r in rows])
    es = np.array([r["error"] for r in rows])
    A = float(xs @ es / (xs @ xs))
    for r in rows:
        x = r.pop("x")
        r["predicted"] = A * x
        r["normalised"] = r["error"] / x if x else float("nan")
    return rows


def format_table(rows: list[dict], unit: str) -> str:
    """The table as Markdown (docs/stability.md)."""
    lines = [f"| h (s) | θ | g(θ) | error ({unit}) | A (h g − h_r g_r) ({unit}) | error / (h g − h_r g_r) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['step_s']:.4g} | {r['theta']:.3f} | {r['g']:+.3f} | {r['error']:+.3e} | "
                     f"{r['predicted']:+.3e} | {r['normalised']:.4g} |")
    return "\n".join(lines)
