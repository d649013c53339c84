"""A gust time series for a scenario's ``[wind]``: a CSV of the wind speed (and direction) over time.

::

    [wind]
    gusts = "gusts.csv"     # relative to the scenario file
    direction_deg = 90.0    # when the file has no direction_deg column

``gusts.csv`` has a header and one sample a row::

    time_s,speed_m_s,direction_deg
    0.0,8.0,90
    2.0,14.0,95
    2.5,9.0,90

* ``time_s`` (s): finite, strictly increasing (no repeated times); the
  samples inside the run ``0 < t_i < t_end`` must lie on the recording grid
  (multiples of ``integration.record_interval_s``), so that every RK4 step
  lies inside one interval between samples;
* ``speed_m_s`` (m/s): finite, >= 0;
* ``direction_deg`` (optional; degrees about +z from +x, the direction the
  wind blows towards): finite.  Without the column the direction is the
  section's ``direction_deg`` (default 0).

The wind is the series' linear interpolant in time, speed and direction
each (the direction as written: 350 → 10 turns back through 180; write 370
for the short way).  Before the first sample the wind is the first sample's,
after the last the last's (held, not extrapolated).  Between two samples
``t_i < t < t_{i+1}``

    U(t) = U_i + (U_{i+1} − U_i) (t − t_i) / (t_{i+1} − t_i)    (m/s)

and the same for θ; the generated code takes it as an affine piece
``U₀ + U̇ (t − t₀)`` (:mod:`cranegen.codegen.wind`), so the RK4 stages see
the interpolant itself at their own times.  :func:`gust_pieces` gives the
runtime the pieces: the parameters of each, from the recording interval on
which it starts.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import UserError

COLUMNS = {"time_s": "s, finite, strictly increasing", "speed_m_s": "m/s, finite, >= 0",
           "direction_deg": "degrees, finite (optional column)"}
#: a sample inside the run this close to the recording grid (in units of the interval) is on it
GRID_TOLERANCE = 1e-9


@dataclass(frozen=True)
class GustSeries:
    """Samples of the wind: times (s), speeds (m/s), directions (rad; a constant column without the file's)."""

    time: np.ndarray
    speed: np.ndarray
    direction: np.ndarray
    source: str

    def at(self, t: float) -> tuple[float, float]:
        """``(U, θ)`` (m/s, rad) at time ``t`` (s): linear between samples, held outside them."""
        return float(np.interp(t, self.time, self.speed)), float(np.interp(t, self.time, self.direction))


def read_gusts(path: str | Path, direction_deg: float = 0.0, record_interval: float | None = None,
               t_end: float | None = None) -> GustSeries:
    """The gust series of CSV file ``path``, checked.

    Parameters
    ----------
    path : the CSV file (header ``time_s,speed_m_s[,direction_deg]``)
    direction_deg : the direction (degrees) of a file without a ``direction_deg`` column
    record_interval, t_end : the run's recording interval and end time (s); given, the
        samples inside ``(0, t_end)`` must be multiples of ``record_interval``

    Raises
    ------
    UserError
        One line naming the file, the row (the header is row 1) and what is
        allowed: a missing or unreadable file, a missing column, a value
        that is not a number, NaN or infinite, a negative speed, a time not
        after the one before it, a sample off the recording grid, no samples.
    """
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise UserError(f"{path}: gust file not found (allowed: a CSV file with columns "
                        f"{', '.join(COLUMNS)}, its path relative to the scenario file)") from None
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"{path}: cannot read the gust file ({err})") from None
    allowed = "; ".join(f"{k} ({v})" for k, v in COLUMNS.items())
    if not rows:
        raise UserError(f"{path}: the gust file is empty (allowed: a header row, then samples; columns {allowed})")
    header = [h.strip() for h in rows[0]]
    for name in ("time_s", "speed_m_s"):
        if name not in header:
            raise UserError(f"{path}: row 1: the gust file has no column {name!r} (got {', '.join(header)}; "
                            f"allowed columns: {allowed})")
    unknown = [h for h in header if h not in COLUMNS]
    if unknown:
        raise UserError(f"{path}: row 1: unknown column {unknown[0]!r} (allowed columns: {allowed})")
    cols = {name: header.index(name) for name in header}
    data = {name: [] for name in header}
    for r, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue  # a blank line (e.g. the last)
        if len(row) != len(header):
            raise UserError(f"{path}: row {r}: {len(row)} values for {len(header)} columns "
                            f"({', '.join(header)})")
        for name, c in cols.items():
            cell = row[c].strip()
            try:
                value = float(cell)
            except ValueError:
                raise UserError(f"{path}: row {r}: {name} = {cell!r} is not a number (allowed: "
                                f"{COLUMNS[name]})") from None
            if not math.isfinite(value):
                raise UserError(f"{path}: row {r}: {name} = {cell} is not finite (allowed: {COLUMNS[name]})")
            if name == "speed_m_s" and value < 0:
                raise UserError(f"{path}: row {r}: speed_m_s = {cell} is negative (allowed: {COLUMNS[name]})")
            if name == "time_s" and data["time_s"] and value <= data["time_s"][-1]:
                raise UserError(f"{path}: row {r}: time_s = {cell} is not after the row before "
                                f"({data['time_s'][-1]:g} s; allowed: times strictly increasing, none repeated)")
            data[name].append(value)
    if not data["time_s"]:
        raise UserError(f"{path}: the gust file has no samples (allowed: one row or more after the header)")
    t = np.array(data["time_s"])
    if record_interval is not None and t_end is not None:
        for r, ti in enumerate(t, start=2):
            k = ti / record_interval
            if 0 < ti < t_end and abs(k - round(k)) > GRID_TOLERANCE * max(1.0, abs(k)):
                raise UserError(f"{path}: row {r}: time_s = {ti:g} is not on the recording grid (allowed inside "
                                f"the run: multiples of integration.record_interval_s = {record_interval:g} s, so "
                                f"that no RK4 step straddles a sample)")
    direction = (np.radians(data["direction_deg"]) if "direction_deg" in data
                 else np.full(t.size, math.radians(direction_deg)))
    return GustSeries(t, np.array(data["speed_m_s"]), direction, str(path))


