"""Bad one-sided supports and bad ``cranegen loadchart`` options: exit 2, one line naming what, where, what is allowed."""

from __future__ import annotations

import pytest

from tests.model.test_model_file_errors import GOOD, before, describe, run

FOOT = '[[supports]]\nname = "foot"\nbody = "link"\nposition = [0, 0, 0]\n'
PARAMS = 'k_pad = { default = 1e6, unit = "N/m", description = "pad" }\nc_pad = { default = 1e3, unit = "N*s/m", description = "pad" }\n'
OUTRIGGERS = "examples/models/paper-crane-outriggers.toml"


def _model(tmp_path, support: str):
    text = before(GOOD, "[sections]\n", "")
    text = text.replace('drive_law = {', PARAMS + 'drive_law = {', 1)
    text = before(text, "[loads.lumped]\n", FOOT + support + "\n")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("support, field, says", [
    ('contact = "one-way"\nstiffness = "k_pad"\ndamping = "c_pad"\n', "supports[0].contact",
     "unknown contact 'one-way' (allowed: two-sided, one-sided)"),
    ('contact = "one-sided"\nstiffness = ["k_pad", "k_pad", "k_pad"]\ndamping = "c_pad"\n', "supports[0].stiffness",
     "a one-sided support is vertical and friction-free: one parameter name"),
    ('contact = "one-sided"\nstiffness = "k_pda"\ndamping = "c_pad"\n', "supports[0].stiffness",
     "undefined parameter 'k_pda'"),
    ('contact = "one-sided"\nstiffness = "k_pad"\ndamping = 3.0\n', "supports[0].damping",
     "one parameter name K_z or C_z (N*s/m)"),
    ('contact = "two-sided"\nstiffness = "k_pad"\ndamping = "c_pad"\n', "supports[0].stiffness", "expected a list"),
    ('contact = 1\nstiffness = "k_pad"\ndamping = "c_pad"\n', "supports[0].contact", "unknown contact 1"),
])
def test_bad_pads(tmp_path, capsys, support, field, says):
    code, err = describe(capsys, _model(tmp_path, support))
    assert code == 2 and err.count("\n") == 1, err
    assert "bad.toml" in err and field in err and says in err, err


@pytest.mark.parametrize("argv, says", [
    (["--factor", "0.5"], "--factor: 0.5 is below 1 (allowed: a margin >= 1"),
    (["--slew", "a,b"], "--slew: 'a,b' is not a grid (allowed: START:STOP:COUNT"),
    (["--slew", "0:90:0"], "--slew: '0:90:0' is not a grid"),
    (["--telescope", "0:3:4"], "--telescope: 3 m is outside [0, 2.25] m"),
    (["--variant", "crate"], "--variant: unknown variant 'crate' (allowed: lumped, sphere, box)"),
    (["--slew", "0:400:2"], "--slew: 400 deg is outside [-360, 360] deg"),
])
def test_bad_loadchart_options(tmp_path, capsys, argv, says):
    code, err = run(capsys, ["loadchart", OUTRIGGERS, "-o", tmp_path / "lc", *argv])
    assert code == 2 and err.count("\n") == 1 and says in err, err


def test_loadchart_of_a_two_sided_model(tmp_path, capsys):
    code, err = run(capsys, ["loadchart", "examples/models/luffing-crane.toml", "-o", tmp_path / "lc", "--variant",
                             "lumped"])
    assert code == 2 and err.count("\n") == 1 and "has no parameter d4_start" in err, err
