"""Load charts: the rated load over radius × slewing angle, by bisection on the tipping margin (docs/stability.md).

At each grid point — the column slewed to ``ψ1`` (``d1_start``), the
telescope out to ``z4`` (``d4_start``), which sets the radius ``r`` (m), the
horizontal distance of the hanging load from the slewing axis — the rated
load is the largest load mass ``m`` (kg) whose margin
(:mod:`cranegen.study.cycle.stability`) stays ``μ(m) ≥ factor``:

* static: ``μ`` at the static equilibrium with the load hanging at rest;
* dynamic: the smallest ``μ`` of a run through a motion from that pose
  (the scenario's work cycle, every drive but the slewing held at the
  grid point's stroke), stopped early if it tips.

``μ`` falls as ``m`` grows (the load's moment grows, the machine's does not),
so the rated load is bracketed by doubling from ``m0`` and found by
bisection to ``rtol``.  A static equilibrium that does not exist (the base
on fewer than three pads: Newton fails) counts as tipped (``μ = 0``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import NumericalFailure
from ..cycle.stability import margins

#: default rating factor: the rated load at 85 % of the tipping load (ASME B30.5's convention for outriggers)
DEFAULT_FACTOR = 1 / 0.85


@dataclass(frozen=True)
class Point:
    """One grid point: slewing angle (deg) and telescope extension (m)."""

    slew_deg: float
    telescope_m: float


def _parameters(module, base_p: np.ndarray, point: Point, mass: float) -> np.ndarray:
    names = list(module.PARAMETERS)
    p = np.array(base_p, dtype=float)
    for name, value in (("load_mass", mass), ("d1_start", np.radians(point.slew_deg)),
                        ("d4_start", point.telescope_m)):
        p[names.index(name)] = value
    return p


def _hook(module, q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The machine end of the load's first rope (m, world) at the coordinates ``q``, at rest."""
    n = len(module.COORDINATES)
    y = module.outputs(np.concatenate([q, np.zeros(n), [0.0, 0.0]]), 0.0, p)
    names = list(module.OUTPUTS)
    rope = next(k[:-2] for k in names if k.startswith("rope_") and k.endswith("_x"))
    return np.array([y[names.index(f"{rope}_{c}")] for c in "xyz"])


def _guess(module, point: Point, p: np.ndarray | None = None) -> np.ndarray:
    """The model's guess with the column turned to the point's slewing angle and the load under the hook.

    The load's centre is put plumb below the hook at the guess's own drop
    (hook height minus load height in the model's guess: the rope taut), so
    that Newton starts next to the upright equilibrium: a load left at the
    model's radius while the telescope moves it is far off, and the one-sided
    residual then has turned-over roots to fall into (:func:`upright`).
    Without ``p`` (the parameters) the load is only turned with the column.
    """
    coords = list(module.COORDINATES)
    q0 = np.array(module.INITIAL_GUESS, dtype=float)
    q = q0.copy()
    turn = np.radians(point.slew_deg) - q[coords.index("psi1")]
    c, s = np.cos(turn), np.sin(turn)
    ix, iy, iz = coords.index("load_x"), coords.index("load_y"), coords.index("load_z")
    q[ix], q[iy] = c * q[ix] - s * q[iy], s * q[ix] + c * q[iy]
    q[coords.index("psi1")] += turn
    q[coords.index("z4")] = point.telescope_m
    if p is not None:
        drop = _hook(module, q0, p)[2] - q0[iz]
        hook = _hook(module, q, p)
        q[ix], q[iy], q[iz] = hook[0], hook[1], hook[2] - drop
    return q


def upright(module, y: np.ndarray) -> bool:
    """Whether an equilibrium's machine stands on its pads: its centre of mass above the pads' mean height.

    The one-sided residual has a second root for heavy loads: the whole
    machine turned over about a horizontal axis (base roll ``φ ≈ −π``), its
    pads pushing up from under a machine that hangs below the ground (an
    equilibrium of the springs, not of a crane on the ground).  Newton from
    the upright guess can fall into it once the upright base is about to tip;
    it counts as tipped.
    """
    names = list(module.OUTPUTS)
    pads = [n for n in names if n.startswith("support_") and n.endswith("_z")
            and f"pad_{n[len('support_'):-2]}" in names]
    return bool(y[names.index("machine_weight_z")] > np.mean([y[names.index(n)] for n in pads]))


