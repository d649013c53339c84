"""Stability of a machine on one-sided pads: pad forces, lift-off and the tipping margin (docs/stability.md).

A model with one-sided supports records, per sample, the machine's weight
``W`` at its centre of mass ``c``, and every support's and machine-end
rope's point ``p`` and force ``F`` on the machine (world axes, m and N;
``cranegen.codegen`` names them ``machine_weight_*``, ``support_<name>_*``,
``rope_<name>_*``).  From them, for a tipping line through the pad points
``a`` and ``b`` (``e`` the horizontal unit vector from ``a`` to ``b``, the
machine on its left), the moment of a force ``F`` at ``p`` in the sense that
presses the machine down on its side of the line is

``M(F, p) = −e · ((p − a) × F)`` (N·m).

``M_C = M(W, c)`` is the moment of the machine's dead weight and ``M_L = Σ
M(F_rope, p_rope)`` that of the load's pull, dynamic part included (the
crane standards' split: the structure's weight stabilises, the hook load
overturns; where one of them acts the other way, e.g. a load slewed inside
the line, it moves to the other side of the ratio).  The margin about the line is

``μ = (M_C⁺ + M_L⁺) / (M_C⁻ + M_L⁻)`` (−; ``x⁺ = max(x, 0)``, ``x⁻ = max(−x, 0)``),

at rest exactly 1 when the pads off the line carry nothing (their moment is
``M_C + M_L``), above 1 while they press.  The run's margin is the smallest
over the edges of the convex polygon of the pads in contact (``N > 0``);
with two pads in contact the line through them (the machine on the side of
the lifted pads), with fewer the margin is 0.  A run whose base tips —
fewer than three pads in contact and ``μ < 1`` — stops
(:func:`tipping_watch`).
"""

from __future__ import annotations

import numpy as np

#: the margin of a line the machine's weight and the load both press down (nothing overturns)
NO_OVERTURNING = np.inf


def has_pads(output_names) -> bool:
    """Whether a run's outputs carry the stability outputs (a model with one-sided supports)."""
    return "machine_weight_Fz" in output_names


def _columns(names: list[str], Y: np.ndarray) -> dict:
    """``{prefix: (p (F,3), F (F,3))}`` of every acting force, and the pad forces ``{pad: N (F,)}``."""
    index = {n: k for k, n in enumerate(names)}
    acting = {}
    for n in names:
        if n.endswith("_Fz") and f"{n[:-3]}_x" in index:
            pre = n[:-3]
            acting[pre] = (Y[:, [index[f"{pre}_{c}"] for c in "xyz"]],
                           Y[:, [index[f"{pre}_F{c}"] for c in "xyz"]])
    pads = {n[4:]: Y[:, index[n]] for n in names if n.startswith("pad_")}
    return {"acting": acting, "pads": pads}


def _moment(p: np.ndarray, F: np.ndarray, a: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``−e · ((p − a) × F)`` row by row (N·m): positive presses the machine's side of the line down."""
    return -np.einsum("ij,ij->i", e, np.cross(p - a, F))


def _lines(contact: list[str], where: dict, everyone: np.ndarray) -> list[tuple[str, str]]:
    """The tipping lines of the pads ``contact``: the edges of their convex polygon, counter-clockwise."""
    xy = np.array([where[n] for n in contact])
    if len(contact) == 2:
        d, r = xy[1] - xy[0], everyone - xy[0]
        return [tuple(contact)] if d[0] * r[1] - d[1] * r[0] >= 0 else [tuple(reversed(contact))]
    centre = xy.mean(axis=0)
    order = np.argsort(np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0]))
    hull = [contact[k] for k in order]  # pads of a support pattern lie on their polygon's boundary
    return [(hull[k], hull[(k + 1) % len(hull)]) for k in range(len(hull))]


