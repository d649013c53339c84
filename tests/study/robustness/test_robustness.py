"""The robustness study: consistent geometry, δ from paired runs, the files it writes."""

from __future__ import annotations

import csv
import json
import math

import pytest

from cranegen.study.robustness import plan as rp
from cranegen.study.robustness import study as rb
from cranegen.study.cycle.indicators import relative_deviation
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.cycle.machine import builtin_machine

from conftest import coarse_scenario


def test_lengths_keep_every_load_hanging_at_one_depth():
    """A machine with rope lengths of its own (the nominal crane): the depth becomes each load's lengths."""
    d = {"hang_depth": 1.615, "sphere_radius": 0.4, "box_size_x": 1.2, "box_size_y": 0.8, "box_size_z": 0.6,
         "sling_length": 1.4997, "_hang_is_parameter": False}
    # the defaults give the model's own lengths
    assert rp.lengths("lumped", {"hang_depth": 1.615}, d) == {"rope_length": 1.615}
    assert rp.lengths("sphere", {"hang_depth": 1.615}, d)["rope_length"] == pytest.approx(1.215, abs=1e-12)
    assert rp.lengths("box", {"hang_depth": 1.615}, d)["sling_length"] == pytest.approx(1.4997, abs=1e-12)
    # a deeper hang or a bigger load moves the lengths so the centre stays at the depth
    D, R = 1.9, 0.45
    assert rp.lengths("sphere", {"hang_depth": D, "sphere_radius": R}, d)["rope_length"] == pytest.approx(D - R)
    a, b, c = 1.3, 0.7, 0.5
    sling = rp.lengths("box", {"hang_depth": D, "box_size_x": a, "box_size_y": b, "box_size_z": c}, d)["sling_length"]
    exact = math.sqrt((D - c / 2) ** 2 + (a / 2) ** 2 + (b / 2) ** 2)
    # the lengths are scaled by 1.4997/1.49974 (the spec rounds the default sling): 2.8e-5 relative
    assert sling == pytest.approx(exact * 1.4997 / math.sqrt((1.615 - 0.3) ** 2 + 0.6 ** 2 + 0.4 ** 2), rel=1e-12)
    assert rp.lengths("lumped", {"rope_EA": 1.0}, d) == {}


def test_the_calibrated_crane_varies_its_hang_depth_as_a_parameter():
    """The default machine declares hang_depth (its ropes and its column mount follow): it is varied as is."""
    d = rp.parameter_defaults(builtin_machine())
    assert d["_hang_is_parameter"] and "rope_length" not in d
    assert rp.variant_point("lumped", {"hang_depth": 1.9}, d) == {"hang_depth": 1.9}
    box = rp.variant_point("box", {"hang_depth": 1.9}, d)
    assert box["sling_length"] == pytest.approx(math.sqrt((1.9 - 0.3) ** 2 + 0.6 ** 2 + 0.4 ** 2), rel=1e-15)


def test_the_timing_study_runs_every_variant_through_each_calibration_fit():
    from cranegen.study.calibration.calibrate import committed
    from cranegen.study.calibration.unknowns import Space

    base = default_scenario(builtin_machine())
    space = Space(base.machine)
    fits = [rb._fit_changes(space, v) for v in committed()["band_fits"][:2]]
    study = rb.timing_cases_study(base, fits)
    by_id = {r.run_id: r for r in study.plan.runs}
    for k, changes in enumerate(fits):
        for v in base.machine.variants:
            for m in rb.MASSES:
                run = by_id[study.ids[(k, v, m)]]
                assert run.scenario_data["cycle"] == base.with_changes(changes, "test").data["cycle"]
                assert run.scenario_data["load"]["mass_kg"] == m
    assert len(study.plan.runs) == len(fits) * len(base.machine.variants) * len(rb.MASSES)


def test_the_parameter_study_pairs_every_variant_at_one_sample():
    study = rb.parameter_study(default_scenario(builtin_machine()), samples=3, seed=2)
    keys = set(study.ids)
    for s in ["nominal", 0, 1, 2]:
        for v in ("lumped", "sphere", "box"):
            for m in rb.MASSES:
                assert (s, v, m) in keys
    by_id = {r.run_id: r for r in study.plan.runs}
    box, lumped = by_id[study.ids[(1, "box", 1000.0)]], by_id[study.ids[(1, "lumped", 1000.0)]]
    # the support stiffness of sample 1 is the same for both; the box has no rope
    assert box.values["outrigger_kz"] == lumped.values["outrigger_kz"]
    assert box.values["hang_depth"] == lumped.values["hang_depth"]  # one depth for every load
    assert "sling_length" in box.values and "sling_length" not in lumped.values
    assert len(study.plan.runs) == 4 * 3 * 2


