"""Bad ``[initial]`` sections (issue 20): exit code 2 and one line naming the file, the key and what is allowed.

Each file is checked by the real command line (``cranegen scenario --check``;
the last one by ``cranegen simulate``, which finds a closed loop's
coordinate only on the generated constraint Jacobian).
"""

from __future__ import annotations

import pytest

from cranegen import cli

CASES = {
    "unknown coordinate": ("[initial]\nlod_x = { offset = 0.1 }\n",
                           ["initial.lod_x: unknown coordinate 'lod_x'; did you mean 'load_x'?"]),
    "driven coordinate": ("[initial]\nz6 = { offset = 0.01 }\n",
                          ["initial.z6: coordinate 'z6' is prescribed by drive d2",
                           "change its stroke in [strokes] instead"]),
    "unknown key": ("[initial]\nload_x = { speed = 0.1 }\n",
                    ["initial.load_x.speed: unknown key", "(allowed: offset (m), velocity (m/s))"]),
    "offset that is not a number": ('[initial]\nload_x = { offset = "5 cm" }\n',
                                    ["initial.load_x.offset (m): expected a number, got str '5 cm'"]),
    "offset that is not finite": ("[initial]\nload_x = { offset = inf }\n",
                                  ["initial.load_x.offset (m): inf is not a finite number"]),
    "entry that is not a table": ("[initial]\nload_x = 0.1\n",
                                  ["initial.load_x: expected a table { offset = ..., velocity = ... } (m, m/s), got 0.1"]),
    "empty entry": ("[initial]\nload_x = {}\n", ["initial.load_x: expected a table"]),
    "section misspelled": ("[inital]\nload_x = { offset = 0.1 }\n",
                           ["unknown section [inital]; did you mean 'initial'?", "[drive_limits], [initial]"]),
}


def _one_line(err: str, path, fragments) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("cranegen: error: ") and str(path) in lines[0], lines[0]
    for f in fragments:
        assert f in lines[0], f"{f!r} not in {lines[0]!r}"


@pytest.mark.parametrize("text, fragments", list(CASES.values()), ids=list(CASES))
def test_bad_initial_section(tmp_path, capsys, text, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = cli.main(["scenario", "--check", str(path)])
    assert code == 2
    _one_line(capsys.readouterr().err, path, fragments)


@pytest.mark.slow
def test_a_closed_loops_coordinate_is_refused_by_the_run(tmp_path, capsys):
    path = tmp_path / "loop.toml"
    path.write_text("[initial]\npsi3 = { offset = 0.01 }\n")
    code = cli.main(["simulate", "lumped", "--scenario", str(path), "-o", str(tmp_path / "out"), "-q"])
    assert code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "initial.psi3: coordinate 'psi3' of lumped is held by the constraint loop" in err
    assert "allowed: coordinates no drive or closed loop involves: base_x" in err
