"""Model files: built into packages anywhere, loaded, checked, composed; geometry as runtime parameters.

The paper's crane ships as ``cranegen/model/models/paper-crane.toml``; that
its build equals the committed ``generated/`` byte for byte is
``tests/codegen/test_reproducible.py``.  Here a small machine of our own
(``tests/model/models/slewing-arm.toml``: a post, an arm slewing about z, a
lumped load) and a file that composes a ball onto it
(``slewing-arm-ball.toml``, ``extends = "slewing-arm.toml"``) go through the
whole path a user takes.  Bad model files are ``test_model_file_errors.py``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cranegen
from cranegen.cli import main
from cranegen.model.file.reader import builtin_path, build_model, read_model_file

MODELS = Path(__file__).resolve().parent / "models"
ARM = MODELS / "slewing-arm.toml"
ARM_BALL = MODELS / "slewing-arm-ball.toml"


def _cli(*argv, env=None, cwd=None):
    return subprocess.run([sys.executable, "-m", "cranegen", *argv], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, cwd=cwd, timeout=600)


@pytest.fixture(scope="module")
def arm_ball_package(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("arm-ball")
    assert main(["build", "--model", str(ARM_BALL), "-o", str(out), "-q"]) == 0
    return out


def test_the_calibrated_paper_crane_is_the_default_model_file():
    mf = read_model_file()
    assert mf.name == "paper-crane-calibrated" and mf.variants == ("lumped", "sphere", "box")
    assert read_model_file(builtin_path("paper-crane")).name == "paper-crane"  # the nominal one, by name
    box = mf.model("box")
    assert len(box.coordinates) == 20 and len(box.ropes) == 4 and box.load_body == "load"
    assert build_model("lumped") == mf.model("lumped")


def test_extension_adds_its_loads_after_the_machines():
    mf = read_model_file(ARM_BALL)
    assert mf.variants == ("lumped", "ball")
    ball = mf.model("ball")
    assert ball.load_body == "ball" and ball.neutral_coordinates == ("ball_psi",)
    assert [b.name for b in ball.bodies] == ["arm", "ball"]
    # the machine is the base file's, unchanged
    import dataclasses

    assert mf.model("lumped") == dataclasses.replace(read_model_file(ARM).model("lumped"), name="slewing-arm-ball")


def test_package_carries_its_model_files_and_checks_itself(arm_ball_package, capsys):
    files = sorted(p.name for p in arm_ball_package.iterdir() if p.is_file())
    suffixes = ("", "_inspect", "_statics", "_driven", "_adjoint", "_batch")
    units = [f"{v}{suffix}.c" for v in ("ball", "lumped") for suffix in suffixes]
    assert files == sorted(["__init__.py", "ball.py", "lumped.py", "model.toml", "slewing-arm.toml", *units])
    assert (arm_ball_package / "model.toml").read_bytes() == ARM_BALL.read_bytes()
    # rebuilt and checked from the package alone: its model.toml extends its sibling copy
    capsys.readouterr()
    assert main(["build", "--check", "--model", str(arm_ball_package / "model.toml"),
                 "-o", str(arm_ball_package)]) == 0
    assert "up to date" in capsys.readouterr().out


def test_check_finds_an_edited_package(tmp_path, capsys):
    out = tmp_path / "pkg"
    assert main(["build", "--model", str(ARM), "-o", str(out), "-q"]) == 0
    assert main(["build", "--check", "--model", str(ARM), "-o", str(out), "-q"]) == 0
    with open(out / "lumped.c", "a") as f:
        f.write("/* edited */\n")
    (out / "model.toml").unlink()
    capsys.readouterr()
    assert main(["build", "--check", "--model", str(ARM), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "lumped.c" in err and "model.toml" in err and f"--model {ARM} -o {out}" in err


def test_build_of_a_model_file_needs_an_output_folder(capsys):
    assert main(["build", "--model", str(ARM)]) == 2
    assert "-o DIR" in capsys.readouterr().err


def test_load_returns_the_modules(arm_ball_package):
    pkg = cranegen.load(arm_ball_package)
    assert pkg.VARIANTS == ("lumped", "ball") and pkg.MODEL_NAME == "slewing-arm-ball"
    assert pkg.ball.VARIANT == "ball" and pkg.ball.MODEL_NAME == "slewing-arm-ball"
    assert cranegen.load(arm_ball_package) is pkg  # imported once
    assert cranegen.load().VARIANTS == ("lumped", "sphere", "box")
    assert cranegen.load().lumped.MODEL_NAME == "paper-crane-calibrated"


def test_load_of_a_model_file_builds_once_into_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("CRANEGEN_CACHE", str(tmp_path / "cache"))
    model = tmp_path / "slewing-arm.toml"
    shutil.copyfile(ARM, model)
    pkg = cranegen.load(model)
    folder = Path(pkg.__file__).parent
    assert folder.parent == tmp_path / "cache" / "packages" and folder.name.startswith("slewing-arm-")
    stamp = (folder / "lumped.c").stat().st_mtime_ns
    assert Path(cranegen.load(model).__file__).parent == folder
    assert (folder / "lumped.c").stat().st_mtime_ns == stamp  # not rebuilt
    # an edited file is another package
    model.write_text(model.read_text().replace("default = 200.0", "default = 250.0"))
    other = Path(cranegen.load(model).__file__).parent
    assert other != folder and other.parent == folder.parent


def test_load_names_what_is_missing(tmp_path):
    with pytest.raises(cranegen.errors.UserError, match="does not exist"):
        cranegen.load(tmp_path / "nothing")
    with pytest.raises(cranegen.errors.UserError, match="not a generated package"):
        cranegen.load(tmp_path)


def test_describe_from_the_file_and_from_the_package_agree(arm_ball_package, capsys):
    assert main(["describe", "ball", "--model", str(ARM_BALL), "--json"]) == 0
    from_file = json.loads(capsys.readouterr().out)
    assert main(["describe", "ball", "--generated", str(arm_ball_package), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == from_file
    assert from_file["model"] == "slewing-arm-ball" and from_file["variant"] == "ball"
    assert main(["describe", "box", "--model", str(ARM_BALL)]) == 2
    assert "unknown variant 'box'" in capsys.readouterr().err


@pytest.mark.slow
def test_geometry_written_as_an_expression_is_a_runtime_parameter(tmp_path):
    """Arm length and post height changed at run time equal a rebuild with those defaults."""
    moved = tmp_path / "moved.toml"
    text = ARM.read_text()
    text = text.replace('arm_length = { default = 3.0', 'arm_length = { default = 3.5')
    text = text.replace('post_height = { default = 2.0', 'post_height = { default = 2.6')
    moved.write_text(text)
    base = cranegen.load(ARM).lumped
    rebuilt = cranegen.load(moved).lumped
    p = base.parameters(arm_length=3.5, post_height=2.6)
    assert np.array_equal(p, rebuilt.parameters())
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = np.array(base.INITIAL_GUESS) + rng.normal(scale=0.2, size=len(base.COORDINATES))
        qd = rng.normal(size=len(q))
        for a, b in zip(base.dynamics(q, qd, 0.7, p), rebuilt.dynamics(q, qd, 0.7)):
            np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-12)
        # and the change is real: the default arm gives other rope forces
        assert not np.allclose(base.dynamics(q, qd, 0.7)[1], rebuilt.dynamics(q, qd, 0.7)[1])


@pytest.mark.slow
# the longest end-to-end runs of `make test` (minutes under load): `make audit` (CI runs it too)
@pytest.mark.audit
def test_simulate_and_report_a_model_file(tmp_path):
    """The whole study on a machine of one's own: simulate one variant, report every one."""
    env = {"CRANEGEN_CACHE": os.environ.get("CRANEGEN_CACHE", str(tmp_path / "cache"))}
    r = _cli("simulate", "lumped", "--model", str(ARM_BALL), "-o", str(tmp_path / "sim"), "--json", env=env)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["complete"] and [ph["name"] for ph in summary["phases"]] == ["slewing", "settling"]
    assert summary["audit"]["max_constraint_residual"] < 1e-8
    r = _cli("report", "--model", str(ARM_BALL), "-o", str(tmp_path / "report"), "-q", env=env)
    assert r.returncode == 0, r.stderr
    # the report ran every load of the file, in the file's phases, and its lumped 1000 kg row is the run
    # `simulate --mass 1000` gives
    report = json.loads((tmp_path / "report" / "summary.json").read_text())
    assert report["variants"] == ["lumped", "ball"]
    assert {(r["variant"], r["mass_kg"], r["name"]) for r in report["records"]} == {
        (v, m, ph) for v in ("lumped", "ball") for m in (1000.0, 2000.0) for ph in ("slewing", "settling")}
    r = _cli("simulate", "lumped", "--model", str(ARM_BALL), "--mass", "1000", "-o", str(tmp_path / "sim1000"),
             "--json", env=env)
    assert r.returncode == 0, r.stderr
    one = json.loads(r.stdout)["phases"]
    rows = [r for r in report["records"] if r["variant"] == "lumped" and r["mass_kg"] == 1000.0]
    assert [(r["E_max"], r["E_mean"], r["E_dev"]) for r in rows] == [(p["E_max"], p["E_mean"], p["E_dev"])
                                                                       for p in one]