def margins(names: list[str], Y: np.ndarray) -> dict:
    """Per sample: the margin μ (−), its tipping line (pad names) and the number of pads in contact.

    Samples with the same pads in contact share their polygon; μ is the
    smallest over its lines (module docstring).
    """
    cols = _columns(list(names), np.atleast_2d(Y))
    acting, pads = cols["acting"], cols["pads"]
    F = len(Y)
    touching = np.column_stack([pads[n] > 0 for n in pads]) if pads else np.zeros((F, 0), bool)
    codes = touching @ (1 << np.arange(touching.shape[1]))
    where = {n: acting[f"support_{n}"][0][:, :2].mean(axis=0) for n in pads}
    everyone = np.mean(list(where.values()), axis=0)
    weight = acting["machine_weight"]
    ropes = [v for k, v in acting.items() if k.startswith("rope_")]
    mu = np.zeros(F)
    line = np.full(F, "", dtype=object)
    for code in np.unique(codes):
        rows = codes == code
        contact = [n for k, n in enumerate(pads) if code >> k & 1]
        if len(contact) < 2:
            continue  # on one pad or none: no line holds it (μ = 0)
        best = np.full(rows.sum(), np.inf)
        best_line = np.full(rows.sum(), "", dtype=object)
        for i, j in _lines(contact, where, everyone):
            a = acting[f"support_{i}"][0][rows]
            d = acting[f"support_{j}"][0][rows] - a
            e = np.column_stack([d[:, 0], d[:, 1], np.zeros(len(d))]) / np.hypot(d[:, 0], d[:, 1])[:, None]
            MC = _moment(weight[0][rows], weight[1][rows], a, e)
            ML = sum((_moment(p[rows], f[rows], a, e) for p, f in ropes), np.zeros(len(a)))
            stab = np.maximum(MC, 0) + np.maximum(ML, 0)
            over = np.maximum(-MC, 0) + np.maximum(-ML, 0)
            with np.errstate(divide="ignore", invalid="ignore"):
                m = np.where(over > 0, stab / np.where(over > 0, over, 1.0), NO_OVERTURNING)
            better = m < best
            best[better], best_line[better] = m[better], f"{i}-{j}"
        mu[rows], line[rows] = best, best_line
    return {"margin": mu, "line": line, "contacts": touching.sum(axis=1), "pads": list(pads), "touching": touching}


def intervals(t: np.ndarray, flag: np.ndarray) -> list[list[float]]:
    """The ``[start, end]`` times (s) of each run of consecutive samples where ``flag`` holds."""
    out, start = [], None
    for k, f in enumerate(flag):
        if f and start is None:
            start = k
        if not f and start is not None:
            out.append([float(t[start]), float(t[k - 1])])
            start = None
    if start is not None:
        out.append([float(t[start]), float(t[-1])])
    return out


def stability_summary(t: np.ndarray, names: list[str], Y: np.ndarray) -> dict | None:
    """The ``stability`` section of ``summary.json`` (None for a model without one-sided supports)."""
    if not has_pads(names):
        return None
    m = margins(names, Y)
    cols = _columns(list(names), Y)
    finite = np.where(np.isfinite(m["margin"]), m["margin"], np.nan)
    k = int(np.nanargmin(finite)) if np.any(np.isfinite(finite)) else 0
    forces = {name[len("support_"):]: f[:, 2] for name, (_p, f) in cols["acting"].items() if name.startswith("support_")}
    return {
        "margin_definition": "(M_C+ + M_L+) / (M_C- + M_L-) about the tipping line of the pads in contact "
                             "(docs/stability.md)",
        "margin_min": float(m["margin"][k]),
        "margin_min_t_s": float(t[k]),
        "margin_min_line": m["line"][k],
        "margin_at_rest": float(m["margin"][0]),
        "pads_in_contact_min": int(m["contacts"].min()),
        "lift_off_s": {p: intervals(t, ~m["touching"][:, i]) for i, p in enumerate(m["pads"])},
        "support_Fz_N": {s: {"at_rest": float(f[0]), "min": float(f.min()), "max": float(f.max()),
                             "t_min_s": float(t[int(np.argmin(f))])} for s, f in forces.items()},
    }


def tipping_watch(output_names) -> callable:
    """``watch(Y) -> (row, reason) | None``: the first row whose base tips (module docstring), for the engine."""
    names = list(output_names)

    def watch(Y: np.ndarray):
        m = margins(names, Y)
        bad = np.flatnonzero((m["contacts"] < 3) & (m["margin"] < 1.0))
        if not bad.size:
            return None
        k = int(bad[0])
        lifted = [p for i, p in enumerate(m["pads"]) if not m["touching"][k, i]]
        return k, (f"the base tipped: pads {', '.join(lifted)} lifted, {m['contacts'][k]} in contact, "
                   f"margin {np.floor(m['margin'][k] * 1e4) / 1e4:.4f} < 1 about {m['line'][k] or 'no line'}")

    return watch


def pads_watch(output_names) -> callable | None:
    """:func:`tipping_watch` of a model on one-sided pads (:func:`has_pads`), None for any other."""
    return tipping_watch(output_names) if has_pads(output_names) else None
