"""How every figure of the study looks: the phases' shading, the variants' styles, sizes, saving.

The paper's figures (:mod:`.figures`) share these: one light colour per
phase window, labelled with its number and name; a fixed colour and dash
pattern per load variant (grey bars for the lumped reference); the inputs
checked as 1-D series of one length; each figure closed when drawn (a batch
run accumulates none) and written atomically at :data:`DPI` dots per inch.
"""

from __future__ import annotations

from contextlib import contextmanager
from collections.abc import Sequence
from pathlib import Path

import matplotlib

# Figures are written to files from scripts and tests, often without a
# display; Agg must be chosen before pyplot is imported.
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ...files import write_atomic  # noqa: E402
from ..cycle.machine import Machine  # noqa: E402

DPI = 120

# One light colour per phase, the same in every figure, so a reader can match
# phases between figures at a glance.
_PHASE_COLOURS = ("#4c72b0", "#55a868", "#c44e52", "#8172b2", "#ccb974")
_PHASE_ALPHA = 0.10

# Fixed style per load variant: the curves often lie on top of each other, so
# they differ in dash pattern as well as colour.
_VARIANT_STYLES = {
    "lumped": {"color": "black", "linestyle": "-"},
    "sphere": {"color": "tab:blue", "linestyle": "--"},
    "box": {"color": "tab:red", "linestyle": ":"},
}

# Value labels sit on top of curves; a translucent white box keeps them legible.
_LABEL_BOX = {
    "boxstyle": "round,pad=0.15", "facecolor": "white", "edgecolor": "none", "alpha": 0.8,
}

_QUANTITY_SYMBOLS = {
    "E_max": r"$E_{max}$",
    "E_mean": r"$\bar{E}$",
    "E_dev": r"$\hat{E}$",
}
_QUANTITY_NAMES = {
    "E_max": "maximum",
    "E_mean": "integral mean",
    "E_dev": "average deviation from the integral mean",
}


def _shade_phases(ax, windows: Sequence, label: bool = True) -> None:
    """Shade each phase window and, optionally, write its number and name.

    The labels sit inside the top of the axes, over headroom added above the
    data, so that they never hide a curve.
    """
    for index, (name, t_start, t_end) in enumerate(windows):
        colour = _PHASE_COLOURS[index % len(_PHASE_COLOURS)]
        ax.axvspan(t_start, t_end, color=colour, alpha=_PHASE_ALPHA, linewidth=0, zorder=0)
        ax.axvline(t_start, color="0.6", linewidth=0.6, zorder=0.5)
    if windows:
        ax.axvline(windows[-1][2], color="0.6", linewidth=0.6, zorder=0.5)
    if not label:
        return
    low, high = ax.get_ylim()
    ax.set_ylim(low, high + 0.22 * (high - low))
    for index, (name, t_start, t_end) in enumerate(windows):
        # x in data units, y in axes units: the label stays at the top
        # whatever the data range.
        ax.text(
            0.5 * (t_start + t_end),
            0.985,
            f"{index + 1}\n{name}",
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="top",
            fontsize=8,
            color="0.25",
        )


def _as_time(t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be a 1-D array of at least 2 times, got shape {t.shape}")
    return t


def _as_series(t: np.ndarray, values, what: str) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    if values.shape != t.shape:
        raise ValueError(f"{what} has shape {values.shape} but t has shape {t.shape}")
    return values


@contextmanager
def _closing(fig):
    """Close ``fig`` when the block ends, also when it raises.

    pyplot keeps every figure alive until closed; a batch of runs, or one bad
    input, must not leave figures behind.
    """
    try:
        yield fig
    finally:
        plt.close(fig)


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # atomic, like every result file; the format is named because the temporary file has no .png suffix
    return write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=DPI, format=path.suffix.lstrip(".") or "png"))


def _variant_style(variant: str, index: int, machine: Machine) -> dict:
    """Line style of a variant; unknown variants take the next default colour."""
    style = {"color": f"C{index % 10}", "linestyle": "-"} | _VARIANT_STYLES.get(variant, {})
    return style | {"label": machine.variant_label(variant) if variant in machine.variants else variant}


def _variant_rank(variant: str, machine: Machine) -> tuple:
    # The paper's order first, any other variant after them alphabetically.
    order = machine.variants
    known = order.index(variant) if variant in order else len(order)
    return (known, variant)


def _bar_colour(variant: str, index: int, machine: Machine) -> str:
    # Black bars swallow the white hatching; the reference is grey instead.
    return "0.35" if variant == "lumped" else _variant_style(variant, index, machine)["color"]
