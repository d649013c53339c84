"""A scenario's ``[wind]``: a steady wind, or a gust time series, on a load that declares wind.

::

    [wind]
    speed_m_s = 12.0        # U >= 0, m/s (horizontal)
    direction_deg = 90.0    # the direction the wind blows towards, degrees about +z from +x

or, for a wind that changes in time, ``gusts = "file.csv"`` (relative to the
scenario file; columns ``time_s, speed_m_s[, direction_deg]``, read and
checked by :mod:`.gusts`) in place of ``speed_m_s``; ``direction_deg`` then
gives the direction of a file without a direction column.

It sets the runtime parameters ``wind_speed`` (m/s) and ``wind_direction``
(rad) that only a load with wind has (a gust series: those of its first
piece, and the runtime steps the later pieces, :func:`gust_schedule`); a run
of a load without them is a user error, not a calm run.
"""

from __future__ import annotations

import math

from ...errors import UserError
from .gusts import gust_pieces, read_gusts

KEYS = {"speed_m_s": "m/s, >= 0", "direction_deg": "degrees, any finite angle",
        "gusts": "a CSV file time_s, speed_m_s[, direction_deg], relative to the scenario file"}
PARAMETERS = ("wind_speed", "wind_direction")


def validate_wind(table, where: str, record_interval: float | None = None, t_end: float | None = None) -> dict:
    """``[wind]`` checked: a table of the keys above with finite values, the speed not negative.

    A ``gusts`` file (its path already made relative to the scenario file's
    folder by :func:`resolve_gusts`) is read and checked against the run's
    recording interval and end time (s), and may not come with
    ``speed_m_s`` (the file gives the speed), nor with ``direction_deg`` if
    the file has a direction column.
    """
    if not isinstance(table, dict):
        raise UserError(f"{where}: [wind] must be a table of key = value lines, got {table!r}")
    out = {"speed_m_s": 0.0, "direction_deg": 0.0}
    for key, value in table.items():
        if key not in KEYS:
            raise UserError(f"{where}: unknown key wind.{key} (allowed in [wind]: "
                            + ", ".join(f"{k} ({u})" for k, u in KEYS.items()) + ")")
        if key == "gusts":
            if not isinstance(value, str) or not value:
                raise UserError(f"{where}: wind.gusts = {value!r} is not a file name (allowed: {KEYS['gusts']})")
            out["gusts"] = value
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise UserError(f"{where}: wind.{key} = {value!r} is not a finite number (allowed: {KEYS[key]})")
        out[key] = float(value)
    if out["speed_m_s"] < 0:
        raise UserError(f"{where}: wind.speed_m_s = {out['speed_m_s']:g} (allowed: {KEYS['speed_m_s']})")
    if "gusts" in out:
        if "speed_m_s" in table:
            raise UserError(f"{where}: wind.speed_m_s and wind.gusts are both given (allowed: one of them; "
                            f"the gust file gives the speed over time)")
        series = read_gusts(out["gusts"], out["direction_deg"], record_interval, t_end)
        if "direction_deg" in table and _has_direction_column(out["gusts"]):
            raise UserError(f"{where}: wind.direction_deg is given and {series.source} has a direction_deg "
                            f"column (allowed: one of them)")
        # only the keys given: the section written back (a run's scenario.toml) reads as it was
        del out["speed_m_s"]
        if "direction_deg" not in table:
            del out["direction_deg"]
    return out


def _has_direction_column(path: str) -> bool:
    with open(path, newline="") as fh:
        return "direction_deg" in [h.strip() for h in fh.readline().split(",")]


def resolve_gusts(data: dict, scenario_path) -> None:
    """Make a relative ``wind.gusts`` of scenario file data relative to the scenario file's folder (in place)."""
    from pathlib import Path

    wind = data.get("wind")
    if isinstance(wind, dict) and isinstance(wind.get("gusts"), str) and wind["gusts"]:
        gusts = Path(wind["gusts"])
        if not gusts.is_absolute():
            wind["gusts"] = str(Path(scenario_path).parent / gusts)


def wind_overrides(table: dict, record_interval: float | None = None, t_end: float | None = None) -> dict:
    """The runtime parameters of a checked ``[wind]`` (SI): the steady wind, or a gust series' first piece."""
    if "gusts" in table:
        return gust_schedule(table, record_interval, t_end)[0][1]
    return {"wind_speed": table["speed_m_s"], "wind_direction": math.radians(table["direction_deg"])}


def gust_schedule(table: dict, record_interval: float, t_end: float) -> list[tuple[int, dict]]:
    """The pieces ``(first recording interval, wind parameters)`` of a checked ``[wind]`` with ``gusts``."""
    series = read_gusts(table["gusts"], table.get("direction_deg", 0.0), record_interval, t_end)
    return gust_pieces(series, record_interval, t_end)


def check_variant_has_wind(parameter_names, variant: str, where: str) -> None:
    """A UserError if ``variant`` has no wind parameters (its model's load declares no wind)."""
    missing = [p for p in PARAMETERS if p not in parameter_names]
    if missing:
        raise UserError(f"{where}: [wind] is set but load variant {variant!r} has no wind (allowed: a load whose "
                        f"model declares wind = {{ drag = ..., box | sphere | area = ... }})")
