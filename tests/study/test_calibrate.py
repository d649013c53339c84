"""The calibration search machinery on problems with known answers, and the committed result."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cranegen.study.paper import calibrate as cal
from cranegen.study.cycle.scenario import default_scenario

ROOT = Path(__file__).resolve().parents[2]


def test_windows_are_contiguous_from_zero():
    w = cal.windows_from_durations([2.0, 1.5, 3.25, 4.0, 5.0])
    assert w["lifting"] == [0.0, 2.0]
    assert w["telescoping"] == [2.0, 3.5]
    assert w["swinging"] == [10.75, 15.75]


def test_worst_error_is_relative_to_the_target_prefix():
    t = cal.TARGET_KJ
    assert cal.worst([t[0] * 1.1]) == pytest.approx(0.1)
    assert cal.worst([t[0], t[1] * 0.8]) == pytest.approx(0.2)
    assert cal.worst([float("nan")]) == float("inf")


def _batch(fun):
    return lambda xs: [fun(np.asarray(x, dtype=float)) for x in xs]


def test_nelder_mead_finds_the_minimum_of_a_log_quadratic():
    # E_k = target_k * exp(x_k - c_k): smooth objective Σ (x_k − c_k)², minimum at c
    c = np.array([1.0, 2.0, 0.5, 3.0, 1.5])
    f = _batch(lambda x: list(np.array(cal.TARGET_KJ) * np.exp(x - c)))
    x, v = cal.nelder_mead(f, np.zeros(5) + 1.0, np.full(5, 0.3), 600, np.full(5, -10.0), np.full(5, 10.0))
    assert v < 1e-8
    assert np.allclose(x, c, atol=1e-3)


def test_beam_search_exploits_causality():
    """Phase k's energy depends on durations 1..k only; the beam finds the exact grid point."""
    best = np.array([2.0, 3.0, 1.0, 4.0, 2.5])

    def causal(x):
        k = len(x)
        # each phase's energy is off by the squared miss of its own and earlier durations
        return [cal.TARGET_KJ[i] * (1 + np.sum((np.asarray(x[: i + 1]) - best[: i + 1]) ** 2)) for i in range(k)]

    final = cal.beam_search(_batch(causal), np.full(5, 0.0), np.full(5, 5.0), grid=11, beam=3, log=lambda *a: None)
    x, e = final[0]
    assert np.allclose(x, best)
    assert cal.worst(e) == pytest.approx(0.0)


def test_default_scenario_uses_the_committed_calibration():
    result = json.loads((ROOT / "cranegen" / "study" / "paper" / "calibration.json").read_text())
    sc = default_scenario()
    windows = {name: [a, b] for name, a, b in sc.windows}
    assert windows == result["windows_s"] and sc.data["cycle"]["law"] == result["law"]
    assert result["tuned"].startswith("the timing only")
    assert cal.windows_from_timing(result["durations_s"] + result["gaps_s"]) == result["windows_s"]


@pytest.mark.slow
def test_committed_calibration_reproduces_its_errors():
    """Re-running the calibrated cycle gives the errors the docs report."""
    result = json.loads((ROOT / "cranegen" / "study" / "paper" / "calibration.json").read_text())
    sc = default_scenario()
    x = cal.timing_vector(result["windows_s"])
    emax = cal.evaluate_timing_in(sc.data, sc.source, x, result["law"])
    assert np.allclose(emax, result["E_max_kJ"], rtol=1e-6)
    assert np.allclose(100 * cal.errors(emax), result["error_percent"], atol=1e-3)
    assert result["worst_error_percent"] <= 5.0  # the spec's target is met
    # and the durations-only calibration it replaced, with the cycloidal law, is still what it says
    old = result["durations_only"]
    cal._init(sc.with_changes({"cycle": {"law": "cycloidal"}}, "test").data, sc.source)
    assert np.allclose(100 * cal.errors(cal.evaluate(old["durations_s"])), old["error_percent"], atol=1e-2)


@pytest.mark.slow
@pytest.mark.audit
def test_calibration_runs_on_the_sweep_engine(tmp_path):
    """The calibration's runs go to a dask cluster and give the same numbers as in this process."""
    from distributed import Client, LocalCluster

    from cranegen.study.paper import calibrate as cal
    from cranegen.study.cycle.scenario import default_scenario

    sc = default_scenario()
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        result = cal.calibrate(sc, grid=2, beam=1, samples=1, starts=1, local_iterations=1, client=client,
                               out=tmp_path / "calibration.json", log=lambda *a: None)
        remote = cal._DaskPool(client, sc).map(cal.evaluate, [[2.0, 2.1]])[0]
    cal._init(sc.data, sc.source)
    assert remote == cal.evaluate([2.0, 2.1])
    assert result["evaluations"] > 5 and math.isfinite(result["worst_error_percent"])
    assert (tmp_path / "calibration.json").is_file()
