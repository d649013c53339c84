"""A scenario's ``[wind]``: checked like every other section, applied as the wind parameters of a windy load.

Bad ``[wind]`` tables end in exit 2 and one line through ``cranegen
simulate`` (the paper's crane: its loads have no wind, so a good table is a
user error too); a good table becomes ``wind_speed``/``wind_direction`` in SI.
"""

from __future__ import annotations

import math
import textwrap

import pytest

from cranegen import cli
from cranegen.errors import UserError
from cranegen.study.cycle.scenario import validate
from cranegen.study.cycle.wind import check_variant_has_wind
from cranegen.study.cycle.machine import builtin_machine


def _run(capsys, tmp_path, body: str):
    path = tmp_path / "windy.toml"
    path.write_text(textwrap.dedent(body))
    code = cli.main(["simulate", "lumped", "--scenario", str(path), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    return code, err, path


BAD = {
    "speed NaN": ("[wind]\nspeed_m_s = nan\n", ["wind.speed_m_s = nan is not a finite number"]),
    "speed negative": ("[wind]\nspeed_m_s = -3.0\n", ["wind.speed_m_s = -3 (allowed: m/s, >= 0)"]),
    "direction infinite": ("[wind]\ndirection_deg = inf\n", ["wind.direction_deg = inf is not a finite number"]),
    "speed a string": ("[wind]\nspeed_m_s = \"fast\"\n", ["wind.speed_m_s = 'fast' is not a finite number"]),
    "unknown key": ("[wind]\ngust = \"gusts.csv\"\n", ["unknown key wind.gust", "speed_m_s", "direction_deg"]),
    "not a table": ("wind = 3\n", ["[wind] must be a table"]),
    "a load without wind": ("[wind]\nspeed_m_s = 10.0\n", ["has no wind", "'lumped'"]),
}


@pytest.mark.parametrize("body, fragments", list(BAD.values()), ids=list(BAD))
def test_bad_wind(capsys, tmp_path, body, fragments):
    code, err, path = _run(capsys, tmp_path, body)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0], err
    for f in fragments:
        assert f in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_good_wind_sets_the_parameters():
    sc = validate({"wind": {"speed_m_s": 12, "direction_deg": 90}}, "test", builtin_machine())
    over = sc.parameter_overrides()
    assert over["wind_speed"] == 12.0 and over["wind_direction"] == pytest.approx(math.pi / 2, rel=1e-15)
    calm = validate({}, "test", builtin_machine()).parameter_overrides()
    assert "wind_speed" not in calm and "wind_direction" not in calm


def test_wind_needs_a_windy_variant():
    check_variant_has_wind(["load_mass", "wind_speed", "wind_direction"], "crate", "here")
    with pytest.raises(UserError, match="load variant 'box' has no wind"):
        check_variant_has_wind(["load_mass"], "box", "here")
