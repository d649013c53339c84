"""The files of one run: ``timeseries.csv``, ``timeseries.npz`` and ``summary.json``.

Columns: ``t``, the coordinates ``q``, their rates ``q̇`` and every recorded
output, each with its unit in the CSV header (``name [unit]``).  Every file
is written atomically (:mod:`cranegen.files`), so an interrupted write never
leaves half a file; ``summary.json`` is strict JSON (NaN becomes null).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from ...files import write_atomic, write_json, writable_dir
from .simulation import CycleRun
from .stability import has_pads, margins, stability_summary


def phase_numbers(t: np.ndarray, windows: list[tuple[str, float, float]]) -> np.ndarray:
    """The phase of every sample: its number 1, 2, … in the cycle's order while in its window ``[start, end)``, 0 at rest.

    The last phase's end belongs to it, as in the indicators (a window holds its end sample).
    """
    out = np.zeros(len(t))
    for k, (_name, a, b) in enumerate(windows, 1):
        inside = (t >= a - 1e-9) & ((t < b - 1e-9) if k < len(windows) else (t <= b + 1e-9))
        out[inside & (out == 0)] = k
    return out


def columns(run: CycleRun) -> tuple[list[str], list[str], np.ndarray]:
    """``(names, units, data)`` of the time series, one row per recorded sample.

    ``t``, the coordinates and their rates, every recorded output, and last
    ``phase`` (:func:`phase_numbers`; docs/outputs.md lists every column).
    """
    n = len(run.coordinate_units)
    names = ["t"] + run.state_names[:2 * n] + run.output_names + ["phase"]
    units = ["s"] + run.coordinate_units + [u + "/s" for u in run.coordinate_units] + run.output_units + ["-"]
    data = np.column_stack([run.t, run.X[:, :2 * n], run.Y, phase_numbers(run.t, run.scenario.windows)])
    if has_pads(run.output_names):  # a machine on one-sided pads: its tipping margin too
        mu = margins(run.output_names, run.Y)["margin"]
        names, units = names + ["stability_margin"], units + ["-"]
        data = np.column_stack([data, np.where(np.isfinite(mu), mu, np.nan)])
    return names, units, data


def write_npz(path: str | Path, names: list[str], units: list[str], data: np.ndarray,
              compress: bool = True) -> Path:
    """Time series (:func:`columns`) as an ``.npz`` of ``data``, ``names``, ``units``, atomically.

    The archive is what ``numpy.savez_compressed`` (``compress``) or
    ``numpy.savez`` writes (``np.load`` reads either), deflated at level 1
    instead of 6: half the time (0.18 s against 0.31 s for a cycle's
    16,669 × 70 samples) for a file 0.6 % larger.  Doubles compress little
    (6.3 MB against 9.3 MB), so a run that writes the CSV beside it stores
    the arrays as they are (0.04 s); a sweep's time series, the only copy
    and one file per run, are compressed.
    """
    arrays = {"data": data, "names": np.array(names), "units": np.array(units)}
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED

    def save(tmp):
        with zipfile.ZipFile(tmp, "w", compression=method, compresslevel=1 if compress else None) as archive:
            for key, array in arrays.items():
                with archive.open(f"{key}.npy", "w", force_zip64=True) as fh:
                    np.lib.format.write_array(fh, np.asanyarray(array), allow_pickle=False)

    return write_atomic(path, save)


def write_csv(path: str | Path, names: list[str], units: list[str], data: np.ndarray) -> Path:
    """Time series (:func:`columns`) as CSV, a header row ``name [unit]``, atomically.

    Written by pyarrow's CSV writer (C++), every number in its shortest form
    that reads back to the same double: lossless, and in half the time of
    ``numpy.savetxt`` at ten digits.
    """
    import pyarrow as pa
    from pyarrow import csv

    table = pa.table({f"{n} [{u}]": data[:, k] for k, (n, u) in enumerate(zip(names, units))})
    return write_atomic(path, lambda tmp: csv.write_csv(table, tmp))


def summary(run: CycleRun) -> dict:
    """What a person (or a script) wants to know about a run, JSON-ready."""
    from ... import __version__

    return {
        "model": run.extra.get("model"),
        "cranegen_version": __version__,
        "variant": run.variant,
        "mass_kg": run.scenario.mass_of(run.variant),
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
        # pad forces, lift-off and the tipping margin: only a model with one-sided supports records them
        **({"stability": st} if (st := stability_summary(run.t, run.output_names, run.Y)) is not None else {}),
        "scenario": run.scenario.data,
        "parameters": run.extra.get("parameters"),
    }


#: the time-series files a run can keep (``--keep``); none with ``--no-timeseries``
TIMESERIES_FORMATS = ("csv", "npz")


def write_run(run: CycleRun, out_dir: str | Path, keep: tuple[str, ...] = TIMESERIES_FORMATS) -> dict:
    """Write ``summary.json`` and the time series in the formats ``keep`` into ``out_dir``; return the summary.

    A cycle's CSV is about 20 MB and its npz 10 MB: ``keep=("npz",)`` writes
    a third of that, ``keep=()`` only the summary (the report's tables and
    figures do not read the files back).
    """
    out_dir = writable_dir(Path(out_dir), "output folder")
    names, units, data = columns(run)
    if "csv" in keep:
        write_csv(out_dir / "timeseries.csv", names, units, data)
    if "npz" in keep:  # beside the CSV the arrays are stored as they are (it holds them too)
        write_npz(out_dir / "timeseries.npz", names, units, data, compress="csv" not in keep)
    s = summary(run)
    write_json(out_dir / "summary.json", s)
    return s