def static_margin(module, base_p: np.ndarray, point: Point, mass: float, q0=None) -> tuple[float, float, object]:
    """``(μ, r, q)``: the margin and the radius (m) at the static equilibrium of ``mass`` at ``point``.

    ``μ = 0`` (and ``r`` NaN) where no equilibrium on three or more pads exists, and where the one
    found is not :func:`upright`.  Plain Newton from :func:`_guess` (the load under the hook, the base at
    rest: millimetres from the upright equilibrium where it exists); where it fails the crane has tipped
    (the globalised solve would look for an equilibrium far from the upright pose, e.g. turned over).
    """
    from ...engine.statics import solve_statics

    p = _parameters(module, base_p, point, mass)
    try:
        st = solve_statics(module, p, q0=_guess(module, point, p) if q0 is None else q0, globalise=False)
    except NumericalFailure:
        return 0.0, float("nan"), None
    n = len(module.COORDINATES)
    y = module.outputs(np.concatenate([st.q, np.zeros(n), [0.0, 0.0]]), 0.0, p)
    m = margins(list(module.OUTPUTS), y[None, :])
    coords = list(module.COORDINATES)
    r = float(np.hypot(st.q[coords.index("load_x")], st.q[coords.index("load_y")]))
    if m["contacts"][0] < 3 or not upright(module, y):
        return 0.0, r, st.q
    return float(m["margin"][0]), r, st.q


def search(factor: float, m0: float = 500.0, rtol: float = 1e-3, m_max: float = 1e6):
    """Generator: the largest ``m`` with ``μ(m) ≥ factor``, by doubling from ``m0`` then bisection to ``rtol``.

    It yields the masses to try (kg) and is sent their margins; it returns
    ``{"rated_kg", "evaluations", "bracket"}``: ``rated_kg`` is 0 if even
    ``m0/1024`` fails and ``m_max`` if the margin never falls below
    ``factor`` up to it.  A generator, so that the load chart can run one
    step of every grid point's search as one batch (:mod:`.rounds`).
    """
    calls = 1
    lo, hi = 0.0, m0
    while (yield hi) >= factor:
        lo, hi = hi, 2 * hi
        if hi > m_max:
            return {"rated_kg": m_max, "evaluations": calls, "bracket": [lo, m_max]}
        calls += 1
    if lo == 0.0:  # even m0 fails: look below it
        hi_fail = hi
        while hi_fail > m0 / 1024:
            calls += 1
            if (yield hi_fail / 2) >= factor:
                break
            hi_fail /= 2
        lo, hi = (hi_fail / 2, hi_fail) if hi_fail > m0 / 1024 else (0.0, hi_fail)
    while hi - lo > rtol * max(hi, 1.0):
        mid = 0.5 * (lo + hi)
        calls += 1
        if (yield mid) >= factor:
            lo = mid
        else:
            hi = mid
    return {"rated_kg": lo, "evaluations": calls, "bracket": [lo, hi]}


def run_search(gen, evaluate):
    """Drive a generator of :func:`search` or :func:`point_search` with ``evaluate(m)``; its result."""
    try:
        m = next(gen)
        while True:
            m = gen.send(evaluate(m))
    except StopIteration as stop:
        return stop.value


def rated_load(margin_of, factor: float, m0: float = 500.0, rtol: float = 1e-3, m_max: float = 1e6) -> dict:
    """:func:`search` with ``margin_of(m)`` called in turn."""
    return run_search(search(factor, m0, rtol, m_max), margin_of)


def point_search(factor: float, rtol: float = 1e-3):
    """Generator: one grid point's rated load (``μ ≥ factor``), tipping load (``μ ≥ 1``) and margin at rated.

    Yields masses (kg), is sent ``(μ, r)`` (margin and radius, m); a mass is
    asked once.  Returns ``{"radius_m", "rated_kg", "tipping_kg",
    "margin_at_rated", "evaluations"}``.
    """
    seen = {}

    def through(gen):
        m = next(gen)
        while True:
            if m not in seen:
                seen[m] = yield m
            try:
                m = gen.send(seen[m][0])
            except StopIteration as stop:
                return stop.value

    res = yield from through(search(factor, rtol=rtol))
    tip = yield from through(search(1.0, m0=max(res["rated_kg"], 1.0), rtol=rtol))
    m_r = max(res["rated_kg"], 1e-6)
    if m_r not in seen:
        seen[m_r] = yield m_r
    mu, r = seen[m_r]
    return {"radius_m": r, "rated_kg": res["rated_kg"], "tipping_kg": tip["rated_kg"], "margin_at_rated": mu,
            "evaluations": len(seen)}


def static_point(module, base_p: np.ndarray, point: Point, factor: float, rtol: float = 1e-3) -> dict:
    """The static rated load at ``point`` and the margin at it (one grid cell of ``loadchart.csv``)."""
    res = run_search(point_search(factor, rtol), lambda m: static_margin(module, base_p, point, m)[:2])
    return {"slew_deg": point.slew_deg, "telescope_m": point.telescope_m} | res
