"""The deviations δ of Tables 2–4 as one figure (``fig9_delta.png``).

``δ = (X_variant − X_lumped) / X_variant · 100 %`` by the paper's eq. (7) (as the tables compute it), for each
indicator X (``E_max``, ``Ē``, ``Ê``), each phase, each rigid load and each
mass: one panel per indicator, bars grouped by phase, a bar per (load, mass),
the value written above it.  It is what the three tables say, seen at once:
where the rigid loads depart from the lumped mass, by how much, with which sign.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

INDICATORS = (("delta_E_max", "δ of E_max"), ("delta_E_mean", "δ of Ē (integral mean)"),
              ("delta_E_dev", "δ of Ê (average deviation)"))
_COLOURS = {"sphere": "tab:blue", "box": "tab:red"}


def delta_bars(records: list[dict]) -> tuple[list[tuple[int, str]], list[tuple[float, str]], dict]:
    """What the figure draws: the phases ``(number, name)``, the bar groups ``(mass, variant)`` in the
    tables' order, and ``{indicator key: {group: δ per phase (%, NaN where missing)}}``; the reference
    (δ None) is left out."""
    rows = [r for r in records if r.get("delta_E_max") is not None]
    phases = sorted({(int(r["phase"]), r["name"]) for r in rows})
    groups = list(dict.fromkeys((float(r["mass_kg"]), r["variant"]) for r in rows))
    values = {key: {g: [next((float(r[key]) for r in rows if (float(r["mass_kg"]), r["variant"]) == g
                              and int(r["phase"]) == ph), np.nan) for ph, _name in phases] for g in groups}
              for key, _title in INDICATORS}
    return phases, groups, values


DEFAULT_TITLE = "Deviation δ of the rigid loads from the lumped mass, eq. (7): Tables 2–4 at once"


def plot_delta(records: list[dict], path: str | Path, labels: dict[str, str] | None = None,
               title: str = DEFAULT_TITLE) -> Path:
    """Write :func:`delta_figure` of ``records`` to the PNG ``path``; return it."""
    import matplotlib.pyplot as plt

    from ...files import write_atomic

    fig = delta_figure(records, labels, title)
    out = write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return out


def delta_figure(records: list[dict], labels: dict[str, str] | None = None, title: str = DEFAULT_TITLE):
    """Bars of δ (%) of every compared run against the reference (the report's: the rigid loads against
    the lumped mass), per phase and mass: a matplotlib Figure, one panel per indicator.

    Parameters
    ----------
    records : table records (``mass_kg``, ``variant``, ``phase``, ``name``, ``delta_*`` in %;
        ``delta_*`` None for the reference), the report's or ``cranegen compare``'s
    labels : variant (or run label) -> how the legend names it (default: itself)
    title : the figure's title (default: the report's)
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    phases, groups, values = delta_bars(records)
    fig, axes = plt.subplots(len(INDICATORS), 1, figsize=(10, 3.0 * len(INDICATORS)), sharex=True, squeeze=False)
    width = 0.8 / max(len(groups), 1)
    x = np.arange(len(phases))
    # one colour per label (a label of the user's takes the next default colour), hatching for the mass
    order = list(dict.fromkeys(variant for _mass, variant in groups))
    for ax, (key, panel) in zip(axes[:, 0], INDICATORS):
        for k, (mass, variant) in enumerate(groups):
            pos = x - 0.4 + (k + 0.5) * width
            hatch = "" if mass == groups[0][0] else "//"
            colour = _COLOURS.get(variant, f"C{order.index(variant)}")
            bars = ax.bar(pos, values[key][(mass, variant)], width, color=colour, alpha=0.8, hatch=hatch,
                          edgecolor="white", label=f"{(labels or {}).get(variant, variant)}, {mass:g} kg")
            ax.bar_label(bars, fmt="%.1f", fontsize=7, padding=1)
        ax.axhline(0.0, color="0.3", linewidth=0.6)
        ax.set_ylabel(f"{panel} (%)")
        ax.grid(True, axis="y", linewidth=0.4, alpha=0.6)
    axes[0, 0].legend(fontsize=8, ncol=len(groups), loc="upper left")
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xticks(x, [f"{ph} {name}" for ph, name in phases])
    fig.tight_layout()
    return fig
