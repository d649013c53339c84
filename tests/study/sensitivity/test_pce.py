"""``cranegen sensitivity --method pce``: the surrogate finds known indices, its options' mistakes are one line
and exit 2, its rounds grow a nested design, and the committed study agrees with the committed Saltelli one."""

from __future__ import annotations

import csv
import json
import textwrap
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import qmc

from cranegen import cli
from cranegen.study.sensitivity import benchmarks, pce
from cranegen.study.sensitivity.compare import agreement, read_saltelli
from cranegen.study.sensitivity.pce_study import design, judge
from cranegen.study.sensitivity.plan import load_spec
from cranegen.study.sensitivity.study import analyse as saltelli_analyse, block, problem, sample
from cranegen.study.cycle.machine import builtin_machine

REPO = Path(__file__).resolve().parents[3]
#: 3-5 inputs: every other degree up to 12 (a few hundred candidate terms), the study's q-norm 0.75
HIGH_DEGREES = (2, 4, 6, 8, 10, 12)


def _sobol(lower, upper, n: int, seed: int = 1) -> np.ndarray:
    return qmc.scale(qmc.Sobol(len(lower), seed=seed).random(n), lower, upper)


def test_pce_finds_the_ishigami_indices_within_0_01_at_512_points():
    lo, hi = benchmarks.ishigami_bounds()
    x = _sobol(lo, hi, 512)
    # every other degree up to 10, the q-norm of the study: the check of `make test` in seconds
    r = pce.analyse(x, benchmarks.ishigami(x), lo, hi, degrees=(2, 4, 6, 8, 10), q_norm=0.75, resamples=50)
    s1, st = benchmarks.ishigami_indices()
    np.testing.assert_allclose(r["S1"], s1, atol=0.01)
    np.testing.assert_allclose(r["ST"], st, atol=0.01)
    assert r["q2"] > 0.999 and r["degree"] >= 8  # sin² x2 and x3⁴ sin x1 need high degrees
    assert np.all(r["ST_conf"] < 0.01)  # the bootstrap says how sure: very, for a function this smooth


def test_saltelli_finds_the_ishigami_indices_inside_its_intervals(tmp_path):
    # the study's own sampler and estimator on three of its parameters, mapped onto [-pi, pi]
    path = tmp_path / "s.toml"
    path.write_text('method = "saltelli"\nparameters = ["rope_EA", "sling_EA", "outrigger_kz"]\nresamples = 100\n')
    spec = load_spec(path, builtin_machine())
    lo, hi = (np.array(b) for b in zip(*problem(spec)["bounds"]))
    u = (sample(spec, 1024) - lo) / (hi - lo) * 2 * np.pi - np.pi
    r = saltelli_analyse(spec, benchmarks.ishigami(u))
    s1, st = benchmarks.ishigami_indices()
    assert np.all(np.abs(r["ST"] - st) <= r["ST_conf"]), (r["ST"], r["ST_conf"], st)
    assert np.all(np.abs(r["S1"] - s1) <= r["S1_conf"]), (r["S1"], r["S1_conf"], s1)
    assert len(u) == 1024 * block(spec)