@pytest.mark.slow
def test_a_package_without_a_compiler_rebuilds_its_functions_from_its_model_file(arm_ball_package, tmp_path):
    """The CasADi fallback of a model file's package reads the package's own model.toml."""
    code = ("import numpy as np, cranegen; m = cranegen.load(%r).ball; q = np.array(m.INITIAL_GUESS);"
            "M = m.mass_matrix(q); print(m.compiled.load().name, repr(M.tolist()))" % str(arm_ball_package))
    with_cc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    without = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                             env={**os.environ, "CC": "/nonexistent/cc", "CRANEGEN_CACHE": str(tmp_path)})
    assert with_cc.returncode == 0 and without.returncode == 0, without.stderr
    name_c, m_c = with_cc.stdout.split(" ", 1)
    name_ca, m_ca = without.stdout.split(" ", 1)
    assert (name_c, name_ca) == ("c", "casadi") and "no C compiler" in without.stderr
    np.testing.assert_allclose(np.array(eval(m_c)), np.array(eval(m_ca)), rtol=1e-14, atol=1e-14)


@pytest.mark.audit  # a dask cluster and two packages built: a minute of CPU
def test_sweep_runs_a_model_file_on_dask_workers(tmp_path):
    """Workers are fresh processes: they enter the sweep's package before the study reads its machine."""
    spec = tmp_path / "sweep.toml"
    spec.write_text('variants = ["lumped", "ball"]\n\n[grid]\nload_mass = [150.0, 250.0]\n')
    env = {"CRANEGEN_CACHE": os.environ.get("CRANEGEN_CACHE", str(tmp_path / "cache"))}
    r = _cli("sweep", str(spec), "-o", str(tmp_path / "out"), "--workers", "1", "--model", str(ARM_BALL), "-q",
             env=env)
    assert r.returncode == 0, r.stderr
    import pyarrow.parquet as pq

    rows = pq.read_table(tmp_path / "out" / "runs.parquet").to_pylist()
    assert sorted((row["variant"], row["load_mass"]) for row in rows) == [
        ("ball", 150.0), ("ball", 250.0), ("lumped", 150.0), ("lumped", 250.0)]
    assert all(row["status"] == "ok" and row["E_max_slewing"] > 0 and row["E_max_settling"] > 0 for row in rows)
    # the same run through `simulate --model` gives the same indicator
    r = _cli("simulate", "ball", "--model", str(ARM_BALL), "--mass", "250", "-o", str(tmp_path / "one"), "--json",
             env=env)
    assert r.returncode == 0, r.stderr
    one = json.loads(r.stdout)["phases"][0]["E_max"]
    swept = next(row for row in rows if row["variant"] == "ball" and row["load_mass"] == 250.0)["E_max_slewing"]
    assert swept == pytest.approx(one, rel=1e-12)