@pytest.mark.slow
@pytest.mark.audit
def test_a_small_study_end_to_end(tmp_path):
    """Two samples, two calibration fits, one tornado parameter: the files, and the nominal δ of Table 2."""
    from distributed import Client, LocalCluster

    scenario = coarse_scenario()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        s = rb.robustness(tmp_path, scenario, samples=2, client=client, tornado_parameters=("hang_depth",),
                          max_kept=2, progress=False, log=lambda *a: None)
    for name in ("robustness.csv", "robustness_timing.csv", "robustness_parameters.csv", "tornado.csv",
                 "robustness.md", "robustness.json", "robustness_table2.png", "tornado.png"):
        assert (tmp_path / name).is_file(), name
    with open(tmp_path / "robustness.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == rb.CSV_COLUMNS
    assert len(rows) == 3 * 2 * 2 * 5  # tables x masses x rigid variants x phases
    cell = next(r for r in rows if r["table"] == "2" and r["mass_kg"] == "1000" and r["variant"] == "box"
                and r["phase"] == "4")
    assert int(cell["n"]) == s["timings_kept"] + 2
    assert float(cell["delta_min"]) <= float(cell["delta_median"]) <= float(cell["delta_max"])
    # the nominal δ equals the one of two plain simulations
    from cranegen.study.cycle.simulation import simulate

    e = {v: simulate(v, scenario).indicators()[3]["E_max"] for v in ("lumped", "box")}
    summary = json.loads((tmp_path / "robustness.json").read_text())
    stated = next(c for c in summary["conclusions"] if c["statement"].startswith("Table 2, 1000 kg, box, phase 4"))
    assert f"({relative_deviation(e['box'], e['lumped']):+.2f} %)" in stated["statement"]
    assert s["timings_kept"] == 2 and summary["calibration"]["worst_error_percent"] > 0


# --- the budget options: what `--samples 2 --timing-samples 1` runs --------------------------------

def _counted_robustness(monkeypatch, tmp_path, capsys, *options):
    """`cranegen robustness` with the sweeps replaced by a counter: the runs each study would make."""
    import contextlib

    from cranegen import cli
    from cranegen.study.sweep import run as sweep_run

    runs, labels = {}, []

    def counting_sweep(plan, out, **kw):
        runs[out.name] = len(plan.runs)
        labels.append(kw.get("label"))
        return {}

    monkeypatch.setattr(sweep_run, "run_sweep", counting_sweep)
    monkeypatch.setattr(sweep_run, "dask_client", lambda *a, **k: contextlib.nullcontext())
    rc = cli.main(["robustness", "-o", str(tmp_path / "rb"), *options])
    captured = capsys.readouterr()
    # each sweep's progress says which part of the study it is
    assert rc != 0 or labels == ["robustness 1/3 timing", "robustness 2/3 parameters", "robustness 3/3 tornado"]
    return rc, runs, captured


def test_small_budgets_make_few_runs(monkeypatch, tmp_path, capsys):
    rc, runs, out = _counted_robustness(monkeypatch, tmp_path, capsys, "--samples", "2", "--timing-samples", "1",
                                        "--tornado-parameters", "hang_depth")
    assert rc == 0, out.err
    variants, masses = 3, len(rb.MASSES)
    assert runs == {"timing": 1 * variants * masses,             # one calibration fit
                    "parameters": (2 + 1) * variants * masses,   # two samples and the nominal point
                    "tornado": (1 + 2 * 1) * variants}           # the nominal point, one parameter low and high
    assert sum(runs.values()) == 33 < 180
    # the budget is said before the first run, with the option that sets each part
    assert (f"robustness: 33 runs — timing 6 (--timing-samples), parameters 18 (--samples), tornado 9 "
            f"(--tornado-parameters)") in out.err


def test_the_default_budget_runs_every_fit_sample_and_parameter(monkeypatch, tmp_path, capsys):
    """The counter can fail: without the options the same study plans many more runs."""
    from cranegen.study.calibration.calibrate import committed

    rc, runs, out = _counted_robustness(monkeypatch, tmp_path, capsys, "--samples", "4")
    assert rc == 0, out.err
    fits = min(rb.MAX_KEPT, len(committed()["band_fits"]))
    assert runs["timing"] == fits * 3 * len(rb.MASSES) and runs["parameters"] == 5 * 3 * len(rb.MASSES)
    # a parameter a variant lacks leaves that variant's run the nominal one (one run, not three): at least
    # one variant per parameter at -20 % and +20 %, at most all three
    n = len(rb.uncertain_parameters(builtin_machine()))
    assert 3 + 2 * n <= runs["tornado"] <= (1 + 2 * n) * 3 and n == 17


def test_the_parser_default_is_the_study_s():
    from cranegen.cli import build_parser

    args = build_parser().parse_args(["robustness", "-o", "x"])
    assert args.timing_samples == rb.MAX_KEPT and args.tornado_parameters is None


def test_an_unknown_tornado_parameter_is_one_line(tmp_path, capsys):
    from cranegen import cli

    out = tmp_path / "rb"
    assert cli.main(["robustness", "-o", str(out), "--tornado-parameters", "rope_ea"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'rope_ea'" in err[0] and "did you mean 'rope_EA'" in err[0] and "allowed:" in err[0]
    assert not out.exists()
