"""A scenario's ``[wind]``: a steady wind on a load that declares one (its model's ``wind`` table).

::

    [wind]
    speed_m_s = 12.0        # U >= 0, m/s (horizontal)
    direction_deg = 90.0    # the direction the wind blows towards, degrees about +z from +x

It sets the runtime parameters ``wind_speed`` (m/s) and ``wind_direction``
(rad) that only a load with wind has; a run of a load without them is a
user error, not a calm run.
"""

from __future__ import annotations

import math

from ...errors import UserError

KEYS = {"speed_m_s": "m/s, >= 0", "direction_deg": "degrees, any finite angle"}
PARAMETERS = ("wind_speed", "wind_direction")


def validate_wind(table, where: str) -> dict:
    """``[wind]`` checked: a table of the keys above with finite values, the speed not negative."""
    if not isinstance(table, dict):
        raise UserError(f"{where}: [wind] must be a table of key = value lines, got {table!r}")
    out = {"speed_m_s": 0.0, "direction_deg": 0.0}
    for key, value in table.items():
        if key not in KEYS:
            raise UserError(f"{where}: unknown key wind.{key} (allowed in [wind]: "
                            + ", ".join(f"{k} ({u})" for k, u in KEYS.items()) + ")")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise UserError(f"{where}: wind.{key} = {value!r} is not a finite number (allowed: {KEYS[key]})")
        out[key] = float(value)
    if out["speed_m_s"] < 0:
        raise UserError(f"{where}: wind.speed_m_s = {out['speed_m_s']:g} (allowed: {KEYS['speed_m_s']})")
    return out


def wind_overrides(table: dict) -> dict:
    """The runtime parameters of a checked ``[wind]`` (SI)."""
    return {"wind_speed": table["speed_m_s"], "wind_direction": math.radians(table["direction_deg"])}


def check_variant_has_wind(parameter_names, variant: str, where: str) -> None:
    """A UserError if ``variant`` has no wind parameters (its model's load declares no wind)."""
    missing = [p for p in PARAMETERS if p not in parameter_names]
    if missing:
        raise UserError(f"{where}: [wind] is set but load variant {variant!r} has no wind (allowed: a load whose "
                        f"model declares wind = {{ drag = ..., box | sphere | area = ... }})")
