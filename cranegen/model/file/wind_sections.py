"""The model file's wind on a load: ``wind = { drag = C_d, box = [...] | sphere = r | area = A }``.

A load that declares ``wind`` gets seven runtime parameters of its own
(none of the other loads has them, so their generated code is unchanged):
``air_density`` (kg/m³, default 1.225), ``wind_speed`` (m/s, default 0: calm
until a scenario's ``[wind]`` sets it), ``wind_direction`` (rad, default 0:
the wind blows towards +x; measured about +z), ``drag_coefficient``
(the table's ``drag``), and the gust piece's ``wind_speed_rate`` (m/s²),
``wind_direction_rate`` (rad/s) and ``wind_time`` (s), all 0 by default
(a steady wind; the runtime sets them piece by piece from a scenario's gust
series).  The drag law is :class:`~.model.Wind`'s.
"""

from __future__ import annotations

from ..elements import Parameter, Wind
from .fields import FileContext

#: the shapes a wind table names, by the key that gives the shape's dimensions
WIND_SHAPES = {"box": 3, "sphere": 1, "area": 1}
WIND_PARAMETERS = ("air_density", "wind_speed", "wind_direction", "drag_coefficient", "wind_speed_rate",
                   "wind_direction_rate", "wind_time")


def wind_parameters(ctx: FileContext, entry: dict, field: str, taken) -> dict:
    """The wind's parameters of a load with a ``wind`` table (empty without one)."""
    if "wind" not in entry:
        return {}
    where = f"{field}.wind"
    table = ctx.keys(entry["wind"], where, ("drag",), tuple(WIND_SHAPES))
    shapes = [k for k in WIND_SHAPES if k in table]
    if len(shapes) != 1:
        ctx.fail(where, f"give exactly one of {', '.join(WIND_SHAPES)} (got {len(shapes)}): box = [edge x, "
                        f"y, z] in m, sphere = radius in m, area = the area in m^2 of a lumped load")
    drag = float(ctx.number(table["drag"], f"{where}.drag", positive=True))
    for name in WIND_PARAMETERS:
        if name in taken:
            ctx.fail(where, f"a load with wind has parameter {name!r} of its own; the machine or the load "
                            f"already has one (allowed: another name for that one)")
    return {
        "air_density": Parameter("air_density", 1.225, "kg/m^3", "density of the air"),
        "wind_speed": Parameter("wind_speed", 0.0, "m/s", "wind speed U (horizontal); 0: calm"),
        "wind_direction": Parameter("wind_direction", 0.0, "rad",
                                    "direction the wind blows towards, about +z from +x"),
        "drag_coefficient": Parameter("drag_coefficient", drag, "-", "drag coefficient C_d of the load"),
        # a gust series is stepped as affine pieces U0 + U'(t - t0), theta0 + theta'(t - t0)
        "wind_speed_rate": Parameter("wind_speed_rate", 0.0, "m/s^2",
                                     "rate of change of the wind speed from wind_time on; 0: steady"),
        "wind_direction_rate": Parameter("wind_direction_rate", 0.0, "rad/s",
                                         "rate of change of the wind direction from wind_time on; 0: steady"),
        "wind_time": Parameter("wind_time", 0.0, "s", "time at which the wind is wind_speed, wind_direction"),
    }


def read_wind(ctx: FileContext, entry: dict, field: str, names, values: dict) -> Wind | None:
    """The load's :class:`Wind` (None without a ``wind`` table); dimensions > 0 at the defaults."""
    if "wind" not in entry:
        return None
    table = entry["wind"]
    (shape,) = [k for k in WIND_SHAPES if k in table]
    where = f"{field}.wind.{shape}"
    raw = table[shape]
    raw = ctx.array(raw, where, 3) if shape == "box" else [raw]
    dims = []
    for k, v in enumerate(raw):
        at = f"{where}[{k}]" if shape == "box" else where
        v = ctx.expression(v, at, names)
        if not ctx.value(v, values, at) > 0:
            ctx.fail(at, f"{v!r} is not > 0 at the parameter defaults (allowed: a length in m or an "
                         f"area in m^2, > 0)")
        dims.append(v)
    return Wind("lumped" if shape == "area" else shape, tuple(dims))
