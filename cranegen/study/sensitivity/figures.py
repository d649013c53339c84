"""Figures of the Sobol study: ST per parameter in each phase, and ST over parameters × cells.

* ``sensitivity_phase<p>.png`` — phase ``p``: one panel per table (2: E_max,
  3: Ē, 4: Ê), for each parameter one bar of ST per rigid load model and
  mass, with its confidence half-width as an error bar;
* ``sensitivity_heatmap.png`` — ST of every parameter (rows) in every cell
  (columns: table, mass, model, phase), white where a cell has no variance.

Results of the PCE method carry each cell's Q²: a cell whose surrogate is
poor (Q² below ``spec.q2_min``) has hatched bars and its Q² in the legend,
and its heat-map column is labelled ``(poor Q² …)`` — its indices are shown,
not trusted; where the results carry a Saltelli estimate (``saltelli_ST``,
``--compare``), a poor cell's bars have it beside them as crosses with its
interval.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ...files import write_atomic  # noqa: E402
from ..robustness.plan import REFERENCE, TABLES  # noqa: E402

_QUANTITY = {2: "Table 2: E_max", 3: "Table 3: Ē", 4: "Table 4: Ê"}


def _save(fig, path: Path) -> Path:
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return path


def _poor(spec, r) -> bool:
    """A PCE cell whose surrogate is poor (a Saltelli result has no Q²: never)."""
    return r is not None and "q2" in r and r["q2"] < getattr(spec, "q2_min", -1.0)


def draw_phase_bars(path: Path, spec, results: dict, phase: int) -> Path:
    """:func:`phase_bars_figure` written to ``path`` (PNG)."""
    return _save(phase_bars_figure(spec, results, phase), path)


def phase_bars_figure(spec, results: dict, phase: int):
    """Bars of ST per parameter in ``phase`` (numbered from 1), one panel per table (a matplotlib Figure).

    Each panel's bar containers are the (model, mass) series in the order of ``spec.variants`` × ``spec.masses``
    (the reference left out), a bar per parameter of ``spec.parameters`` at its ST.
    """
    series = [(v, m) for v in spec.variants if v != REFERENCE for m in spec.masses]
    names = spec.parameters
    x = np.arange(len(names))
    width = 0.8 / max(1, len(series))
    fig, axes = plt.subplots(len(TABLES), 1, figsize=(max(8, 0.6 * len(names) + 3), 3.0 * len(TABLES)),
                             sharex=True, squeeze=False)
    for ax, table in zip(axes[:, 0], TABLES):
        for k, (v, m) in enumerate(series):
            r = results.get((table, m, v, phase))
            if r is None:
                continue
            poor = _poor(spec, r)
            at = x + (k - (len(series) - 1) / 2) * width
            bars = ax.bar(at, r["ST"], width, yerr=r["ST_conf"], capsize=2,
                          label=f"{v}, {m:g} kg" + (f" (poor: Q² {r['q2']:.2f})" if poor else ""),
                          hatch="//" if poor else None, alpha=0.5 if poor else 1.0)
            if poor and r.get("saltelli_ST") is not None:  # the sampling estimate beside the doubtful one
                ax.errorbar(at, r["saltelli_ST"], yerr=r["saltelli_ST_conf"], fmt="x", ms=4, capsize=1.5, lw=0.8,
                            color=bars.patches[0].get_facecolor(), label=f"{v}, {m:g} kg: Saltelli")
        ax.set_ylabel("ST")
        name = spec.machine.phase_names[phase - 1]
        ax.set_title(f"{_QUANTITY.get(table, f'Table {table}')}, phase {phase} ({name})", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=7, ncol=len(series))
    axes[-1, 0].set_xticks(x)
    axes[-1, 0].set_xticklabels(names, rotation=60, ha="right", fontsize=8)
    fig.tight_layout()
    return fig


def draw_heatmap(path: Path, spec, results: dict) -> Path:
    """:func:`heatmap_figure` written to ``path`` (PNG)."""
    return _save(heatmap_figure(spec, results), path)


def heatmap_figure(spec, results: dict):
    """ST over parameters (rows) × cells (columns, in the order of ``results``), as a matplotlib Figure;
    its image holds ST clipped to [0, 1], NaN (white) where a cell has no variance."""
    keys = list(results)
    grid = np.full((len(spec.parameters), len(keys)), np.nan)
    for j, key in enumerate(keys):
        if results[key] is not None:
            grid[:, j] = results[key]["ST"]
    fig, ax = plt.subplots(figsize=(max(8, 0.18 * len(keys) + 3), max(3, 0.35 * len(spec.parameters) + 1.5)))
    im = ax.imshow(np.clip(grid, 0, 1), aspect="auto", cmap="viridis", vmin=0, vmax=1, interpolation="nearest")
    ax.set_yticks(range(len(spec.parameters)))
    ax.set_yticklabels(spec.parameters, fontsize=8)
    ax.set_xticks(range(len(keys)))
    ax.set_xticklabels([f"T{t} {m:g} {v} p{p}" + (f" (poor Q² {results[(t, m, v, p)]['q2']:.2f})"
                                                   if _poor(spec, results[(t, m, v, p)]) else "")
                        for t, m, v, p in keys], rotation=90, fontsize=6)
    fig.colorbar(im, ax=ax, label="ST (total-order Sobol index)")
    ax.set_title("ST of each assumed parameter in each cell of Tables 2-4", fontsize=10)
    fig.tight_layout()
    return fig
