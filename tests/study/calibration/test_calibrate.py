"""The calibration to the paper's lumped rows: targets, unknowns, the search on a problem with a known
answer, a tiny end-to-end run (in process and on Dask, resumed), and the committed result."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cranegen.errors import UserError
from cranegen.study.cycle.machine import builtin_machine
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.calibration import calibrate as cal
from cranegen.study.calibration.search import Problem, refine, worst
from cranegen.study.calibration.targets import all_targets, select
from cranegen.study.calibration.unknowns import Space

ROOT = Path(__file__).resolve().parents[3]
PHASES = ("lifting", "telescoping", "lowering", "rotation", "swinging")


def test_the_thirty_targets_and_their_filters():
    t = all_targets()
    assert len(t) == 30 and len({x.key for x in t}) == 30
    assert [x.key for x in select("E_max,1000", PHASES)] == [f"E_max_p{k}_1000kg" for k in range(1, 6)]
    assert {x.phase for x in select("E_mean,telescoping,p5", PHASES)} == {2, 5}
    assert {x.indicator for x in select("E_mean,telescoping,p5", PHASES)} == {"E_mean"}
    # the paper's 2000 kg row is about twice the 1000 kg one: a check that the file was read as printed
    for a in select("1000", PHASES):
        b = next(x for x in t if (x.indicator, x.phase, x.mass) == (a.indicator, a.phase, 2000.0))
        assert 1.9 < b.value / a.value < 2.1
    with pytest.raises(UserError, match="'E_maxx' is not a target filter; did you mean 'E_max'"):
        select("E_maxx", PHASES)


def test_a_point_of_the_unknowns_is_a_scenario_and_back():
    space = Space(builtin_machine())
    base = default_scenario(builtin_machine())
    values = space.values_of(base)
    # 5 per driven phase less the stroke scales of the column's rotation and the telescope (the paper's strokes:
    # no lever geometry between the drive and its coordinate), the free swing, the hang depth
    assert set(values) == set(space.names) and len(space) == 20
    assert "rotation_stroke_scale" not in space.names and "telescoping_stroke_scale" not in space.names
    rng = np.random.default_rng(3)
    point = space.from_unit(rng.random(len(space)))
    changes = space.changes(point)
    # only the cycle, the motion, the strokes and the hang depth move: masses, steps, the load's start do not
    assert set(changes) == {"cycle", "motion", "strokes", "parameters"}
    assert set(changes["parameters"]) == {"hang_depth", "sling_length"}  # the slings reach the corners at the depth
    sc = base.with_changes(changes, "test")
    back = space.values_of(sc)
    assert all(back[n] == pytest.approx(point[n], abs=2e-6) for n in space.names)
    w = sc.windows
    assert w[0][1] == 0.0 and all(a[2] == pytest.approx(b[1]) for a, b in zip(w, w[1:]))  # contiguous from 0
    assert sc.data["integration"] == base.data["integration"] and sc.mass == base.mass


class _Synthetic:
    """An evaluator whose 'runs' are a causal analytic function with a known best point.

    Phase k's indicators depend on the unknowns of phases 1…k only (as in the crane); each is the paper's
    value times exp of a linear form of the miss from ``best``.
    """

    def __init__(self, space, best):
        self.space, self.best, self.calls = space, best, 0
        rng = np.random.default_rng(0)
        self.A = rng.normal(size=(30, len(space))) / 3
        for k, t in enumerate(all_targets()):  # causality: no unknown of a later phase acts on phase t.phase
            for j, name in enumerate(space.names):
                if space.phase_of(name) > t.phase and not (t.phase == 4 and space.phase_of(name) == 5):
                    self.A[k, j] = 0.0

    def __call__(self, points, masses, variant="lumped", upto=None):
        self.calls += len(points)
        out = []
        for p in points:
            miss = self.space.to_unit(p) - self.space.to_unit(self.best)
            rows = {}
            for k, t in enumerate(all_targets()):
                rows.setdefault((t.mass, t.phase), {"phase": t.phase})[t.indicator] = t.value * math.exp(self.A[k] @ miss)
            out.append([[rows[(m, ph)] for ph in range(1, 6) if upto is None or ph <= upto] for m in masses])
        return out


def test_the_search_finds_a_known_optimum():
    space = Space(builtin_machine())
    rng = np.random.default_rng(1)
    best = space.from_unit(0.2 + 0.6 * rng.random(len(space)))
    start = space.from_unit(np.clip(space.to_unit(best) + 0.1 * rng.normal(size=len(space)), 0, 1))
    problem = Problem(space, all_targets(), _Synthetic(space, best))
    problem.evaluate([start])
    before = worst(problem.best()[1])
    refine(problem, start, iterations=30, rounds=2, log=lambda *a: None)
    assert before > 0.05 and worst(problem.best()[1]) < 1e-3


@pytest.mark.slow
@pytest.mark.audit
def test_calibration_end_to_end_in_process_on_dask_and_resumed(tmp_path):
    kw = dict(targets="E_max,1000,p1", samples=2, starts=1, iterations=1, rounds=1, band_fits=1, log=lambda *a: None)
    local = cal.calibrate(tmp_path / "local", default_scenario(builtin_machine()), workers=1, **kw)
    assert {p.name for p in (tmp_path / "local").iterdir()} >= {"calibration.json", "fit.csv", "unknowns.csv",
                                                                 "predictions.csv", "evaluations.jsonl"}
    # the best point's error is that of a run of its scenario
    sc = default_scenario(builtin_machine()).with_changes({**local["scenario"], "load": {"mass_kg": 1000.0}}, "test")
    from cranegen.study.cycle.simulation import simulate

    e_max = simulate("lumped", sc).indicators()[0]["E_max"]
    assert local["fit"][0]["model_J"] == pytest.approx(e_max, rel=1e-12)
    # a rerun never ends worse than where it started (the default scenario: the committed calibration),
    # however few evaluations its passes get
    start = simulate("lumped", default_scenario(builtin_machine()).with_changes({"load": {"mass_kg": 1000.0}}, "test"))
    paper = next(t.value for t in all_targets() if t.key == "E_max_p1_1000kg")
    assert local["worst_error"] <= abs(start.indicators()[0]["E_max"] / paper - 1) + 1e-12
    # resumed: everything comes from the store, nothing is run again
    again = cal.calibrate(tmp_path / "local", default_scenario(builtin_machine()), workers=1, **kw)
    assert again["search"]["runs_made"] == 0 and again["values"] == local["values"]
    # on a dask cluster: the same numbers
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        remote = cal.calibrate(tmp_path / "dask", default_scenario(builtin_machine()), client=client, **kw)
    assert remote["values"] == local["values"] and remote["fit"] == local["fit"]


@pytest.mark.slow
def test_the_default_cycle_is_the_committed_calibration_and_meets_the_paper():
    """The default scenario reproduces the committed fit, and that fit meets the issue's bounds."""
    record = cal.committed()
    sc = default_scenario(builtin_machine())
    space = Space(sc.machine)
    assert space.values_of(sc) == pytest.approx(record["values"], abs=2e-6)
    from cranegen.study.cycle.simulation import simulate

    by_mass = {m: simulate("lumped", sc.with_changes({"load": {"mass_kg": m}}, "test")).indicators()
               for m in (1000.0, 2000.0)}
    errors = []
    for row in record["fit"]:
        model = by_mass[row["mass_kg"]][row["phase"] - 1][row["indicator"]]
        assert model == pytest.approx(row["model_J"], rel=1e-9)
        errors.append(model / row["paper_J"] - 1)
    assert len(errors) == 30 and max(abs(e) for e in errors) == pytest.approx(record["worst_error"], rel=1e-9)
    # Issue 18's bounds (10 % over all 30, 3 % on the E_max rows) held only with the column's and the
    # telescope's strokes moved (-7.6 deg, 0.995 m) and the lowering ramp at 0.1; with the paper's strokes
    # and ramps >= 0.2 (issue 30) the best fit found is 15.7 % and 4.1 % (docs/calibration.md says what
    # conflicts): the committed record must be no worse than that
    assert record["worst_error"] <= 0.158
    assert max(abs(r["error"]) for r in record["fit"] if r["indicator"] == "E_max") <= 0.042
    # the strokes the paper gives for drives acting directly are the scenario's
    assert sc.data["strokes"]["d1_column_deg"] == [90.0, 0.0] and sc.data["strokes"]["d4_telescope_m"] == [1.42, 0.92]


def test_the_calibrated_model_file_is_the_nominal_one_with_the_committed_cycle():
    from cranegen.model.calibrated import calibrated_model_text
    from cranegen.model.file.reader import builtin_path

    record = cal.committed()
    names = {rec["key"]: name for name, rec in builtin_machine().drives.items()}
    text = calibrated_model_text(builtin_path("paper-crane").read_text(), record["scenario"], names)
    assert text == builtin_path("paper-crane-calibrated").read_text()
