"""`cranegen fmu`: bad input is one line on stderr and exit code 2 (before anything is compiled)."""

from __future__ import annotations

import pytest

from cranegen import cli


@pytest.mark.parametrize("argv,message", [
    (["fmu", "bix", "-o", "{tmp}/x.fmu"], "unknown variant 'bix'; did you mean 'box'?"),
    (["fmu", "box"], "the following arguments are required: -o/--out"),
    (["fmu", "box", "-o", "{tmp}/x.zip"], "an FMU file name ends in .fmu"),
    (["fmu", "box", "-o", "{tmp}/folder.fmu"], "is a folder; -o names the .fmu file"),
    (["fmu", "box", "-o", "{tmp}/file/x.fmu"], "is a file, not a folder"),
    (["fmu", "box", "--model", "{tmp}/missing.toml", "-o", "{tmp}/x.fmu"], "missing.toml' does not exist"),
    (["fmu", "box", "--model", "{tmp}/m.toml", "--generated", "{tmp}", "-o", "{tmp}/x.fmu"],
     "give --model FILE or --generated DIR, not both"),
    (["fmu", "box", "--model", "{tmp}/bad.toml", "-o", "{tmp}/x.fmu"], "bad.toml"),
])
def test_bad_input_exits_2(argv, message, tmp_path, capsys):
    (tmp_path / "folder.fmu").mkdir()
    (tmp_path / "file").write_text("not a folder")
    (tmp_path / "bad.toml").write_text("this is [ not toml")
    code = cli.main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2, err
    assert message in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.fmu").exists()


def test_lumped_fmu_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "sub" / "lumped.fmu"
    assert cli.main(["fmu", "lumped", "-o", str(out), "--json"]) == 0
    import json

    info = json.loads(capsys.readouterr().out)
    assert out.is_file() and info["bytes"] == out.stat().st_size and info["variables"] > 100