def gust_pieces(series: GustSeries, record_interval: float, t_end: float) -> list[tuple[int, dict]]:
    """The affine pieces of the interpolant over a run ``[0, t_end]``, as the generated code takes them.

    Returns
    -------
    list of (int, dict)
        ``(k, parameters)``: from recording interval ``k`` on (time ``k ·
        record_interval``) the wind is ``wind_speed + wind_speed_rate (t −
        wind_time)``, ``wind_direction + wind_direction_rate (t − wind_time)``
        (m/s, m/s², rad, rad/s, s) until the next piece.  The first piece
        starts at ``k = 0``; a piece starts at every sample inside the run.
        Before the first and after the last sample the rates are 0.
    """
    starts = [0] + [int(round(ti / record_interval)) for ti in series.time if 0 < ti < t_end]
    out = []
    for k in sorted(set(starts)):
        a = k * record_interval
        # the interval between samples that holds [a, next start): its slopes (0 outside the samples)
        i = int(np.searchsorted(series.time, a, side="right")) - 1
        if 0 <= i < series.time.size - 1:
            dt = series.time[i + 1] - series.time[i]
            rate = (series.speed[i + 1] - series.speed[i]) / dt
            turn = (series.direction[i + 1] - series.direction[i]) / dt
        else:
            rate = turn = 0.0
        U, th = series.at(a)
        out.append((k, {"wind_speed": U, "wind_direction": th, "wind_speed_rate": float(rate),
                        "wind_direction_rate": float(turn), "wind_time": a}))
    return out
