"""The files of one run: ``timeseries.csv``, ``timeseries.npz`` and ``summary.json``.

Columns: ``t``, the coordinates ``q``, their rates ``q̇`` and every recorded
output, each with its unit in the CSV header (``name [unit]``).  Every file
is written atomically (:mod:`cranegen.io`), so an interrupted write never
leaves half a file; ``summary.json`` is strict JSON (NaN becomes null).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io import write_atomic, write_json, writable_dir
from .simulation import CycleRun


def columns(run: CycleRun) -> tuple[list[str], list[str], np.ndarray]:
    """``(names, units, data)`` of the time series, one row per recorded sample."""
    n = len(run.coordinate_units)
    names = ["t"] + run.state_names[:2 * n] + run.output_names
    units = ["s"] + run.coordinate_units + [u + "/s" for u in run.coordinate_units] + run.output_units
    data = np.column_stack([run.t, run.X[:, :2 * n], run.Y])
    return names, units, data


def write_npz(path: str | Path, names: list[str], units: list[str], data: np.ndarray) -> Path:
    """Time series (:func:`columns`) as ``numpy.savez_compressed`` arrays ``data``, ``names``, ``units``, atomically."""
    def save(tmp):
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, data=data, names=np.array(names), units=np.array(units))

    return write_atomic(path, save)


def summary(run: CycleRun) -> dict:
    """What a person (or a script) wants to know about a run, JSON-ready."""
    return {
        "variant": run.variant,
        "mass_kg": run.scenario.mass,
        "step_s": run.step,
        "record_interval_s": run.scenario.record_interval,
        "status": run.status.value,
        "complete": run.complete,
        "failure": run.failure,
        "simulated_s": float(run.t[-1]),
        "wall_time_s": run.wall_time,
        "backend": run.extra.get("backend"),
        "rk4_steps": run.extra.get("steps"),
        "statics": run.statics,
        "audit": run.audit(),
        "phases": run.indicators(),
        "scenario": run.scenario.data,
    }


def write_run(run: CycleRun, out_dir: str | Path) -> dict:
    """Write ``timeseries.csv``, ``timeseries.npz`` and ``summary.json`` into ``out_dir``; return the summary."""
    out_dir = writable_dir(Path(out_dir), "output folder")
    names, units, data = columns(run)
    header = ",".join(f"{n} [{u}]" for n, u in zip(names, units))
    write_atomic(out_dir / "timeseries.csv",
                 lambda p: np.savetxt(p, data, delimiter=",", header=header, comments="", fmt="%.10g"))
    write_npz(out_dir / "timeseries.npz", names, units, data)
    s = summary(run)
    write_json(out_dir / "summary.json", s)
    return s
