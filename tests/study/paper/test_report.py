"""The study end to end on a short cycle: the report's tables are simulate's indicators, a run's files hold
its series and its summary, the step study compares with its finest step."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from cranegen.study.cycle.indicators import INDICATOR_KEYS, relative_deviation
from cranegen.study.cycle.results import columns, summary, write_run
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.cycle.simulation import simulate
from cranegen.study.cycle.convergence import convergence_study, format_study
from cranegen.study.paper.report import run_report
from cranegen.study.cycle.machine import builtin_machine

pytestmark = pytest.mark.slow

SHORT = {"cycle": {"lifting": [0.0, 0.05], "telescoping": [0.05, 0.1], "lowering": [0.1, 0.15],
                   "rotation": [0.15, 0.2], "swinging": [0.2, 0.25]},
         "strokes": {"d1_column_deg": [90.0, 89.0], "d2_cylinder1_m": [0.38, 0.385],
                     "d3_cylinder2_m": [1.12, 1.115], "d4_telescope_m": [1.42, 1.415]},
         # the moves fill their short phases: no rests
         "motion": {k: {"rest_before": 0.0, "rest_after": 0.0, "ramp": 0.5}  # cycloids
                    for k in ("d1_column_deg", "d2_cylinder1_m", "d3_cylinder2_m", "d4_telescope_m")},
         "integration": {"step_box_s": 5e-4},
         # the spec's hang depth, not the calibration's: the step study's convergence below is measured with
         # the short cycle's slack rope, whose kink falls where the rope's length puts it in the step grid
         "parameters": {"hang_depth": 1.615}}
VARIANTS = ("lumped", "box")
MASSES = (1000.0, 1500.0)


@pytest.fixture(scope="module")
def short():
    return default_scenario(builtin_machine()).with_changes(SHORT, "tests")


@pytest.fixture(scope="module")
def report(short, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return out, run_report(out, short, jobs=1, variants=VARIANTS, masses=MASSES, log=lambda *a: None)


@pytest.fixture(scope="module")
def direct(short):
    """``simulate`` of every case on its own: what the report must tabulate."""
    return {(v, m): simulate(v, short.with_changes({"load": {"mass_kg": m}}, "tests")).indicators()
            for v in VARIANTS for m in MASSES}


def test_the_records_are_simulate_s_indicators(report, direct):
    _out, s = report
    assert s["variants"] == list(VARIANTS) and s["masses_kg"] == list(MASSES)
    assert len(s["records"]) == len(VARIANTS) * len(MASSES) * 5
    for r in s["records"]:
        want = direct[(r["variant"], r["mass_kg"])][r["phase"] - 1]
        assert r["name"] == want["name"]
        for k in INDICATOR_KEYS:
            assert r[k] == want[k], (r["variant"], r["mass_kg"], r["phase"], k)  # the same run: equal


def test_the_deltas_are_eq7_against_the_lumped_mass(report, direct):
    _out, s = report
    for r in s["records"]:
        for k in INDICATOR_KEYS:
            if r["variant"] == "lumped":
                assert r.get(f"delta_{k}") is None
            else:
                ref = direct[("lumped", r["mass_kg"])][r["phase"] - 1][k]
                assert r[f"delta_{k}"] == pytest.approx(relative_deviation(r[k], ref), rel=1e-12)


@pytest.mark.parametrize("number, key", [(2, "E_max"), (3, "E_mean"), (4, "E_dev")])
def test_the_csv_tables_hold_the_same_numbers(report, direct, number, key):
    out, _s = report
    rows = list(csv.DictReader((out / f"table{number}.csv").open()))
    assert len(rows) == len(VARIANTS) * len(MASSES) * 5
    for row in rows:
        want = direct[(row["variant"], float(row["mass_kg"]))][int(row["phase"]) - 1][key] / 1e3
        assert float(row["value_kJ"]) == pytest.approx(want, abs=5e-5)  # written with 4 decimals
        assert row["value_kJ"] == f"{want:.4f}"


def test_every_run_and_figure_is_written(report, direct):
    out, s = report
    names = {p.split("/")[-1] for p in s["files"]}
    assert {"table2.csv", "table3.csv", "table4.csv", "tables.md", "fig3_drives.png", "fig4_kinetic_energy.png",
            "fig4_kinetic_energy_1500kg.png", "fig5_mean.png", "fig6_deviation.png", "fig7_mean_per_phase.png",
            "fig8_deviation_per_phase.png", "fig9_delta.png"} == names
    for f in s["files"]:
        if f.endswith(".png"):
            assert open(f, "rb").read(8) == b"\x89PNG\r\n\x1a\n", f
    for (v, m), ind in direct.items():
        run = json.loads((out / "runs" / f"{v}_{int(m)}kg" / "summary.json").read_text())
        assert run["complete"] and run["phases"] == ind
    assert json.loads((out / "summary.json").read_text())["records"] == s["records"]
    text = (out / "tables.md").read_text()
    assert text.count("Table ") == 3 and "lumped mass" in text and "box" in text


def test_a_run_s_files_hold_its_series_and_summary(short, tmp_path):
    run = simulate("lumped", short)
    s = write_run(run, tmp_path / "run")
    names, units, data = columns(run)
    assert names[0] == "t" and len(names) == len(units) == data.shape[1] and data.shape[0] == len(run.t)
    npz = np.load(tmp_path / "run" / "timeseries.npz")
    assert [str(n) for n in npz["names"]] == names and [str(u) for u in npz["units"]] == units
    np.testing.assert_array_equal(npz["data"], data)
    with (tmp_path / "run" / "timeseries.csv").open() as f:
        header = next(csv.reader(f))
        first = [float(x) for x in next(csv.reader(f))]
    assert header == [f"{n} [{u}]" for n, u in zip(names, units)]
    np.testing.assert_allclose(first, data[0], rtol=1e-15, atol=0)
    on_disk = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(s)) and s == summary(run)
    assert on_disk["phases"] == run.indicators() and on_disk["mass_kg"] == short.mass
    assert on_disk["simulated_s"] == pytest.approx(short.t_end)


def test_the_step_study_compares_with_the_finest_step(short):
    study = convergence_study("lumped", short, steps=(1e-3, 5e-4, 2.5e-4), log=lambda *a: None)
    assert study["reference_step_s"] == 2.5e-4 and [r["step_s"] for r in study["rows"]] == [1e-3, 5e-4, 2.5e-4]
    finest = study["rows"][-1]
    assert finest["phases"] == simulate("lumped", short, step=2.5e-4).indicators()
    for r in study["rows"]:
        assert r["complete"]
        for ch, a, b in zip(r["relative_change_percent"], r["phases"], finest["phases"]):
            for k in INDICATOR_KEYS:
                assert ch[k] == pytest.approx(100 * (a[k] - b[k]) / b[k], rel=1e-12, abs=1e-300)
    assert all(v == 0.0 for ch in finest["relative_change_percent"] for v in ch.values())
    # RK4: the change against the finest step shrinks as h grows smaller, in the lifting phase. The short
    # cycle's 0.05 s moves accelerate the hook far beyond g, so the rope goes slack at t = 0.047 s; after
    # that the slack rope's kinks (tension = max(0, ...)) make the later phases' changes irregular in h at
    # the 1e-4 level (phase 5's E_max changes by 0.003 %, 0.07 %, 0.01 % at h = 1e-3, 5e-4, 1.25e-4 s)
    worst = [max(abs(v) for v in r["relative_change_percent"][0].values()) for r in study["rows"][:2]]
    assert worst[1] < worst[0] / 4 and math.isfinite(worst[0])
    text = format_study(study)
    assert text.splitlines()[0].startswith("Step-size study, lumped, 1000 kg") and "E_max" in text
