"""Bad input never ends in a traceback (the "tool people can pick up" issue).

Every case goes through the real command line, :func:`cranegen.cli.main`,
in-process for speed; a few run ``python -m cranegen`` or the ``cranegen``
script in a subprocess to prove the exit code and the absence of a
traceback end to end.  Each asserts the exit code (2 bad input, 3
numerical failure, 130 interrupted, 143 terminated) and the part of the message that tells
the user what was wrong, where, and what is allowed.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from cranegen import cli
from cranegen.cli.options import _folder
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.cycle.machine import builtin_machine

from conftest import warm_cache

REPO = Path(__file__).resolve().parents[2]


def _shortest_phase() -> str:
    """``name (length s)`` of the default cycle's shortest phase, as the step check names it."""
    name, start, end = min(default_scenario(builtin_machine()).windows, key=lambda w: w[2] - w[1])
    return f"{name} ({end - start:g} s)"


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    """Run every command in a scratch folder: a check that wrongly passes must not write results/ here."""
    monkeypatch.chdir(tmp_path)


def cranegen(capsys, *argv):
    """``cranegen ARGV`` in-process: (exit code, stdout, stderr)."""
    code = cli.main([str(a) for a in argv])
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err, cap.err
    return code, cap.out, cap.err


def expect(capsys, argv, code, *fragments):
    rc, out, err = cranegen(capsys, *argv)
    assert rc == code, f"exit code {rc}, expected {code}; stderr:\n{err}"
    for fragment in fragments:
        assert fragment in err, f"{fragment!r} not in the message:\n{err}"
    return out, err