def test_saltelli_finds_the_g_function_indices_inside_its_intervals(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('method = "saltelli"\nparameters = ["rope_EA", "sling_EA", "outrigger_kz", "wheel_kz", '
                    '"wheel_kxy"]\nresamples = 100\n')
    spec = load_spec(path, builtin_machine())
    lo, hi = (np.array(b) for b in zip(*problem(spec)["bounds"]))
    r = saltelli_analyse(spec, benchmarks.g_function((sample(spec, 1024) - lo) / (hi - lo)))
    s1, st = benchmarks.g_indices()
    assert np.all(np.abs(r["ST"] - st) <= r["ST_conf"]), (r["ST"], r["ST_conf"], st)
    assert np.all(np.abs(r["S1"] - s1) <= r["S1_conf"]), (r["S1"], r["S1_conf"], s1)


@pytest.mark.audit  # ~20-40 s: a degree-12 expansion in 5 inputs
@pytest.mark.parametrize("n", [512, 1024])
def test_pce_finds_the_g_function_indices(n):
    """a = (0, 1, 4.5, 9, 99): x1's factor |4 x1 - 2| is a kink, which a polynomial approximates slowly."""
    # measured at 512 points: S1 within 0.0077, ST within 0.0053 (degree 12, Q² 0.998)
    lo, hi = benchmarks.g_bounds()
    x = _sobol(lo, hi, n)
    # with q_norm = 1 (every interaction up to degree 12) S1 of x1 misses by 0.0102 at 512 points
    r = pce.analyse(x, benchmarks.g_function(x), lo, hi, degrees=HIGH_DEGREES, q_norm=0.75, resamples=50)
    s1, st = benchmarks.g_indices()
    np.testing.assert_allclose(r["ST"], st, atol=0.01)
    np.testing.assert_allclose(r["S1"], s1, atol=0.01)
    assert np.argsort(-r["ST"]).tolist() == [0, 1, 2, 3, 4]


def test_a_constant_output_has_no_indices_and_a_small_design_no_interval():
    x = _sobol([0, 0, 0], [1, 1, 1], 16)
    assert pce.analyse(x, np.ones(16), [0, 0, 0], [1, 1, 1]) is None
    # 6 points for a degree-2 expansion: a resample rarely has more distinct points than terms
    y = x[:6, 0] + x[:6, 1] ** 2 + x[:6, 0] * x[:6, 2]
    r = pce.analyse(x[:6], y, [0, 0, 0], [1, 1, 1], degrees=(1, 2), resamples=20)
    assert r is None or not np.all(np.isfinite(r["ST_conf"])) or r["terms"] < 4


def spec_file(tmp_path, text: str) -> Path:
    path = tmp_path / "sens.toml"
    path.write_text(textwrap.dedent(text))
    return path


SALTELLI_CSV = "table,mass_kg,variant,phase,parameter,S1,S1_conf,ST,ST_conf\n"
BAD = {
    "unknown method in the file": ('method = "lars"\n', [], ["method: expected one of pce, saltelli", "'lars'"]),
    "method not a string": ('method = 3\n', [], ["method: expected one of pce, saltelli", "got 3"]),
    "degree zero": ('degree = 0\n', [], ["degree: expected an integer >= 1 and <= 12", "got 0"]),
    "degree too high": ('degree = 13\n', [], ["degree: expected an integer >= 1 and <= 12", "got 13"]),
    "degree not whole": ('degree = 2.5\n', [], ["degree: expected an integer", "got 2.5"]),
    "q_norm zero": ('q_norm = 0\n', [], ["q_norm: expected a number > 0 and <= 1"]),
    "q_norm above 1": ('q_norm = 1.5\n', [], ["q_norm: expected a number > 0 and <= 1", "got 1.5"]),
    "q2 above 1": ('q2 = 1.2\n', [], ["q2: expected a number > 0 and <= 1", "got 1.2"]),
    "q2_share negative": ('q2_share = -0.1\n', [], ["q2_share: expected a number >= 0 and <= 1"]),
    "second_order under pce": ('second_order = true\n', [], ["second_order: a key of method saltelli",
                                                              "this study's method is pce"]),
    "a pce key under --method saltelli": ('degree = 3\n', ["--method", "saltelli"],
                                          ["degree: a key of method pce", "is saltelli (--method)"]),
    "a pce key under the file's saltelli": ('method = "saltelli"\nq2 = 0.9\n', [],
                                            ["q2: a key of method pce", "is saltelli (method)"]),
    "--method unknown": ('', ["--method", "lars"], ["argument --method: invalid choice: 'lars'", "pce", "saltelli"]),
    "--compare missing": ('', ["--compare", "{tmp}/nowhere"], ["--compare", "nowhere", "does not exist",
                                                                "a Saltelli study's folder"]),
    "--compare not a Saltelli csv": ('', ["--compare", "{tmp}/other.csv"], ["--compare", "not a Saltelli study's "
                                                                             "sensitivity.csv", "expected the columns"]),
    "--compare missing cells": ('', ["--compare", "{tmp}/few.csv"], ["--compare", "has no rows for"]),
    "--compare under saltelli": ('method = "saltelli"\n', ["--compare", "{tmp}/few.csv"],
                                 ["--compare is for --method pce", "method is saltelli"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_pce_option_is_one_line_and_exit_2(case, tmp_path, capsys):
    text, argv, needles = BAD[case]
    (tmp_path / "other.csv").write_text("a,b\n1,2\n")
    (tmp_path / "few.csv").write_text(SALTELLI_CSV + "2,1000,sphere,1,hang_depth,0.7,0.3,0.76,0.28\n")
    out = tmp_path / "out"
    spec = [str(spec_file(tmp_path, text))] if text else []
    assert cli.main(["sensitivity", *spec, "-o", str(out), *(a.format(tmp=tmp_path) for a in argv)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cranegen: error: "), err
    for n in needles:
        assert n in err[0], (n, err[0])
    assert captured.out == "" and not out.exists()


def test_the_design_of_n_is_the_first_of_2n_and_fills_the_ranges():
    spec = load_spec(None, builtin_machine())
    assert spec.method == "pce" and spec.n_start == 128  # the default method, and its first round
    a, b = design(spec, 64), design(spec, 128)
    np.testing.assert_array_equal(a, b[:64])
    lo, hi = np.array(problem(spec)["bounds"]).T
    assert np.all(b >= lo) and np.all(b <= hi)
    # space-filling: every parameter's range has points in each of its 8 equal bins
    bins = np.floor((b - lo) / (hi - lo) * 8).astype(int)
    assert all(len(set(bins[:, j])) == 8 for j in range(b.shape[1]))


def _result(q2, st, conf):
    st = np.asarray(st, float)
    return {"q2": q2, "ST": st, "ST_conf": np.full_like(st, conf), "S1": st, "S1_conf": np.full_like(st, conf)}


def test_the_verdict_counts_only_good_cells_and_their_share():
    spec = load_spec(None, builtin_machine())
    d = len(spec.parameters)
    st = np.linspace(1, 0, d)
    results = {("a",): _result(0.99, st, 0.04), ("b",): _result(0.5, st, 0.4), ("c",): None}
    v = judge(spec, results)
    assert v["cells_good"] == 1 and v["cells_without_variance"] == 1 and v["good_share"] == pytest.approx(1 / 3)
    assert v["criterion_met"] and not v["share_met"]  # the poor cell's 0.4 does not count; the share does
    results[("a",)]["ST_conf"][2] = 0.06  # third largest ST: inside the top 5
    assert not judge(spec, results)["criterion_met"]


def test_the_agreement_counts_the_saltelli_top_entries_whose_interval_holds_the_pce_index():
    spec = load_spec(None, builtin_machine())
    d = len(spec.parameters)
    st = np.linspace(1, 0, d)
    sal = {("c",): _result(0.0, st, 0.1)}
    pce_st = st.copy()
    pce_st[[0, 1]] += [0.05, 0.2]  # the first inside its interval, the second outside
    a = agreement(spec, {("c",): _result(0.99, pce_st, 0.01)}, sal)
    assert a["entries"] == 5 and a["ST_inside_share"] == pytest.approx(4 / 5)
    # material entries: Saltelli ST >= the target half-width 0.05 (st[k] = 1 - k/16: all five top ones)
    assert a["entries_material"] == 5 and a["ST_material_inside_share"] == pytest.approx(4 / 5)
    sal[("c",)]["ST"][2:5] = 0.01  # three of the top five now immaterial (the rest stay below them)
    sal[("c",)]["ST"][5:] = 0.0
    a = agreement(spec, {("c",): _result(0.99, pce_st, 0.01)}, sal)
    assert a["entries"] == 5 and a["entries_material"] == 2 and a["ST_material_inside_share"] == pytest.approx(1 / 2)


class _NoRows(dict):
    def get(self, run_id, default=None):
        return default


def test_the_rounds_double_the_points_and_run_each_point_on_every_model(tmp_path, capsys, monkeypatch):
    from contextlib import nullcontext

    from cranegen.study.sensitivity import pce_study
    from cranegen.study.sweep import run

    asked = []
    monkeypatch.setattr(run, "run_sweep", lambda plan, out, **kw: asked.append(len(plan.runs)) or
                        {"executed": len(plan.runs), "diverged": 0})
    monkeypatch.setattr(run, "dask_client", lambda *a, **kw: nullcontext())
    monkeypatch.setattr(pce_study, "read_rows", lambda out: _NoRows())
    monkeypatch.setattr(pce_study, "fit_cells", lambda spec, x, outputs, cluster=None: {
        c: _result(0.5, np.ones(len(spec.parameters)), 0.1) for c in outputs})  # never good: grows to n_max
    monkeypatch.setattr(pce_study, "write_pce_results", lambda *a: {})
    spec = spec_file(tmp_path, 'parameters = ["rope_EA", "box_size_x"]\nmasses = [1000.0]\nn_start = 8\n'
                               'n_max = 32\n')
    assert cli.main(["sensitivity", str(spec), "-o", str(tmp_path / "out"), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert [r["N"] for r in s["rounds"]] == [8, 16, 32] and s["method"] == "pce"
    # every point differs in rope_EA, which all three models have: one run per point and model
    assert asked == [3 * 8, 3 * 16, 3 * 32] == [r["runs"] for r in s["rounds"]]
    assert not s["share_met"]


def _committed(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_the_committed_pce_study_meets_its_criterion_and_agrees_with_the_saltelli_study():
    """docs/sensitivity/ (PCE) against docs/sensitivity/saltelli/ (N = 64): read back, re-judged, re-compared."""
    spec = load_spec(None, builtin_machine())
    summary = json.loads((REPO / "docs/sensitivity/sensitivity.json").read_text())
    assert summary["method"] == "pce" and summary["parameters"] == spec.parameters
    index = {n: k for k, n in enumerate(spec.parameters)}
    results = {}
    for ln in _committed(REPO / "docs/sensitivity/sensitivity.csv"):
        cell = (int(ln["table"]), float(ln["mass_kg"]), ln["variant"], int(ln["phase"]))
        r = results.setdefault(cell, {k: np.full(len(index), np.nan) for k in ("S1", "S1_conf", "ST", "ST_conf")})
        for k in ("S1", "S1_conf", "ST", "ST_conf"):
            r[k][index[ln["parameter"]]] = float(ln[k])
        r["q2"] = float(ln["q2"])
    assert len(results) == 60
    verdict = judge(spec, results)
    assert verdict["criterion_met"] and verdict["cells_good"] == summary["rounds"][-1]["cells_good"]
    a = agreement(spec, results, read_saltelli(REPO / "docs/sensitivity/saltelli", spec))
    assert a["entries"] == 60 * 5 and a["S1_inside_share"] >= 0.9, a
    assert a == pytest.approx({k: v for k, v in summary["saltelli"].items() if k != "source"})  # as written


@pytest.mark.xfail(strict=True, reason="issue 34's bar for ST on all top-5 entries is not met: 61 % of the Saltelli "
                                       "top-5 ST intervals hold the PCE ST; the misses are entries whose Saltelli ST "
                                       "is ~0 with an interval ~0 wide (docs/sensitivity/README.md)")
def test_the_committed_pce_st_lie_inside_the_saltelli_intervals_for_90_percent_of_the_top_5():
    summary = json.loads((REPO / "docs/sensitivity/sensitivity.json").read_text())
    assert summary["saltelli"]["ST_inside_share"] >= 0.9


def test_the_committed_pce_st_lie_inside_the_saltelli_intervals_where_the_saltelli_st_is_material():
    """Of the Saltelli top-5 entries with ST >= the target half-width (0.05), >= 90 % hold the PCE ST."""
    summary = json.loads((REPO / "docs/sensitivity/sensitivity.json").read_text())
    a = summary["saltelli"]
    assert a["entries_material"] >= 100 and a["ST_material_inside_share"] >= 0.9, a


def test_the_bootstrap_s_indices_from_coefficients_are_openturns_indices():
    """The refits' indices (squared coefficients summed per input) equal OpenTURNS' on the full fit."""
    lo, hi = benchmarks.g_bounds()
    x = _sobol(lo, hi, 256)
    s = pce.fit(x, benchmarks.g_function(x), lo, hi, degrees=(1, 2, 3, 4), q_norm=1.0)
    only, nonzero = pce.variance_shares(s._result)
    s1, st = pce.indices_of(np.array(s._result.getCoefficients())[:, 0], only, nonzero)
    np.testing.assert_allclose(s1, s.S1, atol=1e-12)
    np.testing.assert_allclose(st, s.ST, atol=1e-12)
    assert s.terms > 5 and np.all(st >= s1 - 1e-12)


@pytest.mark.slow
@pytest.mark.audit  # real runs: a minute or more under load
def test_a_tiny_pce_study_runs_end_to_end_marks_its_cells_and_resumes(tmp_path, capsys):
    spec = spec_file(tmp_path, """
        parameters = ["hang_depth", "box_size_x"]
        masses = [1000.0]
        n_start = 8
        n_max = 16
        q2_share = 1.0
        half_width = 0.0001
        degree = 2
        resamples = 30
        [steps]
        sphere = 1e-3
        box = 1e-3
    """)
    out = tmp_path / "out"
    assert cli.main(["sensitivity", str(spec), "-o", str(out), "--workers", "2", "--json"]) == 0, \
        capsys.readouterr().err
    s = json.loads(capsys.readouterr().out)
    assert [r["N"] for r in s["rounds"]] == [8, 16] and not s["criterion_met"]
    assert [r["ran_now"] for r in s["rounds"]] == [3 * 8, 3 * 8]  # the second round runs only its new points
    lines = (out / "sensitivity.csv").read_text().splitlines()
    assert lines[0] == "table,mass_kg,variant,phase,parameter,S1,S1_conf,ST,ST_conf,q2,good"
    assert len(lines) == 1 + 3 * 1 * 2 * 5 * 2
    cells_csv = (out / "sensitivity_cells.csv").read_text().splitlines()
    good = sum(ln.split(",")[7] == "true" for ln in cells_csv[1:])
    assert good == s["rounds"][-1]["cells_good"] and len(cells_csv) == 1 + 30
    md = (out / "sensitivity.md").read_text()
    assert md.count("**poor surrogate**") == 30 - good - s["rounds"][-1]["cells_without_variance"]
    # the sphere's runs do not read the box's size: its cells' surrogates leave it out, good or poor
    sphere_box = [f for f in (ln.split(",") for ln in lines[1:]) if f[2] == "sphere" and f[4] == "box_size_x"]
    assert len(sphere_box) == 3 * 5 and all(float(f[5]) == float(f[7]) == 0.0 for f in sphere_box), sphere_box
    box_box = [f for f in (ln.split(",") for ln in lines[1:]) if f[2] == "box" and f[4] == "box_size_x"]
    assert any(float(f[7]) > 0 for f in box_box)  # the box's own size is not left out
    assert cli.main(["sensitivity", str(spec), "-o", str(out), "--workers", "1", "--json"]) == 0
    assert [r["ran_now"] for r in json.loads(capsys.readouterr().out)["rounds"]] == [0, 0]


def test_the_figures_mark_a_poor_cell_and_draw_the_saltelli_estimate_beside_it(tmp_path):
    """Read back from the Figures: each bar is its cell's ST, a poor cell's bars are hatched with its Q² in the
    legend and the Saltelli estimate beside them; the heat map's image is the ST of every cell."""
    import matplotlib.pyplot as plt

    from cranegen.study.sensitivity import figures
    from cranegen.study.sensitivity.study import cells

    spec = load_spec(None, builtin_machine())
    d = len(spec.parameters)
    rng = np.random.default_rng(3)
    results = {c: _result(0.99, rng.uniform(0, 1, d), 0.02) for c in cells(spec)}
    poor = (2, 1000.0, "box", 5)
    results[poor] = {**_result(0.6, np.linspace(0.5, 0, d), 0.1), "saltelli_ST": np.linspace(0.8, 0, d),
                     "saltelli_ST_conf": np.full(d, 0.2)}
    series = [(v, m) for v in spec.variants if v != "lumped" for m in spec.masses]
    for phase in (4, 5):
        fig = figures.phase_bars_figure(spec, results, phase)
        try:
            assert len(fig.axes) == 3  # Tables 2, 3, 4
            for ax, table in zip(fig.axes, (2, 3, 4)):
                bars = [c for c in ax.containers if hasattr(c, "patches")]
                assert len(bars) == len(series)
                for container, (v, m) in zip(bars, series):
                    r = results[(table, m, v, phase)]
                    np.testing.assert_allclose([b.get_height() for b in container], r["ST"])
                    is_poor = (table, m, v, phase) == poor
                    assert {b.get_hatch() for b in container} == ({"//"} if is_poor else {None})
                labels = ax.get_legend_handles_labels()[1]
                crosses = [ln for ln in ax.lines if ln.get_marker() == "x"]
                if (table, phase) == poor[::3]:
                    assert "box, 1000 kg (poor: Q² 0.60)" in labels and "box, 1000 kg: Saltelli" in labels
                    assert len(crosses) == 1
                    np.testing.assert_allclose(crosses[0].get_ydata(), results[poor]["saltelli_ST"])
                else:
                    assert not crosses and not any("poor" in lab or "Saltelli" in lab for lab in labels)
        finally:
            plt.close(fig)
    fig = figures.heatmap_figure(spec, results)
    try:
        ax = fig.axes[0]
        image = np.asarray(ax.images[0].get_array())
        assert image.shape == (d, len(results))
        for j, cell in enumerate(results):
            np.testing.assert_allclose(image[:, j], np.clip(results[cell]["ST"], 0, 1))
        poor_labels = [t.get_text() for t in ax.get_xticklabels() if "poor" in t.get_text()]
        assert poor_labels == ["T2 1000 box p5 (poor Q² 0.60)"]
    finally:
        plt.close(fig)
    assert figures.draw_heatmap(tmp_path / "h.png", spec, results).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_each_models_cells_are_fitted_on_the_parameters_its_runs_read():
    """The sphere's runs (and the lumped mass's) do not read the box's size or its slings; the box's do not
    read the sphere's radius: those are left out of the cells' inputs, and only those."""
    from cranegen.study.sensitivity.pce_study import cell_inputs

    spec = load_spec(None, builtin_machine())
    names = spec.parameters
    inputs = {v: {names[j] for j in js} for v, js in cell_inputs(spec).items()}
    assert set(inputs) == {"sphere", "box"}
    box_only = {"box_size_x", "box_size_y", "box_size_z", "sling_EA", "sling_damping"}
    assert inputs["sphere"] == set(names) - box_only
    assert inputs["box"] == set(names) - {"sphere_radius"}
