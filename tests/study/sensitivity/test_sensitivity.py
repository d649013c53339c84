"""``cranegen sensitivity``: bad files end in one line and exit 2; the analysis finds known indices; a tiny
study runs end to end on Dask, grows N, reruns nothing it has, and writes its tables and figures."""

from __future__ import annotations

import json
import textwrap
import zlib

import numpy as np
import pytest

from cranegen import cli
from cranegen.study.sensitivity.plan import DEFAULT_STEPS, load_spec
from cranegen.study.sensitivity.study import analyse, block, cells, problem, sample, top_half_width
from cranegen.study.robustness.plan import UNCERTAIN
from cranegen.study.cycle.machine import builtin_machine


def spec_file(tmp_path, text: str):
    path = tmp_path / "sens.toml"
    path.write_text(textwrap.dedent(text))
    return path


BAD = {
    "unknown key": ('n_star = 64\n', ["unknown key 'n_star'", "did you mean 'n_start'?"]),
    "unknown parameter": ('parameters = ["rope_EAA"]\n', ["'rope_EAA' is not one of the assumed", "rope_EA"]),
    "parameters not a list": ('parameters = "rope_EA"\n', ["parameters: expected a non-empty list"]),
    "empty parameters": ('parameters = []\n', ["parameters: expected a non-empty list"]),
    "parameter twice": ('parameters = ["rope_EA", "rope_EA"]\n', ["names a parameter twice"]),
    "spread zero": ('spread = 0\n', ["spread: expected a number > 0"]),
    "spread too wide": ('spread = 1.5\n', ["spread: expected a number > 0 and <= 0.9"]),
    "n_start not a power of 2": ('n_start = 48\n', ["n_start: expected a power of 2", "got 48"]),
    "n_start a string": ('n_start = "64"\n', ["n_start: expected an integer"]),
    "n_max below n_start": ('n_start = 64\nn_max = 32\n', ["n_max (32) is below n_start (64)"]),
    "half_width negative": ('half_width = -0.1\n', ["half_width: expected a number > 0"]),
    "top above the parameters": ('parameters = ["rope_EA", "sling_EA"]\ntop = 5\n', ["top: expected an integer",
                                                                                     "<= 2"]),
    "masses negative": ('masses = [-1000.0]\n', ["masses: expected a non-empty list of load masses > 0"]),
    "confidence above 1": ('confidence = 1.5\n', ["confidence: expected a number >= 0.5"]),
    "second_order not bool": ('method = "saltelli"\nsecond_order = "yes"\n', ["second_order: expected true or false"]),
    "steps unknown model": ('[steps]\ncube = 1e-3\n', ["steps.cube: unknown load model"]),
    "step not dividing the record": ('[steps]\nbox = 3e-4\n', ["steps.box"]),
    "missing scenario": ('scenario = "nowhere.toml"\n', ["scenario = 'nowhere.toml'", "does not exist"]),
    "not TOML": ('n_start = \n', ["is not valid TOML"]),
    "resamples too few": ('resamples = 3\n', ["resamples: expected an integer >= 10"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_sensitivity_file_is_one_line_and_exit_2(case, tmp_path, capsys):
    text, needles = BAD[case]
    spec = spec_file(tmp_path, text)
    out = tmp_path / "out"
    assert cli.main(["sensitivity", str(spec), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"cranegen: error: {spec}") or "cranegen: error:" in err[0]
    for n in needles:
        assert n in err[0], (n, err[0])
    assert not out.exists()


def test_a_missing_file_and_a_bad_scheduler_are_exit_2(tmp_path, capsys):
    assert cli.main(["sensitivity", str(tmp_path / "none.toml"), "-o", str(tmp_path / "out")]) == 2
    assert cli.main(["sensitivity", "-o", str(tmp_path / "out"), "--scheduler", "http://x:1"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 2
    assert not (tmp_path / "out").exists()


class _Rows(dict):
    """Rows of a sweep that was not run: every run ``ok``, its indicators numbers drawn from its id."""

    def get(self, run_id, default=None):
        if run_id is None:
            return default
        rng = np.random.default_rng(zlib.crc32(str(run_id).encode()))
        keys = [f"{k}_{ph}" for k in ("E_max", "E_mean", "E_dev") for ph in load_spec(None, builtin_machine()).machine.phase_names]
        return {"status": "ok", "wall_time_s": 0.01, **dict(zip(keys, 1.0 + rng.random(len(keys))))}


@pytest.fixture
def counted_runs(monkeypatch):
    """``cranegen sensitivity`` without its sweeps: the runs each round asks for are counted, not run."""
    from contextlib import nullcontext

    from cranegen.study.sensitivity import study
    from cranegen.study.sweep import run

    asked = []

    def sweep(plan, out, **kw):
        asked.append(len(plan.runs))
        return {"executed": len(plan.runs), "diverged": 0}

    monkeypatch.setattr(run, "run_sweep", sweep)
    monkeypatch.setattr(run, "dask_client", lambda *a, **kw: nullcontext())
    monkeypatch.setattr(study, "read_rows", lambda out: _Rows())
    monkeypatch.setattr(study, "write_results", lambda out, spec, results, summary: {})
    return asked


TINY = """
    method = "saltelli"
    parameters = ["rope_EA", "box_size_x"]
    masses = [1000.0]
    n_start = 2
    n_max = 1024
    half_width = 0.0001
    top = 1
    resamples = 20
"""


@pytest.mark.parametrize("budget, rounds", [([], None), (["--samples", "2"], [2]), (["--samples", "4"], [4]),
                                            (["--samples", "2", "--max-samples", "8"], [2, 4, 8]),
                                            (["--max-samples", "4"], [2, 4])])
def test_the_budget_options_set_the_rounds_and_so_the_runs(budget, rounds, tmp_path, capsys, counted_runs):
    """--samples N: one round of N (N·(D+2) points, each on every model and mass); --max-samples: the largest
    N the rounds double to.  The runs are counted as the sweeps are asked for them."""
    spec = spec_file(tmp_path, TINY if budget else TINY.replace("n_max = 1024", "n_max = 16"))
    assert cli.main(["sensitivity", str(spec), "-o", str(tmp_path / "out"), *budget, "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    rounds = rounds or [2, 4, 8, 16]  # the file's budget: n_start up to n_max (the criterion is never met)
    assert [r["N"] for r in s["rounds"]] == rounds
    assert [r["points"] for r in s["rounds"]] == [4 * n for n in rounds]  # N (D + 2), D = 2
    assert [r["runs"] for r in s["rounds"]] == counted_runs
    # every point on the three models at one mass, less the lumped runs a box size does not change
    assert all(4 * n < runs < 3 * 4 * n for n, runs in zip(rounds, counted_runs))
    assert counted_runs == sorted(counted_runs) and len(set(counted_runs)) == len(counted_runs)


@pytest.mark.parametrize("argv, message", [
    (["--samples", "3"], "argument --samples: must be a power of 2 from 2 to 1048576"),
    (["--samples", "1"], "argument --samples: must be a power of 2 from 2 to 1048576"),
    (["--samples", "many"], "argument --samples: must be a power of 2 from 2 to 1048576"),
    (["--max-samples", "2097152"], "argument --max-samples: must be a power of 2 from 2 to 1048576"),
    (["--samples", "8", "--max-samples", "4"], "--max-samples 4 is below --samples 8"),
    (["--max-samples", "32"], "--max-samples 32 is below the first round's N = 64"),
])
def test_a_bad_budget_is_one_line_naming_the_option_and_its_range(argv, message, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["sensitivity", "-o", str(out), "--method", "saltelli", *argv]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cranegen: error: ") and message in err[0], err
    assert captured.out == "" and not out.exists()


def test_the_defaults_are_the_robustness_study_s_17_parameters():
    spec = load_spec(None, builtin_machine(), method="saltelli")
    assert spec.parameters == list(UNCERTAIN) and len(spec.parameters) == 17
    assert spec.steps == DEFAULT_STEPS and spec.masses == (1000.0, 2000.0)
    assert len(cells(spec)) == 3 * 2 * 2 * 5  # tables x masses x rigid models x phases
    b = problem(spec)["bounds"]
    assert all(hi / lo == pytest.approx(1.2 / 0.8) for lo, hi in b)


def test_the_points_of_n_are_the_first_of_2n(tmp_path):
    spec = load_spec(spec_file(tmp_path, 'method = "saltelli"\nparameters = ["rope_EA", "sling_EA", "outrigger_kz"]\n'),
                     builtin_machine())
    a, b = sample(spec, 8), sample(spec, 16)
    assert a.shape == (8 * block(spec), 3)
    np.testing.assert_array_equal(a, b[:len(a)])


def test_the_analysis_finds_the_indices_of_a_known_function(tmp_path):
    # Y = 4 x1 + 2 x2 + 0 x3 on [-1, 1]^3 (linear: S1 = ST = a_i^2 / sum a^2 = 0.8, 0.2, 0)
    spec = load_spec(spec_file(tmp_path, 'method = "saltelli"\nparameters = ["rope_EA", "sling_EA", "outrigger_kz"]\n'
                                         'resamples = 100\n'), builtin_machine())
    pr = problem(spec)
    x = sample(spec, 1024)
    lo = np.array([b[0] for b in pr["bounds"]])
    hi = np.array([b[1] for b in pr["bounds"]])
    u = 2 * (x - lo) / (hi - lo) - 1
    y = 4 * u[:, 0] + 2 * u[:, 1]
    r = analyse(spec, y)
    np.testing.assert_allclose(r["ST"], [0.8, 0.2, 0.0], atol=0.03)
    np.testing.assert_allclose(r["S1"], [0.8, 0.2, 0.0], atol=0.05)
    # the confidence half-width falls as 1/sqrt(N): what growing N buys
    y256 = y[:256 * block(spec)]
    assert top_half_width(spec, r) < 0.7 * top_half_width(spec, analyse(spec, y256))
    y[5] = np.nan  # a failed run costs its whole Saltelli block, not the analysis
    assert analyse(spec, y)["n_used"] == 1023
    assert analyse(spec, np.ones_like(y)) is None  # no variance: no indices


@pytest.mark.slow
# the longest end-to-end runs of `make test` (minutes under load): `make audit` (CI runs it too)
@pytest.mark.audit
def test_a_tiny_study_runs_end_to_end_grows_and_resumes(tmp_path, capsys):
    spec = spec_file(tmp_path, """
        method = "saltelli"
        parameters = ["rope_EA", "box_size_x"]
        masses = [1000.0]
        n_start = 2
        n_max = 4
        half_width = 0.0001
        top = 1
        resamples = 20
        [steps]
        sphere = 1e-3
        box = 1e-3
    """)
    out = tmp_path / "out"
    assert cli.main(["sensitivity", str(spec), "-o", str(out), "--workers", "2", "--json"]) == 0, \
        capsys.readouterr().err
    s = json.loads(capsys.readouterr().out)
    assert [r["N"] for r in s["rounds"]] == [2, 4]  # not met at n_start: doubled up to n_max
    first, second = s["rounds"]
    assert (first["points"], second["points"]) == (2 * 4, 4 * 4)  # N (D + 2)
    # a run per point, model and mass, less those identical to another (a lumped run ignores the box's size)
    assert 2 * 4 < first["runs"] < 2 * 4 * 3 and second["runs"] > first["runs"]
    assert second["ran_now"] == second["runs"] - first["runs"]  # the first round's runs are not rerun
    assert not s["criterion_met"]
    for name in ("sensitivity_heatmap.png", "sensitivity_phase1.png", "sensitivity_phase5.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name  # what they draw: tests/study/sensitivity/test_pce.py
    assert "rope_EA" in (out / "sensitivity.md").read_text()  # its per-cell table names the parameters
    lines = (out / "sensitivity.csv").read_text().splitlines()
    assert lines[0] == "table,mass_kg,variant,phase,parameter,S1,S1_conf,ST,ST_conf"
    assert len(lines) == 1 + 3 * 1 * 2 * 5 * 2  # tables x masses x models x phases x parameters
    # the sphere's cells do not depend on the box's size: ST of box_size_x is 0 there
    sphere_box = [ln.split(",") for ln in lines[1:] if ",sphere," in ln and ",box_size_x," in ln]
    assert sphere_box and all(abs(float(f[7])) < 1e-9 for f in sphere_box if f[7])
    assert set(s["cost"]) == {"lumped", "sphere", "box"}
    # again: nothing runs
    assert cli.main(["sensitivity", str(spec), "-o", str(out), "--workers", "1", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert [r["ran_now"] for r in again["rounds"]] == [0, 0]
