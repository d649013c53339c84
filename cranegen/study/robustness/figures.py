"""Figures of the robustness study: δ per phase with its ranges, and the tornado of parameters.

* ``robustness_table<N>.png`` — for Table N (2: E_max, 3: Ē, 4: Ê), per phase
  one bar per rigid load model and mass at the nominal δ, a thick line over
  the range of the parameter study and a thin one over the timing study.
* ``tornado.png`` — per rigid model, each assumed parameter alone at −20 %
  and +20 %: how far δ(E_max) moves in the phase where it moves most.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ...files import write_atomic  # noqa: E402
from ..cycle.machine import Machine  # noqa: E402

_COLORS = {"sphere": "tab:blue", "box": "tab:red"}
_QUANTITY = {2: "E_max", 3: "Ē (integral mean)", 4: "Ê (average deviation)"}


def _save(fig, path: Path) -> Path:
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    plt.close(fig)
    return path


def draw_ranges(path: Path, table: int, d_timing: dict, d_params: dict, nominal: dict, *, machine: Machine,
                masses, reference: str, spread: float) -> Path:
    """Per-phase bars of the nominal δ with the parameter and timing ranges (module docstring); the
    variants other than ``reference`` of ``machine``, at ``masses``, parameters ±``spread``."""
    phase_names = machine.phase_names
    rigid = [v for v in machine.variants if v != reference]
    series = [(v, m) for v in rigid for m in masses]
    width = 0.8 / len(series)
    fig, ax = plt.subplots(figsize=(10, 4.8))
    for k, (v, m) in enumerate(series):
        color = _COLORS.get(v, f"C{k}")
        for p in range(1, len(phase_names) + 1):
            x = p - 0.4 + width * (k + 0.5)
            nom = (nominal.get((table, m, v, p)) or [math.nan])[0]
            ax.bar(x, nom, width * 0.9, color=color, alpha=0.35 if m == masses[1] else 0.7,
                   label=f"{v}, {m:g} kg" if p == 1 else None)
            for values, lw, dx in ((d_params[(table, m, v, p)], 3.0, -width * 0.15),
                                   (d_timing[(table, m, v, p)], 1.2, width * 0.15)):
                if values:
                    ax.plot([x + dx, x + dx], [min(values), max(values)], color="black", lw=lw)
    ax.plot([], [], color="black", lw=3.0, label=f"range, parameters ±{100 * spread:g} %")
    ax.plot([], [], color="black", lw=1.2, label="range, timings")
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.set_xticks(range(1, len(phase_names) + 1), [f"{p} {n}" for p, n in enumerate(phase_names, 1)])
    ax.set_ylabel(f"δ {_QUANTITY[table]}, %")
    ax.set_title(f"Table {table}: deviation of the rigid loads from the lumped mass, nominal and ranges")
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return _save(fig, path)


def draw_tornado(path: Path, rows: list[dict], *, machine: Machine, masses, reference: str) -> Path:
    """One panel per rigid model (the variants of ``machine`` other than ``reference``): δ(E_max) at −20 %
    and +20 % of each parameter at ``masses[0]``, largest swing on top."""
    rigid = [v for v in machine.variants if v != reference]
    fig, axes = plt.subplots(1, len(rigid), figsize=(6 * len(rigid), 0.35 * max(6, len(rows) / len(rigid)) + 1.5),
                             squeeze=False)
    for ax, v in zip(axes[0], rigid):
        mine = [r for r in rows if r["variant"] == v][::-1]  # largest swing at the top
        for y, r in enumerate(mine):
            nom = r["delta_nominal"]
            ax.barh(y, r["delta_low"] - nom, left=nom, color="tab:blue", height=0.7,
                    label="−20 %" if y == 0 else None)
            ax.barh(y, r["delta_high"] - nom, left=nom, color="tab:orange", height=0.7,
                    label="+20 %" if y == 0 else None)
        ax.set_yticks(range(len(mine)), [f"{r['parameter']} (phase {r['phase']})" for r in mine], fontsize=8)
        ax.axvline(0.0, color="grey", lw=0.8)
        ax.set_xlabel("δ E_max, % (in the phase where the parameter moves it most)")
        ax.set_title(f"{v}, {masses[0]:g} kg")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)
