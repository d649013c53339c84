"""``cranegen loadchart``: the static load chart of a machine on one-sided pads, written into a folder.

``loadchart.csv`` (one row per grid point: slewing angle, telescope, radius,
rated and tipping load, margin at the rated load), ``loadchart.png`` (rated
load against radius, one curve per slewing sector) and ``margin_polar.png``
(the margin of a reference load over slewing angle and radius).  Each point
is appended to ``points.jsonl`` as it is found, so an interrupted chart
resumes where it stopped (:func:`load_chart`).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from ...errors import UserError
from ...files import write_atomic
from .chart import Point, static_margin, static_point

CSV_COLUMNS = ("slew_deg", "telescope_m", "radius_m", "rated_kg", "tipping_kg", "margin_at_rated", "evaluations")


def load_chart(module, base_p, angles, telescopes, factor: float, out: Path, progress: bool = True) -> list[dict]:
    """Every grid point's static rated load (:func:`static_point`), resumed from ``out/points.jsonl``."""
    names = list(module.PARAMETERS)
    for needed in ("d1_start", "d4_start", "load_mass"):
        if needed not in names:
            raise UserError(f"loadchart: the model's variant {module.VARIANT} has no parameter {needed} "
                            f"(allowed: a machine with a slewing drive d1, a telescope drive d4 and a load_mass)")
    if "machine_weight_Fz" not in module.OUTPUTS:
        raise UserError(f"loadchart: the model {module.MODEL_NAME} has no one-sided supports "
                        f"(allowed: a model with contact = \"one-sided\" pads, docs/stability.md)")
    log = out / "points.jsonl"
    done = {}
    if log.exists():
        for line in log.read_text().splitlines():
            row = json.loads(line)
            if row.get("factor") == factor:
                done[(row["slew_deg"], row["telescope_m"])] = row
    grid = [Point(float(a), float(z)) for a in angles for z in telescopes]
    t0 = time.perf_counter()
    rows = []
    with log.open("a") as fh:
        for k, pt in enumerate(grid, 1):
            row = done.get((pt.slew_deg, pt.telescope_m))
            if row is None:
                row = static_point(module, base_p, pt, factor) | {"factor": factor}
                fh.write(json.dumps(row) + "\n")
                fh.flush()
            rows.append(row)
            if progress:
                print(f"loadchart: {k}/{len(grid)} points, {time.perf_counter() - t0:.0f} s "
                      f"(slew {pt.slew_deg:g} deg, telescope {pt.telescope_m:g} m: rated {row['rated_kg']:.0f} kg)",
                      file=sys.stderr)
    return rows


def write_csv(rows: list[dict], path: Path) -> Path:
    """``loadchart.csv``: :data:`CSV_COLUMNS`, one row per grid point."""
    lines = [",".join(CSV_COLUMNS)] + [",".join(f"{r[c]:.6g}" for c in CSV_COLUMNS) for r in rows]
    return write_atomic(path, lambda tmp: Path(tmp).write_text("\n".join(lines) + "\n"))


def polar_margins(module, base_p, rows: list[dict], mass: float) -> list[dict]:
    """The static margin of ``mass`` at every grid point (the polar plot's values)."""
    return [{"slew_deg": r["slew_deg"], "radius_m": r["radius_m"],
             "margin": static_margin(module, base_p, Point(r["slew_deg"], r["telescope_m"]), mass)[0]} for r in rows]


def plot(rows: list[dict], polar: list[dict], mass: float, factor: float, out: Path, title: str) -> list[Path]:
    """``loadchart.png`` and ``margin_polar.png`` (module docstring)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    angles = sorted({r["slew_deg"] for r in rows})
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for a in angles:
        rs = sorted((r for r in rows if r["slew_deg"] == a), key=lambda r: r["radius_m"])
        ax.plot([r["radius_m"] for r in rs], [r["rated_kg"] / 1e3 for r in rs], marker="o", ms=3, label=f"{a:g}°")
    ax.set_xlabel("radius r (m)")
    ax.set_ylabel(f"rated load (t), margin ≥ {factor:.4g}")
    ax.set_yscale("log")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(title="slewing ψ1", fontsize=7, ncol=2)
    files = [out / "loadchart.png"]
    fig.tight_layout()
    fig.savefig(files[0], dpi=120)
    plt.close(fig)
    fig = plt.figure(figsize=(6, 5.5))
    ax = fig.add_subplot(projection="polar")
    th = np.radians([p["slew_deg"] for p in polar])
    r = np.array([p["radius_m"] for p in polar])
    mu = np.array([min(p["margin"], 5.0) for p in polar])
    sc = ax.scatter(th, r, c=mu, cmap="RdYlGn", vmin=0.0, vmax=5.0, s=60)
    fig.colorbar(sc, ax=ax, label=f"static margin with {mass:g} kg (capped at 5)")
    ax.set_title(f"tipping margin, load {mass:g} kg; ψ1 = 0 along base x (rear)", fontsize=9)
    files.append(out / "margin_polar.png")
    fig.tight_layout()
    fig.savefig(files[1], dpi=120)
    plt.close(fig)
    return files
