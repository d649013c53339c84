"""A scenario's gust series (``[wind] gusts = "file.csv"``, :mod:`cranegen.study.cycle.gusts`).

* Bad files end in exit 2 and one line through ``cranegen simulate`` that
  names the CSV file, the row and what is allowed — before anything is run
  or written (the file is read when the scenario is; the paper's crane has no
  windy load, but the file is checked first).
* The pieces the runtime steps are the series' linear interpolant: at every
  time of a run, ``U₀ + U̇ (t − t₀)`` of the piece holding it equals
  ``numpy.interp`` of the samples (held before the first and after the last).
* The path is relative to the scenario file, not to the working folder.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from cranegen import cli
from cranegen.study.cycle.gusts import gust_pieces, read_gusts
from cranegen.study.cycle.scenario import load_scenario
from cranegen.study.cycle.machine import builtin_machine

GOOD = "time_s,speed_m_s,direction_deg\n0.0,8.0,90\n2.0,14.0,95\n2.5,9.0,90\n"

BAD = {
    "missing file": (None, ["gust file not found", "time_s, speed_m_s, direction_deg"]),
    "no speed column": ("time_s,direction_deg\n0,90\n", ["row 1", "no column 'speed_m_s'", "allowed columns"]),
    "no time column": ("t,speed_m_s\n0,9\n", ["row 1", "no column 'time_s'"]),
    "unknown column": ("time_s,speed_m_s,gustiness\n0,9,1\n", ["row 1", "unknown column 'gustiness'"]),
    "not a number": ("time_s,speed_m_s\n0,9\n1,fast\n", ["row 3", "speed_m_s = 'fast' is not a number",
                                                          "m/s, finite, >= 0"]),
    "empty cell": ("time_s,speed_m_s\n0,\n", ["row 2", "speed_m_s = '' is not a number"]),
    "NaN": ("time_s,speed_m_s\n0,9\n1,nan\n", ["row 3", "speed_m_s = nan is not finite"]),
    "infinite time": ("time_s,speed_m_s\n0,9\ninf,9\n", ["row 3", "time_s = inf is not finite"]),
    "negative speed": ("time_s,speed_m_s\n0,9\n1,-2\n", ["row 3", "speed_m_s = -2 is negative"]),
    "unsorted times": ("time_s,speed_m_s\n0,9\n2,9\n1,9\n", ["row 4", "time_s = 1 is not after the row before",
                                                              "strictly increasing"]),
    "repeated time": ("time_s,speed_m_s\n0,9\n1,9\n1,12\n", ["row 4", "time_s = 1 is not after",
                                                             "none repeated"]),
    "wrong row length": ("time_s,speed_m_s\n0,9,3\n", ["row 2", "3 values for 2 columns"]),
    "no samples": ("time_s,speed_m_s\n", ["no samples"]),
    "off the grid": ("time_s,speed_m_s\n0,9\n1.0005,9\n", ["row 3", "not on the recording grid",
                                                           "record_interval_s = 0.001"]),
}


def _run(capsys, tmp_path, wind: str, csv_text: str | None):
    if csv_text is not None:
        (tmp_path / "data").mkdir()
        (tmp_path / "data" / "gusts.csv").write_text(csv_text)
    path = tmp_path / "gusty.toml"
    path.write_text(textwrap.dedent(wind))
    code = cli.main(["simulate", "lumped", "--scenario", str(path), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    return code, err


@pytest.mark.parametrize("csv_text, fragments", list(BAD.values()), ids=list(BAD))
def test_bad_gust_file(capsys, tmp_path, csv_text, fragments):
    code, err = _run(capsys, tmp_path, '[wind]\ngusts = "data/gusts.csv"\n', csv_text)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert str(tmp_path / "data" / "gusts.csv") in lines[0], lines[0]  # relative to the scenario file
    for f in fragments:
        assert f in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("wind, fragments", [
    ('[wind]\ngusts = "data/gusts.csv"\nspeed_m_s = 3.0\n', ["wind.speed_m_s and wind.gusts are both given"]),
    ('[wind]\ngusts = "data/gusts.csv"\ndirection_deg = 10.0\n', ["wind.direction_deg is given", "one of them"]),
    ('[wind]\ngusts = 3\n', ["wind.gusts = 3 is not a file name"]),
], ids=["speed and gusts", "two directions", "not a name"])
def test_bad_gust_section(capsys, tmp_path, wind, fragments):
    code, err = _run(capsys, tmp_path, wind, GOOD)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(tmp_path / "gusty.toml") in lines[0], err
    for f in fragments:
        assert f in lines[0], lines[0]


def test_good_file_reaches_the_variant_check(capsys, tmp_path):
    # a good series on the paper's crane (no windy load): the run is refused by the wind check, not the file
    code, err = _run(capsys, tmp_path, '[wind]\ngusts = "data/gusts.csv"\n', GOOD)
    assert code == 2 and "has no wind" in err, err


def test_pieces_are_the_linear_interpolant(tmp_path):
    (tmp_path / "g.csv").write_text("time_s,speed_m_s,direction_deg\n-0.5,4.0,0\n0.25,10.0,30\n0.4,10.0,-20\n"
                                    "0.9,1.0,45\n")
    rec, t_end = 1e-3, 1.5
    series = read_gusts(tmp_path / "g.csv", record_interval=rec, t_end=t_end)
    pieces = gust_pieces(series, rec, t_end)
    assert [k for k, _ in pieces] == [0, 250, 400, 900]
    starts = [k * rec for k, _ in pieces] + [t_end]
    t = np.linspace(0.0, t_end, 3001)
    U_want = np.interp(t, series.time, series.speed)  # held outside the samples
    th_want = np.interp(t, series.time, np.radians([0, 30, -20, 45]))
    for (k, w), a, b in zip(pieces, starts, starts[1:]):
        inside = (t >= a) & (t <= b)
        U = w["wind_speed"] + w["wind_speed_rate"] * (t[inside] - w["wind_time"])
        th = w["wind_direction"] + w["wind_direction_rate"] * (t[inside] - w["wind_time"])
        assert w["wind_time"] == a
        assert np.max(np.abs(U - U_want[inside])) <= 1e-12 * 14
        assert np.max(np.abs(th - th_want[inside])) <= 1e-12
    assert pieces[-1][1]["wind_speed_rate"] == 0.0 and pieces[-1][1]["wind_speed"] == 1.0  # held after the last
    # the first piece starts between samples: at t = 0 the wind is 4 + 6 * 0.5/0.75 m/s
    assert pieces[0][1]["wind_speed"] == pytest.approx(8.0, rel=1e-15)


def test_direction_from_the_section_without_a_column(tmp_path):
    (tmp_path / "g.csv").write_text("time_s,speed_m_s\n0,5\n1,7\n")
    (tmp_path / "s.toml").write_text('[wind]\ngusts = "g.csv"\ndirection_deg = 90\n')
    sc = load_scenario(tmp_path / "s.toml", builtin_machine())
    over = sc.parameter_overrides()
    assert over["wind_direction"] == math.radians(90) and over["wind_speed"] == 5.0
    assert over["wind_speed_rate"] == pytest.approx(2.0, rel=1e-15) and over["wind_direction_rate"] == 0.0