def toml(tmp_path, text: str, name: str = "scenario.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


# --- options ---------------------------------------------------------------------

OPTION_CASES = {
    "unknown variant": (["simulate", "lumpd"],
                        ["unknown variant 'lumpd'", "did you mean 'lumped'", "allowed: lumped, sphere, box"]),
    "unknown command": (["simulat", "lumped"], ["invalid choice: 'simulat'", "did you mean 'simulate'"]),
    "no command": ([], ["say which command", "simulate"]),
    "zero mass": (["simulate", "lumped", "--mass", "0"], ["--mass", "must be a finite number > 0 (kg)", "'0'"]),
    "negative mass": (["simulate", "lumped", "--mass", "-5"], ["--mass", "> 0 (kg)", "'-5'"]),
    "mass not a number": (["simulate", "lumped", "--mass", "heavy"], ["--mass", "expected a number in kg"]),
    "mass beyond the crane": (["simulate", "lumped", "--mass", "2e5"],
                              ["--mass", "load.mass_kg = 200000 kg", "allowed: (0, 100000] kg"]),
    "NaN parameter": (["simulate", "lumped", "--set", "rope_EA=nan"],
                      ["--set", "parameters.rope_EA (N)", "nan is not a finite number", "> 0"]),
    "infinite parameter": (["simulate", "lumped", "--set", "outrigger_kz=inf"],
                           ["parameters.outrigger_kz (N/m)", "inf is not a finite number"]),
    "infinite unknown parameter": (["simulate", "lumped", "--set", "x=inf"], ["--set", "unknown parameter 'x'"]),
    "negative stiffness": (["simulate", "lumped", "--set", "wheel_kz=-1"],
                           ["parameters.wheel_kz = -1 N/m", "allowed: finite numbers >= 0"]),
    "zero body mass": (["simulate", "lumped", "--set", "boom1_mass=0"],
                       ["parameters.boom1_mass = 0 kg", "allowed: finite numbers > 0"]),
    "zero gravity": (["simulate", "lumped", "--set", "gravity=0"], ["parameters.gravity", "> 0"]),
    "negative hang depth": (["simulate", "lumped", "--set", "hang_depth=-1"],
                            ["parameters.hang_depth = -1 m", "> 0; it is a length"]),
    "unknown parameter via --set": (["simulate", "lumped", "--set", "outriger_kz=2e6"],
                                    ["--set", "unknown parameter 'outriger_kz'", "did you mean 'outrigger_kz'"]),
    "parameter of another variant": (["simulate", "lumped", "--set", "sphere_radius=0.3"],
                                     ["'sphere_radius' belongs to the sphere variant, not to 'lumped'"]),
    "parameter owned by a section": (["simulate", "lumped", "--set", "load_mass=5"],
                                     ["'load_mass' is set by the scenario's own sections", "set it there"]),
    "--set without =": (["simulate", "lumped", "--set", "rope_EA"], ["--set expects NAME=VALUE", "'rope_EA'"]),
    "--set value not a number": (["simulate", "lumped", "--set", "rope_EA=stiff"],
                                 ["--set rope_EA", "must be a number", "'stiff'"]),
    "zero step": (["simulate", "lumped", "--step", "0"], ["--step", "must be a finite number > 0 (s)"]),
    "negative step": (["simulate", "lumped", "--step=-1e-3"], ["--step", "> 0 (s)", "'-1e-3'"]),
    "negative step, detached": (["simulate", "lumped", "--step", "-1e-3"],
                                ["--step: expected one argument", "write --step=VALUE"]),
    "step larger than a phase": (["simulate", "lumped", "--step", "3"],
                                 [f"--step = 3 s is longer than the shortest phase, {_shortest_phase()}"]),
    "step not dividing 1 ms": (["simulate", "lumped", "--step", "3e-4"],
                               ["--step = 0.0003 s must divide the recording interval 0.001 s",
                                "0.0005"]),
    "convergence step not dividing 1 ms": (["convergence", "lumped", "--steps", "1e-3", "7e-4"],
                                           ["--steps = 0.0007 s must divide the recording interval"]),
    "--jobs 0": (["report", "--jobs", "0"], ["--jobs", "must be at least 1, got 0"]),
    "--jobs not a number": (["report", "--jobs", "many"], ["--jobs", "expected a whole number"]),
    "--samples 0": (["calibrate", "--samples", "0"], ["--samples", "must be at least 1, got 0"]),
    "--starts 0": (["calibrate", "--starts", "0"], ["--starts", "must be at least 1, got 0"]),
    "--targets unknown": (["calibrate", "--targets", "E_max,E_maxi"],
                          ["--targets: 'E_maxi' is not a target filter", "did you mean 'E_max'", "allowed: E_max"]),
    "--targets none": (["calibrate", "--targets", "E_max,p9"], ["'p9' is not a target filter"]),
    "scenario with no flag": (["scenario"], ["one of the arguments --print-default --check is required"]),
    "scenario with both flags": (["scenario", "--print-default", "--check", "x.toml"], ["not allowed with"]),
    "missing scenario file": (["simulate", "lumped", "--scenario", "nowhere.toml"],
                              ["scenario file 'nowhere.toml' does not exist"]),
    "missing file to check": (["scenario", "--check", "nowhere.toml"], ["'nowhere.toml' does not exist"]),
    "optimize, missing model file": (["optimize", "lowering", "--model", "nowhere.toml", "-o", "d"],
                                     ["model file 'nowhere.toml' does not exist"]),
}


@pytest.mark.parametrize("argv, fragments", OPTION_CASES.values(), ids=OPTION_CASES.keys())
def test_bad_option_is_exit_2_with_a_message(capsys, argv, fragments):
    out, err = expect(capsys, argv, 2, *fragments)
    assert err.startswith("cranegen: error: ") and err.count("\n") == 1, "one line on stderr"
    assert out == ""


# --- scenario files ----------------------------------------------------------------

FILE_CASES = {
    "malformed TOML": ("[load\nmass_kg = 3\n", ["is not valid TOML", "line 1"]),
    "string for a number": ('[load]\nmass_kg = "heavy"\n', ["load.mass_kg (kg): expected a number, got str 'heavy'"]),
    "boolean for a number": ("[integration]\nstep_lumped_s = true\n", ["integration.step_lumped_s",
                                                                      "expected a number, got bool"]),
    "NaN in TOML": ("[load]\nmass_kg = nan\n", ["load.mass_kg (kg): nan is not a finite number"]),
    "negative mass in TOML": ("[load]\nmass_kg = -1.0\n", ["load.mass_kg (kg): must be > 0, got -1"]),
    "unknown key": ("[load]\nmas_kg = 2000.0\n", ["unknown key load.mas_kg", "did you mean 'mass_kg'",
                                                  "allowed in [load]: mass_kg"]),
    "unknown section": ("[loads]\nmass_kg = 2000.0\n", ["unknown section [loads]", "did you mean 'load'"]),
    "key outside its section": ("mass_kg = 2000.0\n", ["'mass_kg' must be inside its section", "under [load]"]),
    "section that is not a table": ("parameters = 3\n", ["[parameters] must be a table"]),
    "unknown parameter": ("[parameters]\noutriger_kz = 2e6\n", ["unknown parameter 'outriger_kz'",
                                                               "did you mean 'outrigger_kz'"]),
    "unknown profile law": ('[cycle]\nlaw = "cycloid"\n', ["cycle.law = 'cycloid' is not a profile law",
                                                           "did you mean 'cycloidal'",
                                                           "allowed: cycloidal, harmonic, polynomial5"]),
    "overlapping phases": ("[cycle]\nlifting = [0.0, 2.1]\ntelescoping = [2.0, 4.6]\n",
                           ["cycle.telescoping = [2, 4.6] s overlaps cycle.lifting = [0, 2.1] s",
                            "at the earliest when the previous one ends (2.1 s)"]),
    "unordered phases": ("[cycle]\nlowering = [8.5, 12.0]\nrotation = [4.6, 8.5]\n",
                         ["cycle.rotation = [4.6, 8.5] s starts before cycle.lowering = [8.5, 12] s",
                          "in the order lifting, telescoping, lowering, rotation, swinging"]),
    "phase ending before it starts": ("[cycle]\nlifting = [2.0, 1.0]\n", ["cycle.lifting = [2, 1] s",
                                                                         "end must be after the start"]),
    "phase not a pair": ("[cycle]\nlifting = 2.1\n", ["cycle.lifting (s): expected a pair [start, end]"]),
    "stroke beyond the cylinder": ("[strokes]\nd2_cylinder1_m = [0.38, 1.2]\n",
                                   ["strokes.d2_cylinder1_m end 1.2 m is beyond the stroke of z6",
                                    "allowed: [0, 1] m"]),
    "negative telescope stroke": ("[strokes]\nd4_telescope_m = [-0.1, 0.92]\n",
                                  ["strokes.d4_telescope_m start -0.1 m", "allowed: [0, 2.25] m"]),
    "step larger than a phase": ("[cycle]\nlifting = [0.0, 0.0005]\n"
                                 "[motion]\nd2_cylinder1_m = { rest_before = 0.0, rest_after = 0.0 }\n"
                                 "[integration]\nrecord_interval_s = 0.002\n"
                                 "step_lumped_s = 0.001\n",
                                 ["integration.step_lumped_s = 0.001 s is longer than the shortest phase, "
                                  "lifting (0.0005 s)"]),
    "step not dividing the recording interval": ("[integration]\nstep_sphere_s = 3e-4\n",
                                                 ["integration.step_sphere_s = 0.0003 s must divide the "
                                                  "recording interval 0.001 s"]),
    "zero residual limit": ("[integration]\nmax_constraint_residual = 0.0\n",
                            ["integration.max_constraint_residual", "must be > 0"]),
}


@pytest.mark.parametrize("text, fragments", FILE_CASES.values(), ids=FILE_CASES.keys())
def test_bad_scenario_file_is_exit_2_naming_the_file(capsys, tmp_path, text, fragments):
    path = toml(tmp_path, text, "my.toml")
    for argv in (["simulate", "lumped", "--scenario", path], ["scenario", "--check", path]):
        expect(capsys, argv, 2, str(path), *fragments)


def test_scenario_file_that_is_not_text(capsys, tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    expect(capsys, ["simulate", "lumped", "--scenario", path], 2, "is not a UTF-8 text file", "binary.toml")


def test_scenario_file_that_is_a_folder(capsys, tmp_path):
    expect(capsys, ["report", "--scenario", tmp_path], 2, "cannot be read", str(tmp_path))


def test_good_scenario_file_checks_valid(capsys, tmp_path):
    path = toml(tmp_path, "[load]\nmass_kg = 2000.0\n")
    rc, out, _ = cranegen(capsys, "scenario", "--check", path)
    assert rc == 0 and "valid" in out


# --- output folders ------------------------------------------------------------------

def test_output_folder_under_a_regular_file(capsys, tmp_path):
    (tmp_path / "plain").write_text("not a folder")
    expect(capsys, ["simulate", "lumped", "-o", tmp_path / "plain" / "run"], 2,
           "-o/--out", "is inside", "which is a file, not a folder")


def test_output_folder_that_is_a_file(capsys, tmp_path):
    (tmp_path / "plain").write_text("not a folder")
    for argv in (["simulate", "lumped", "-o", "plain"], ["report", "-o", "plain"], ["build", "-o", "plain"]):
        expect(capsys, argv, 2, "-o/--out 'plain' is a file, not a folder")


def test_calibration_output_that_is_a_file(capsys, tmp_path):
    (tmp_path / "calibration.json").write_text("{}")
    expect(capsys, ["calibrate", "-o", tmp_path / "calibration.json"], 2, "is a file; calibrate writes a folder")
    assert (tmp_path / "calibration.json").read_text() == "{}"  # nothing was overwritten


def test_output_checked_before_the_run(capsys, tmp_path, monkeypatch):
    """A bad -o fails in a second, not after the whole run."""
    import cranegen.study.cycle.simulation as sim

    monkeypatch.setattr(sim, "simulate", lambda *a, **k: pytest.fail("simulated before checking -o"))
    (tmp_path / "plain").write_text("")
    expect(capsys, ["simulate", "lumped", "-o", "plain/x"], 2, "which is a file")


# --- generated code ------------------------------------------------------------------

def test_generated_source_edited_by_hand(capsys, tmp_path, monkeypatch):
    """The C beside the module is not the one it was generated with (checked before compiling)."""
    from cranegen.generated import lumped

    cv = lumped.compiled
    monkeypatch.setitem(cv.ns["SOURCE_SHA256"], "lumped.c", "0" * 64)
    monkeypatch.setattr(cv, "backend", None)
    expect(capsys, ["simulate", "lumped", "-o", tmp_path / "run"], 2,
           "lumped.c does not match lumped.py", "run `cranegen build`")


# --- numerical failures and Ctrl-C (these run the compiled lumped model) ---------------

@pytest.fixture(scope="module")
def compiled_lumped():
    """The lumped module, compiled (or fetched from the cache) once for the tests below."""
    from cranegen.generated import lumped

    lumped.compiled.load()
    return lumped


def _read_partial(out: Path) -> tuple[np.ndarray, dict]:
    csv = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1, ndmin=2)
    with np.load(out / "timeseries.npz") as npz:
        assert npz["data"].shape == csv.shape
    summary = json.loads((out / "summary.json").read_text())
    return csv, summary


def test_divergence_is_exit_3_with_time_quantity_and_partial_files(capsys, tmp_path, compiled_lumped):
    out = tmp_path / "diverged"
    _, err = expect(capsys, ["simulate", "lumped", "--set", "baumgarte_beta=1e5", "-o", out], 3,
                    "cranegen: numerical failure:", "the constraint residual Phi_", "exceeded max_constraint_residual",
                    "at t = 0.002 s", f"are in {out}/")  # the calibrated lifting accelerates from t = 0
    csv, summary = _read_partial(out)
    assert csv.shape[0] >= 2 and csv[0, 0] == 0.0, "the samples up to the failure are kept"
    assert summary["complete"] is False and "Phi_" in summary["failure"]
    assert summary["simulated_s"] == pytest.approx(csv[-1, 0])


def test_divergence_with_json_prints_the_partial_summary(capsys, tmp_path, compiled_lumped):
    rc, out, err = cranegen(capsys, "simulate", "lumped", "--set", "baumgarte_beta=1e5", "-o", tmp_path / "d",
                            "--json")
    assert rc == 3 and "numerical failure" in err
    result = json.loads(out, parse_constant=_no_nan)
    assert result["complete"] is False and "t = 0.002 s" in result["failure"]


def test_statics_failure_is_exit_3_at_t_0(capsys, tmp_path, compiled_lumped):
    # no vertical support at all: the statics Jacobian is singular
    expect(capsys, ["simulate", "lumped", "--set", "outrigger_kz=0", "--set", "wheel_kz=0", "-o", tmp_path / "s"],
           3, "at t = 0 s (static equilibrium", "statics", "no results were written")


def test_ctrl_c_keeps_valid_partial_files_and_exits_130(capsys, tmp_path, monkeypatch, compiled_lumped):
    calls = []
    real = compiled_lumped.rk4_block

    def interrupted_after_one_block(*args):
        calls.append(1)
        if len(calls) > 1:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(compiled_lumped, "rk4_block", interrupted_after_one_block)
    out = tmp_path / "interrupted"
    expect(capsys, ["simulate", "lumped", "-o", out], 130, "interrupted (Ctrl-C)", "results up to t = 0.250 s",
           "timeseries.csv, timeseries.npz, summary.json", f"resume with: cranegen simulate lumped -o {out}")
    csv, summary = _read_partial(out)
    assert csv.shape[0] == 251 and csv[-1, 0] == pytest.approx(0.25)
    assert summary["complete"] is False and summary["failure"].startswith("interrupted")


def test_every_step_diverging_in_a_convergence_study_is_exit_3(capsys, compiled_lumped):
    expect(capsys, ["convergence", "lumped", "--steps", "1e-3", "--set", "baumgarte_beta=1e5"], 3,
           "every step failed", "h = 0.001 s", "Phi_")


def test_internal_error_is_one_line_not_a_traceback(capsys, monkeypatch):
    def broken(args):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setitem(cli.COMMANDS, "describe", broken)
    expect(capsys, ["describe", "lumped"], 70, "internal error: ZeroDivisionError", "CRANEGEN_DEBUG=1")


def _no_nan(token):
    raise ValueError(f"not strict JSON: {token}")


# --- end to end, in a fresh process ------------------------------------------------------

def _run(*argv, env=None, timeout=120, cwd=None):
    return subprocess.run([sys.executable, "-m", "cranegen", *map(str, argv)], capture_output=True, text=True,
                          env=env, timeout=timeout, cwd=cwd)


@pytest.mark.parametrize("argv, code, fragment", [
    (["simulate", "lumpd"], 2, "did you mean 'lumped'"),
    (["simulate", "lumped", "--set", "rope_EA=nan"], 2, "not a finite number"),
    (["scenario"], 2, "--print-default --check is required"),
])
def test_subprocess_exit_code_and_no_traceback(tmp_path, argv, code, fragment):
    res = _run(*argv, cwd=tmp_path)
    assert res.returncode == code, res.stderr
    assert fragment in res.stderr and "Traceback" not in res.stderr
    assert res.stdout == ""


def test_installed_script_reports_bad_toml(tmp_path):
    # the script pip installed beside the running interpreter (.venv/bin is not on PATH under make)
    exe = Path(sys.executable).with_name("cranegen")
    assert exe.is_file(), f"no cranegen script beside {sys.executable}: is the package installed?"
    bad = toml(tmp_path, "[cycle]\nlifting = [0, 2.1\n")
    res = subprocess.run([exe, "simulate", "box", "--scenario", str(bad)], capture_output=True, text=True,
                         timeout=120, cwd=tmp_path)
    assert res.returncode == 2 and "is not valid TOML" in res.stderr and "Traceback" not in res.stderr


def test_subprocess_divergence_is_exit_3_with_files(tmp_path, compiled_lumped):
    out = tmp_path / "diverged"
    res = _run("simulate", "lumped", "--set", "baumgarte_beta=1e5", "-o", out, cwd=tmp_path)
    assert res.returncode == 3, res.stderr
    assert "at t = 0.002 s" in res.stderr and "Traceback" not in res.stderr
    csv, summary = _read_partial(out)
    assert csv.shape[0] >= 2 and summary["complete"] is False


INTERRUPT = textwrap.dedent("""
    import os, signal, sys
    from cranegen import cli
    from cranegen.generated import lumped

    # Ctrl-C as at a terminal: the process that starts this one may have left SIGINT ignored, which
    # the child inherits (seen once in three loaded pytest-xdist runs, from no test that a check of
    # Python's handler around every test could find)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    real, calls = lumped.rk4_block, []

    def block(*args):
        calls.append(1)
        if len(calls) == 2:  # a real SIGINT, as from Ctrl-C, in the middle of the run
            os.kill(os.getpid(), signal.SIGINT)
        return real(*args)

    lumped.rk4_block = block
    code = cli.main(sys.argv[1:])
    print(f"blocks run: {len(calls)}; SIGINT handler: {signal.getsignal(signal.SIGINT)}", file=sys.stderr)
    sys.exit(code)
""")


def test_subprocess_sigint_is_exit_130_with_valid_files(tmp_path, compiled_lumped):
    out = tmp_path / "interrupted"
    res = subprocess.run([sys.executable, "-c", INTERRUPT, "simulate", "lumped", "-o", str(out)],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 130, res.stdout[-2000:] + res.stderr
    assert "interrupted" in res.stderr and "Traceback" not in res.stderr
    assert "blocks run: 2;" in res.stderr, res.stderr
    csv, summary = _read_partial(out)
    assert 0 < csv[-1, 0] < summary["scenario"]["cycle"]["swinging"][1]
    assert summary["complete"] is False


def test_subprocess_sigterm_is_exit_143_with_valid_files_too(tmp_path, compiled_lumped):
    """SIGTERM (a batch system's stop) keeps what Ctrl-C keeps; 143 = 128 + SIGTERM, as a shell reports it."""
    out = tmp_path / "terminated"
    script = INTERRUPT.replace("signal.SIGINT)", "signal.SIGTERM)")
    assert script != INTERRUPT
    res = subprocess.run([sys.executable, "-c", script, "simulate", "lumped", "-o", str(out)],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 143, res.stdout[-2000:] + res.stderr
    assert "terminated (SIGTERM)" in res.stderr and "Traceback" not in res.stderr
    assert f"resume with: cranegen simulate lumped -o {out}" in res.stderr
    csv, summary = _read_partial(out)
    assert 0 < csv[-1, 0] < summary["scenario"]["cycle"]["swinging"][1]
    assert summary["complete"] is False


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["garbled", "truncated"])
def test_corrupted_compiled_cache_is_rebuilt(tmp_path, damage):
    """A damaged cached library is rebuilt by the next run, which succeeds (compile ~2 s each).

    The compiler is deterministic, so the rebuilt library has the very bytes of
    the original (sha256 recorded before the damage) and its ``.sha256`` stamp
    names them; a run that loaded the damaged file, or left it in place, fails.
    """
    import hashlib

    env = dict(os.environ, CRANEGEN_CACHE=str(tmp_path / "cache"))
    env.pop("CRANEGEN_DEBUG", None)
    from cranegen.generated import lumped

    # the cache as a first use fills it: the units a run needs (copied from the suite's cache)
    warm_cache(tmp_path / "cache", lumped)
    # the statics unit: every run loads it, and it is the quickest to rebuild (1.4 s, the hot unit 3 s)
    (so,) = (tmp_path / "cache").glob("lumped_statics-*.so")
    stamp = so.with_suffix(".sha256")
    original = hashlib.sha256(so.read_bytes()).hexdigest()
    assert stamp.read_text().strip() == original
    size = so.stat().st_size
    if damage == "garbled":  # the ELF header and a block in the middle overwritten, the size unchanged
        with open(so, "r+b") as fh:
            fh.write(os.urandom(64))
            fh.seek(size // 2)
            fh.write(os.urandom(4096))
    else:
        with open(so, "r+b") as fh:
            fh.truncate(size // 2)
    assert hashlib.sha256(so.read_bytes()).hexdigest() != original
    res = _run("simulate", "lumped", "-q", "-o", tmp_path / "run", env=env, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, (f"cache entry {damage}: exit code {res.returncode} (negative or > 128: killed by "
                                 f"a signal; a truncated library must not reach dlopen):\n{res.stderr[-3000:]}")
    assert "Traceback" not in res.stderr
    assert hashlib.sha256(so.read_bytes()).hexdigest() == original, "the damaged library was not rebuilt"
    assert stamp.read_text().strip() == original, "the rebuilt library's .sha256 stamp does not name its bytes"
    assert (tmp_path / "run" / "timeseries.csv").stat().st_size > 0


# --- consistency of the options and of --json ---------------------------------------------

def _subcommands():
    import argparse

    parser = cli.build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices


def _options(subparser) -> dict:
    return {s: a for a in subparser._actions for s in a.option_strings}


def test_option_names_are_consistent_across_subcommands():
    commands = _subcommands()
    results = {"build", "describe", "simulate", "report", "calibrate", "convergence", "sweep", "robustness",
               "optimize", "compare", "animate", "view", "plot", "sensitivity", "loadchart", "model-form", "fmu"}
    for name, sp in commands.items():
        opts = _options(sp)
        assert {"-q", "--quiet"} <= set(opts), f"{name} lacks -q/--quiet"
        assert ("--json" in opts) == (name in results), f"{name}: --json only where there is a result"
        if "--out" in opts or "-o" in opts:
            assert opts["-o"] is opts["--out"], f"{name}: -o and --out are one option"
        for opt in ("--scenario", "--set"):
            assert (opt in opts) == (name in {"simulate", "report", "calibrate", "convergence", "robustness",
                                              "optimize", "model-form"}), (name, opt)
        assert ("--mass" in opts) == (name in {"simulate", "convergence"}), name
        if "--set" in opts:
            assert opts["--set"].metavar == "NAME=VALUE"
        if "--workers" in opts:
            assert opts["--workers"].metavar == "N" and opts["--workers"].default is None, \
                f"{name}: --workers N, default cores"
            # the old spelling sets the same value, and --help shows only the new one
            assert opts["--jobs"].dest == opts["--workers"].dest == "workers", name
            assert opts["--jobs"].help == argparse.SUPPRESS and "--jobs" not in sp.format_help(), name
    assert {"-o", "--out"} <= set(_options(commands["build"]))


#: the commands that run work in parallel (optimize runs IPOPT in one process)
PARALLEL = {"report", "calibrate", "sweep", "robustness", "sensitivity", "model-form", "loadchart"}
#: the commands that run or read a model, and so take --model FILE (and --generated DIR, but build)
USE_A_MODEL = {"build", "describe", "simulate", "report", "scenario", "calibrate", "convergence", "sweep",
               "robustness", "sensitivity", "animate", "plot", "optimize"}
#: -o names one file here (the documented exceptions: an HTML page, an FMU archive); everywhere else a folder
ONE_FILE = {"animate": "FILE.html", "view": "FILE.html", "fmu": "FILE.fmu"}


def test_one_convention_for_workers_out_and_model():
    commands = _subcommands()
    assert {n for n, sp in commands.items() if "--workers" in _options(sp)} == PARALLEL
    assert {n for n, sp in commands.items() if "--jobs" in _options(sp)} == PARALLEL
    for name, sp in commands.items():
        opts = _options(sp)
        if "-o" in opts:
            assert opts["-o"].metavar == ONE_FILE.get(name, "DIR"), name
            if name not in ONE_FILE:
                assert opts["-o"].type is _folder, f"{name}: -o DIR refuses a file name"
        if name in USE_A_MODEL:
            assert "--model" in opts and opts["--model"].metavar == "FILE", name
            assert name == "build" or opts["--generated"].metavar == "DIR", name
    assert {n for n, sp in commands.items() if "-o" in _options(sp)} >= {
        "build", "simulate", "report", "compare", "calibrate", "convergence", "sweep", "robustness", "sensitivity",
        "animate", "view", "plot"}


@pytest.mark.parametrize("command", sorted(PARALLEL))
def test_the_old_jobs_spelling_still_works_and_says_so(command, capsys):
    argv = {"sweep": ["sweep", "x.toml", "-o", "d"], "sensitivity": ["sensitivity", "-o", "d"],
            "robustness": ["robustness", "-o", "d"], "model-form": ["model-form", "-o", "d"],
            "loadchart": ["loadchart", "m.toml", "-o", "d"]}.get(command, [command])
    args = cli.build_parser().parse_args([*argv, "--jobs", "3"])
    assert args.workers == 3
    err = capsys.readouterr().err
    assert "--jobs is the old spelling of --workers" in err and "--workers 3" in err
    assert cli.build_parser().parse_args([*argv, "--workers", "2"]).workers == 2
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("argv", [["calibrate"], ["report"], ["convergence", "lumped"], ["robustness"],
                                  ["simulate", "lumped"], ["compare", "a", "--reference", "a"]], ids=" ".join)
def test_an_out_named_like_a_file_is_refused_before_anything_is_made(argv, tmp_path, capsys):
    """`calibrate -o calibration.json` (as -o once took a file): one line, and no folder of that name."""
    target = tmp_path / "calibration.json"
    assert cli.main([*argv, "-o", str(target)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "names a file (.json)" in err[0] and "takes a folder" in err[0], err
    assert f"{str(tmp_path / 'calibration')!r}" in err[0]  # what to write instead
    assert not target.exists()


def test_an_existing_folder_of_any_name_is_a_folder(tmp_path):
    odd = tmp_path / "runs.v2.json"
    odd.mkdir()
    assert cli.build_parser().parse_args(["report", "-o", str(odd)]).out == odd


def test_an_out_that_is_a_file_is_refused_everywhere_it_is_a_folder(tmp_path, capsys):
    """-o names a folder; a file there is one line, exit 2, before any work (report, calibrate, convergence...)."""
    a_file = tmp_path / "results"
    a_file.write_text("x")
    spec = tmp_path / "s.toml"
    spec.write_text('variants = ["lumped"]\n[grid]\nload_mass = [1000.0]\n')
    for argv in (["simulate", "lumped"], ["report"], ["calibrate"], ["convergence", "lumped"],
                 ["robustness"], ["sensitivity"], ["sweep", str(spec)]):
        rc = cli.main([*argv, "-o", str(a_file)])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1, (argv, err)
        assert "-o/--out" in err[0] and "is a file" in err[0], (argv, err)


def test_simulate_json_is_strict_json(capsys, tmp_path, compiled_lumped):
    rc, out, err = cranegen(capsys, "simulate", "lumped", "-o", tmp_path / "run", "--json")
    assert rc == 0, err
    result = json.loads(out, parse_constant=_no_nan)
    assert result["complete"] is True and len(result["phases"]) == 5 and result["out"] == str(tmp_path / "run")


def test_describe_json_is_strict_json(capsys):
    rc, out, _ = cranegen(capsys, "describe", "box", "--json")
    assert rc == 0 and json.loads(out, parse_constant=_no_nan)["variant"] == "box"


def test_json_output_has_no_nan():
    """Indicators of a motionless phase can be 0/0: --json prints null, not the invalid NaN."""
    from cranegen.files import to_json

    text = to_json({"a": float("nan"), "b": [np.float64("inf"), np.arange(2)], "c": 1.5})
    assert json.loads(text, parse_constant=_no_nan) == {"a": None, "b": [None, [0, 1]], "c": 1.5}


SHORT_CYCLE = """
[cycle]
lifting = [0.0, 0.05]
telescoping = [0.05, 0.1]
lowering = [0.1, 0.15]
rotation = [0.15, 0.2]
swinging = [0.2, 0.25]

[strokes]
d1_column_deg = [90.0, 89.0]
d2_cylinder1_m = [0.38, 0.385]
d3_cylinder2_m = [1.12, 1.115]
d4_telescope_m = [1.42, 1.415]

[motion]
d1_column_deg = { rest_before = 0.0, rest_after = 0.0, ramp = 0.5 }
d2_cylinder1_m = { rest_before = 0.0, rest_after = 0.0, ramp = 0.5 }
d3_cylinder2_m = { rest_before = 0.0, rest_after = 0.0, ramp = 0.5 }
d4_telescope_m = { rest_before = 0.0, rest_after = 0.0, ramp = 0.5 }
"""


@pytest.mark.slow
def test_report_json_is_strict_json(capsys, tmp_path):
    """Six short runs (a 0.25 s cycle), tables and figures."""
    path = toml(tmp_path, SHORT_CYCLE)
    rc, out, err = cranegen(capsys, "report", "--scenario", path, "-o", tmp_path / "report", "--json", "--workers", "2")
    assert rc == 0, err
    result = json.loads(out, parse_constant=_no_nan)
    assert result["out"] == str(tmp_path / "report") and result["wall_time_s"] > 0
    assert sorted(Path(f).name for f in result["files"]) == sorted(
        ["table2.csv", "table3.csv", "table4.csv", "tables.md", "fig3_drives.png", "fig4_kinetic_energy.png",
         "fig4_kinetic_energy_2000kg.png", "fig5_mean.png", "fig6_deviation.png", "fig7_mean_per_phase.png",
         "fig8_deviation_per_phase.png", "fig9_delta.png"])
    # the tables are the runs' indicators (tests/study/test_report.py checks them against simulate)
    summary = json.loads((tmp_path / "report" / "summary.json").read_text(), parse_constant=_no_nan)
    assert len(summary["records"]) == 3 * 2 * 5
    for r in summary["records"]:
        run = json.loads((tmp_path / "report" / "runs" / f"{r['variant']}_{int(r['mass_kg'])}kg" /
                          "summary.json").read_text())
        assert r["E_max"] == run["phases"][r["phase"] - 1]["E_max"]
    table2 = (tmp_path / "report" / "table2.csv").read_text().splitlines()
    assert table2[0] == "mass_kg,variant,phase,value_kJ,delta_percent" and len(table2) == 31


def test_convergence_json_is_strict_json(capsys, tmp_path, compiled_lumped):
    path = toml(tmp_path, SHORT_CYCLE)
    rc, out, err = cranegen(capsys, "convergence", "lumped", "--steps", "1e-3", "5e-4", "--scenario", path, "--json")
    assert rc == 0, err
    study = json.loads(out, parse_constant=_no_nan)
    assert study["reference_step_s"] == 5e-4 and len(study["rows"]) == 2


@pytest.mark.slow
@pytest.mark.parametrize("sig, code, what", [(signal.SIGINT, 130, "interrupted (Ctrl-C)"),
                                             (signal.SIGTERM, 143, "terminated (SIGTERM)")], ids=["SIGINT", "SIGTERM"])
def test_a_signal_to_a_running_report_says_what_was_kept_and_how_to_resume(tmp_path, compiled_lumped, sig, code,
                                                                             what):
    """A real signal to the `cranegen` process in the middle of a report's run (one worker: in the process).

    The run the signal cut short is an interruption, not a numerical failure (exit 3), and the one message
    of cranegen.cli.main names what was kept and the exact command that resumes.
    """
    out = tmp_path / "rep"
    argv = ["report", "-o", str(out), "--variants", "box", "--masses", "1000", "--workers", "1"]
    # the report's progress line every 0.2 s says the cases have started (after matplotlib and the compile)
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "CRANEGEN_PROGRESS_SECONDS": "0.2"}
    # SIGINT as a terminal delivers it to a foreground command: a test run in the background (`make test &`)
    # would otherwise hand the child an ignored SIGINT, which a command rightly keeps ignoring
    proc = subprocess.Popen([sys.executable, "-m", "cranegen", *argv], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        seen = []
        while not any(x.startswith("report: 0/1 runs") for x in seen):
            seen.append(proc.stderr.readline())
            assert seen[-1] or proc.poll() is None, "".join(seen)
        time.sleep(1.0)  # inside the box run (about 20 s)
        assert proc.poll() is None, "".join(seen)
        os.kill(proc.pid, sig)
        _out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    assert "Traceback" not in err and "numerical failure" not in err, err
    line = [x for x in err.strip().splitlines() if x.startswith("cranegen:")][-1]
    assert line.startswith(f"cranegen: {what}; the runs finished so far are in {out / 'runs'}/"), line
    assert line.endswith(f"resume with: {shlex.join(['cranegen', *argv])}"), line
    summary = json.loads((out / "runs" / "box_1000kg" / "summary.json").read_text())
    assert summary["complete"] is False  # the cut-short run is on disk, as far as it got
