"""``cranegen loadchart``: the static or dynamic load chart of a machine on one-sided pads, written into a folder.

``loadchart.csv`` (one row per grid point: slewing angle, telescope, radius,
rated and tipping load, margin at the rated load), ``loadchart.png`` (rated
load against radius, one curve per slewing sector) and ``margin_polar.png``
(the static margin of a reference load over slewing angle and radius); a
dynamic chart's are ``loadchart-<phase>.*``.  Every evaluation goes to
``evaluations.jsonl`` and every finished point to ``points.jsonl`` as they
are found, so an interrupted chart resumes where it stopped (:func:`load_chart`).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ...errors import UserError
from ...files import write_atomic
from .chart import Point, point_search, static_margin

CSV_COLUMNS = ("slew_deg", "telescope_m", "radius_m", "rated_kg", "tipping_kg", "margin_at_rated", "evaluations")


def load_chart(module, base_p, angles, telescopes, factor: float, out: Path, progress: bool = True,
               motion=None, client=None, package: str | None = None) -> list[dict]:
    """Every grid point's rated load, static (``motion`` None) or through ``motion`` (:mod:`.motion`).

    The points' bisections run together, one round of runs at a time
    (:mod:`.rounds`): on ``client`` (a dask client, the machine's ``package``
    folder loaded in its workers) or, without one, in this process.  A point
    already in ``out/points.jsonl`` for the same mode, factor and model is
    taken from there; evaluations already in ``out/evaluations.jsonl`` are
    replayed.  Rows in grid order.
    """
    from .rounds import dask_evaluator, fingerprint, local_evaluator, mode_of, run_rounds, say

    names = list(module.PARAMETERS)
    for needed in ("d1_start", "d4_start", "load_mass"):
        if needed not in names:
            raise UserError(f"loadchart: the model's variant {module.VARIANT} has no parameter {needed} "
                            f"(allowed: a machine with a slewing drive d1, a telescope drive d4 and a load_mass)")
    if "machine_weight_Fz" not in module.OUTPUTS:
        raise UserError(f"loadchart: the model {module.MODEL_NAME} has no one-sided supports "
                        f"(allowed: a model with contact = \"one-sided\" pads, docs/stability.md)")
    tag = {"mode": mode_of(motion), "fingerprint": fingerprint(module, base_p, motion)}
    log = out / "points.jsonl"
    done = {}
    for row in _rows(log):
        if row.get("factor") == factor and row.get("mode", "static") == tag["mode"] \
                and row.get("fingerprint") == tag["fingerprint"]:
            done[(row["slew_deg"], row["telescope_m"])] = row
    grid = [Point(float(a), float(z)) for a in angles for z in telescopes]
    todo = {pt: point_search(factor) for pt in grid if (pt.slew_deg, pt.telescope_m) not in done}
    if todo:
        many = (dask_evaluator(client, package, module.VARIANT, base_p, motion) if client is not None
                else local_evaluator(module, base_p, motion))
        t0 = time.perf_counter()
        got = run_rounds(todo, out / "evaluations.jsonl", tag, many, log=say if progress else None)
        rows = [{"slew_deg": pt.slew_deg, "telescope_m": pt.telescope_m} | res | tag | {"factor": factor}
                for pt, res in got["results"].items()]
        with log.open("a") as fh:
            fh.write("".join(json.dumps(r) + "\n" for r in rows))
        for r in rows:
            done[(r["slew_deg"], r["telescope_m"])] = r
        if progress:
            say(f"loadchart: {len(todo)} points in {got['rounds']} rounds of {got['runs']} runs, "
                f"{time.perf_counter() - t0:.0f} s")
    return [done[(pt.slew_deg, pt.telescope_m)] for pt in grid]


def _rows(path: Path) -> list[dict]:
    from .rounds import _read_jsonl

    return _read_jsonl(path)


def write_csv(rows: list[dict], path: Path) -> Path:
    """``loadchart.csv``: :data:`CSV_COLUMNS`, one row per grid point."""
    lines = [",".join(CSV_COLUMNS)] + [",".join(f"{r[c]:.6g}" for c in CSV_COLUMNS) for r in rows]
    return write_atomic(path, lambda tmp: Path(tmp).write_text("\n".join(lines) + "\n"))


def polar_margins(module, base_p, rows: list[dict], mass: float) -> list[dict]:
    """The static margin of ``mass`` at every grid point (the polar plot's values)."""
    return [{"slew_deg": r["slew_deg"], "radius_m": r["radius_m"],
             "margin": static_margin(module, base_p, Point(r["slew_deg"], r["telescope_m"]), mass)[0]} for r in rows]


def plot(rows: list[dict], polar: list[dict], mass: float, factor: float, out: Path, title: str,
         stem: str = "loadchart") -> list[Path]:
    """``<stem>.png`` and ``margin_polar<rest of stem>.png`` (module docstring; the polar plot is the static margin)."""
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
    files = [out / f"{stem}.png"]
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
    files.append(out / f"{stem.replace('loadchart', 'margin_polar', 1)}.png")
    fig.tight_layout()
    fig.savefig(files[1], dpi=120)
    plt.close(fig)
    return files
