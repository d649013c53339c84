"""Figures of the study: drives, load kinetic energy and the indicators.

The functions reproduce the paper's Figures 3-8:

* :func:`plot_drives` — the drive histories (Fig. 3);
* :func:`plot_kinetic_energy` — load kinetic energy of the variants (Fig. 4);
* :func:`plot_mean_illustration` — how Ē is read off a curve (Fig. 5);
* :func:`plot_deviation_illustration` — how Ê is read off a curve (Fig. 6);
* :func:`plot_per_phase` — indicators per phase as grouped bars (Figs. 7, 8).

Every figure shades the phase windows and labels them (1 lifting,
2 telescoping, ...), is saved at 120 dpi and closed, so that a batch run
does not accumulate open figures (the look they share: :mod:`.figure_style`).
Energies come in J and are plotted in kJ, the unit of the paper's tables.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import matplotlib

# Figures are written to files from scripts and tests, often without a
# display; Agg must be chosen before pyplot is imported.
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ..cycle.machine import Machine  # noqa: E402
from ..cycle.indicators import INDICATOR_KEYS, window_samples  # noqa: E402
from .figure_style import (DPI, _LABEL_BOX, _QUANTITY_NAMES, _QUANTITY_SYMBOLS, _as_series, _as_time,  # noqa: E402, F401
                           _bar_colour, _closing, _save, _shade_phases, _variant_rank, _variant_style)

__all__ = [
    "plot_drives",
    "plot_kinetic_energy",
    "plot_mean_illustration",
    "plot_deviation_illustration",
    "plot_per_phase",
]


def plot_drives(t, drives: Mapping[str, tuple], windows: Sequence, path) -> Path:
    """Plot the drive histories, one subplot per drive (paper's Fig. 3).

    Parameters
    ----------
    t : array_like, shape (N,)
        Time in s.
    drives : mapping of str to (array_like, str, str)
        Drive name (e.g. ``"d1"``) -> ``(values, unit, label)``: the history
        in ``unit`` (e.g. deg for the column angle d1, m for the strokes
        d2-d4) and a description used in the legend.
    windows : sequence of (str, float, float)
        Phase windows ``(name, t_start, t_end)`` in s.
    path : str or os.PathLike
        PNG file to write.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    t = _as_time(t)
    if not drives:
        raise ValueError("drives is empty: nothing to plot")
    fig, axes = plt.subplots(
        len(drives), 1, sharex=True, figsize=(9, 2.0 + 1.9 * len(drives)),
        layout="constrained", squeeze=False,
    )
    with _closing(fig):
        axes = axes[:, 0]
        for index, (ax, (name, (values, unit, label))) in enumerate(zip(axes, drives.items())):
            values = _as_series(t, values, f"drive {name!r}")
            ax.plot(t, values, color=f"C{index}", linewidth=1.6, label=f"{name}: {label}")
            ax.set_ylabel(f"{name} [{unit}]")
            ax.grid(True, linewidth=0.4, alpha=0.6)
            # Phase names only on the top subplot; the shading below repeats the
            # windows without repeating the words.
            _shade_phases(ax, windows, label=(index == 0))
            ax.legend(loc="best", fontsize=8, framealpha=0.9)
        axes[-1].set_xlabel("time t [s]")
        axes[-1].set_xlim(t[0], t[-1])
        fig.suptitle("Drive histories over the work cycle")
        return _save(fig, path)


def plot_kinetic_energy(
    t,
    energies: Mapping[str, Iterable],
    windows: Sequence,
    path,
    title: str = "Kinetic energy of the load",
    *,
    machine: Machine,
    legend_title: str = "load model",
) -> Path:
    """Plot the load kinetic energy of each variant against time (Fig. 4).

    Parameters
    ----------
    t : array_like, shape (N,)
        Time in s.
    energies : mapping of str to array_like or to (array_like, array_like)
        Variant name (``"lumped"``, ``"sphere"``, ``"box"`` or any other
        label) -> kinetic energy in J at the times ``t``, or a pair ``(t_i,
        E_i)`` of its own times (s) and energies (J), for runs recorded on
        different grids. Plotted in kJ.
    windows : sequence of (str, float, float)
        Phase windows ``(name, t_start, t_end)`` in s.
    path : str or os.PathLike
        PNG file to write.
    title : str, optional
        Figure title.
    machine : Machine
        Names the variants.
    legend_title : str, optional
        Title of the legend (what the curves differ in).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    t = _as_time(t)
    if not energies:
        raise ValueError("energies is empty: nothing to plot")
    fig, ax = plt.subplots(figsize=(10, 4.8), layout="constrained")
    with _closing(fig):
        t_low, t_high = t[0], t[-1]
        for index, (variant, energy) in enumerate(energies.items()):
            t_i = t
            if isinstance(energy, tuple):  # a run on its own grid
                t_i, energy = _as_time(energy[0]), energy[1]
                t_low, t_high = min(t_low, t_i[0]), max(t_high, t_i[-1])
            energy = _as_series(t_i, energy, f"energy of {variant!r}")
            ax.plot(t_i, energy / 1000.0, linewidth=1.3, **_variant_style(variant, index, machine))
        ax.set_xlim(t_low, t_high)
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel("time t [s]")
        ax.set_ylabel("kinetic energy E [kJ]")
        ax.set_title(title)
        ax.grid(True, linewidth=0.4, alpha=0.6)
        _shade_phases(ax, windows)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), title=legend_title)
        return _save(fig, path)


def plot_mean_illustration(
    t, energy, windows: Sequence, indicators: Sequence[Mapping], path, case: str | None = None
) -> Path:
    """Show how the integral mean Ē is read off an energy curve (Fig. 5).

    In every phase the area under the curve, ``∫ E dt`` over ``[t_i, t_f]``,
    is filled, and a horizontal line is drawn at
    ``Ē = (1/(t_f − t_i)) ∫ E dt``: the rectangle under that line has the
    same area as the filled region.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time in s.
    energy : array_like, shape (N,)
        Load kinetic energy in J; plotted in kJ.
    windows : sequence of (str, float, float)
        Phase windows ``(name, t_start, t_end)`` in s.
    indicators : sequence of dict
        Output of :func:`cranegen.study.cycle.indicators.phase_indicators` for
        this curve; ``t_start``, ``t_end`` and ``E_mean`` are used.
    path : str or os.PathLike
        PNG file to write.
    case : str, optional
        The run the curve is of ("lumped mass, 1000 kg"), named under the title.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    t = _as_time(t)
    energy_kj = _as_series(t, energy, "energy") / 1000.0
    fig, ax = plt.subplots(figsize=(10, 4.8), layout="constrained")
    with _closing(fig):
        ax.plot(t, energy_kj, color="black", linewidth=1.2, label="E(t)")
        for index, row in enumerate(indicators):
            part = window_samples(t, row["t_start"], row["t_end"])
            ax.fill_between(
                t[part], 0.0, energy_kj[part], color="tab:blue", alpha=0.25, linewidth=0,
                label=r"area $\int E\,dt$ of the phase" if index == 0 else None,
            )
            mean_kj = row["E_mean"] / 1000.0
            ax.hlines(
                mean_kj, row["t_start"], row["t_end"], color="tab:orange", linewidth=2.2,
                label=r"$\bar{E}$ of the phase" if index == 0 else None,
            )
            ax.annotate(
                f"{mean_kj:.3f}", xy=(0.5 * (row["t_start"] + row["t_end"]), mean_kj),
                xytext=(0, 3), textcoords="offset points", ha="center", va="bottom",
                fontsize=8, color="tab:orange", bbox=_LABEL_BOX, zorder=5,
            )
        ax.set_xlim(t[0], t[-1])
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel("time t [s]")
        ax.set_ylabel("kinetic energy E [kJ]")
        ax.set_title(
            r"How the integral mean is read off: $\bar{E} = \int E\,dt\;/\;(t_f - t_i)$"
            " per phase (values in kJ)" + (f"\n{case}" if case else "")
        )
        ax.grid(True, linewidth=0.4, alpha=0.6)
        _shade_phases(ax, windows)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
        return _save(fig, path)


def plot_deviation_illustration(
    t, energy, windows: Sequence, indicators: Sequence[Mapping], path, case: str | None = None
) -> Path:
    """Show how the average deviation Ê is read off an energy curve (Fig. 6).

    In every phase the band between the curve and its integral mean Ē is
    filled — its height at each sample is ``|E(t_j) − Ē|`` — and dashed lines
    mark ``Ē ± Ê`` with ``Ê = (1/n) Σ_j |E(t_j) − Ē|``, the mean height of
    the band.

    Parameters
    ----------
    t : array_like, shape (N,)
        Time in s.
    energy : array_like, shape (N,)
        Load kinetic energy in J; plotted in kJ.
    windows : sequence of (str, float, float)
        Phase windows ``(name, t_start, t_end)`` in s.
    indicators : sequence of dict
        Output of :func:`cranegen.study.cycle.indicators.phase_indicators` for
        this curve; ``t_start``, ``t_end``, ``E_mean`` and ``E_dev`` are used.
    path : str or os.PathLike
        PNG file to write.
    case : str, optional
        The run the curve is of ("lumped mass, 1000 kg"), named under the title.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    t = _as_time(t)
    energy_kj = _as_series(t, energy, "energy") / 1000.0
    fig, ax = plt.subplots(figsize=(10, 4.8), layout="constrained")
    with _closing(fig):
        ax.plot(t, energy_kj, color="black", linewidth=1.2, label="E(t)", zorder=3)
        for index, row in enumerate(indicators):
            first = index == 0
            part = window_samples(t, row["t_start"], row["t_end"])
            mean_kj = row["E_mean"] / 1000.0
            dev_kj = row["E_dev"] / 1000.0
            ax.fill_between(
                t[part], mean_kj, energy_kj[part], color="tab:purple", alpha=0.25, linewidth=0,
                label=r"deviation $|E - \bar{E}|$" if first else None,
            )
            ax.hlines(
                mean_kj, row["t_start"], row["t_end"], color="tab:orange", linewidth=2.0,
                label=r"$\bar{E}$ of the phase" if first else None, zorder=4,
            )
            ax.hlines(
                [mean_kj - dev_kj, mean_kj + dev_kj], row["t_start"], row["t_end"],
                color="tab:green", linewidth=1.4, linestyles="--",
                label=r"$\bar{E} \pm \hat{E}$" if first else None, zorder=4,
            )
            ax.annotate(
                rf"$\hat{{E}}$={dev_kj:.3f}",
                xy=(0.5 * (row["t_start"] + row["t_end"]), mean_kj + dev_kj),
                xytext=(0, 3), textcoords="offset points", ha="center", va="bottom",
                fontsize=8, color="tab:green", bbox=_LABEL_BOX, zorder=5,
            )
        ax.axhline(0.0, color="0.3", linewidth=0.6)
        ax.set_xlim(t[0], t[-1])
        ax.set_xlabel("time t [s]")
        ax.set_ylabel("kinetic energy E [kJ]")
        ax.set_title(
            r"How the average deviation is read off: "
            r"$\hat{E} = \Sigma_j\,|E(t_j) - \bar{E}|\;/\;n$ per phase (values in kJ)"
            + (f"\n{case}" if case else "")
        )
        ax.grid(True, linewidth=0.4, alpha=0.6)
        _shade_phases(ax, windows)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
        return _save(fig, path)


def plot_per_phase(
    records: Iterable[Mapping], quantity: str, path, title: str | None = None, *, machine: Machine,
    legend_title: str = "load model",
) -> Path:
    """Grouped bar chart of one indicator per phase (paper's Figs. 7 and 8).

    One group of bars per phase, one bar per (load mass, variant): colour
    gives the variant, hatching the load mass. Values are in kJ.

    Parameters
    ----------
    records : iterable of dict
        Records as for :func:`cranegen.study.paper.tables.write_tables`; keys
        ``mass_kg``, ``variant``, ``phase`` and ``quantity`` are used.
    quantity : {"E_mean", "E_dev", "E_max"}
        Indicator to plot, in J in the records.
    path : str or os.PathLike
        PNG file to write.
    title : str, optional
        Figure title; by default one is made from the quantity.
    machine : Machine
        Orders and names the variants, and the phases of records without a
        ``name``.
    legend_title : str, optional
        Title of the colour legend (what the bars of one phase differ in).

    Returns
    -------
    pathlib.Path
        The written file.

    Raises
    ------
    ValueError
        If ``quantity`` is not an indicator or ``records`` is empty.
    """
    if quantity not in INDICATOR_KEYS:
        raise ValueError(f"quantity must be one of {INDICATOR_KEYS}, got {quantity!r}")
    records = list(records)
    if not records:
        raise ValueError("records is empty: nothing to plot")

    values, phases, phase_names, masses, variants = _per_phase_table(records, quantity, machine)
    # Bars grouped mass-major within a phase (1000 kg: lumped, sphere, box;
    # then 2000 kg ...), with a small gap between the mass sub-groups.
    series = [(mass, variant) for mass in masses for variant in variants]
    bar_width, offsets = _bar_offsets(series, masses)

    fig, ax = plt.subplots(figsize=(10, 5), layout="constrained")
    with _closing(fig):
        x = np.arange(len(phases), dtype=float)
        for (mass, variant), offset in zip(series, offsets):
            heights = np.array([values.get((mass, variant, p), np.nan) for p in phases])
            bars = ax.bar(
                x + offset, heights, width=bar_width,
                color=_bar_colour(variant, variants.index(variant), machine),
                alpha=0.85, edgecolor="white", linewidth=0.5,
                hatch=_HATCHES[masses.index(mass) % len(_HATCHES)],
            )
            # Phases differ tenfold in energy; printed values keep the small bars
            # readable without a log axis.
            ax.bar_label(bars, fmt="%.3f", rotation=90, padding=2, fontsize=6.5)

        ax.set_xticks(x, [f"{p} {phase_names.get(p, machine.phase_numbers.get(p, ''))}".strip() for p in phases])
        ax.set_xlabel("phase")
        symbol = _QUANTITY_SYMBOLS[quantity]
        ax.set_ylabel(f"{symbol} [kJ]")
        ax.set_ylim(0.0, 1.18 * np.nanmax(list(values.values()) + [1e-12]))
        ax.grid(True, axis="y", linewidth=0.4, alpha=0.6)
        ax.set_axisbelow(True)
        ax.set_title(
            title
            or f"{symbol}: {_QUANTITY_NAMES[quantity]} of the load kinetic energy per phase"
        )
        _per_phase_legends(fig, variants, masses, machine, legend_title)
        return _save(fig, path)


def _per_phase_table(records: list[Mapping], quantity: str, machine: Machine) -> tuple:
    """``(values, phases, phase names, masses, variants)`` of the bars: ``quantity`` in kJ by (mass, variant,
    phase); the phases in order, named as the records name them (else as ``machine`` does); the masses
    ascending; the variants in the paper's order (:func:`~.figure_style._variant_rank`)."""
    values = {
        (float(r["mass_kg"]), r["variant"], int(r["phase"])): float(r[quantity]) / 1000.0
        for r in records
    }
    phases = sorted({key[2] for key in values})
    # the records' own phase names (a run of another machine has its own), else the machine's
    phase_names = {int(r["phase"]): r["name"] for r in records if r.get("name")}
    masses = sorted({key[0] for key in values})
    variants = sorted({key[1] for key in values}, key=lambda v: _variant_rank(v, machine))
    return values, phases, phase_names, masses, variants


#: the hatching of the bars of each load mass, in the order of the masses
_HATCHES = ["", "///", "...", "xx"]


def _bar_offsets(series: list[tuple[float, str]], masses: list[float]) -> tuple[float, list[float]]:
    """The width of one bar and the offset of each bar of ``series`` from its phase's tick (in tick
    spacings): the bars fill 0.8 of the spacing, with half a bar's gap between the mass sub-groups."""
    bar_width = 0.8 / (len(series) + 0.5 * (len(masses) - 1))
    offsets = []
    position = -0.4
    for index, (mass, _) in enumerate(series):
        if index > 0 and mass != series[index - 1][0]:
            position += 0.5 * bar_width
        offsets.append(position + 0.5 * bar_width)
        position += bar_width
    return bar_width, offsets


def _per_phase_legends(fig, variants: list[str], masses: list[float], machine: Machine, legend_title: str) -> None:
    """Two short legends instead of one long one: colour = variant, hatching = load mass."""
    variant_handles = [
        Patch(
            facecolor=_bar_colour(v, i, machine), alpha=0.85, label=_variant_style(v, i, machine)["label"],
        )
        for i, v in enumerate(variants)
    ]
    mass_handles = [
        Patch(facecolor="white", edgecolor="0.3", hatch=_HATCHES[i % len(_HATCHES)],
              label=f"{mass:g} kg")
        for i, mass in enumerate(masses)
    ]
    # Figure-level "outside" legends, so the constrained layout makes room
    # for both instead of clipping one.
    fig.legend(handles=variant_handles, title=legend_title, loc="outside right upper")
    fig.legend(handles=mass_handles, title="load mass", loc="outside right lower")
