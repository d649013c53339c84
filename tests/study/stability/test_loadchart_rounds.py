"""The load chart's rounds: resumable from its files, the same on dask, and the dynamic chart under the static."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cranegen.study.stability.chart import Point, static_point
from cranegen.study.stability.loadchart import load_chart

OUTRIGGERS = "examples/models/paper-crane-outriggers.toml"
FACTOR = 1 / 0.85


@pytest.fixture(scope="module")
def machine():
    from cranegen.packages import resolve
    from cranegen.study.cycle.machine import Machine

    return Machine.load(resolve(OUTRIGGERS, None, log=lambda text: None))


def _lines(path):
    return path.read_text().splitlines() if path.exists() else []


def test_rounds_equal_the_point_by_point_search_and_resume_without_rerunning(machine, tmp_path):
    module = machine.module("lumped")
    p = module.parameters()
    rows = load_chart(module, p, [90.0, 180.0], [1.0], FACTOR, tmp_path, progress=False)
    for r in rows:  # one round per step of all points: the same masses as one point at a time
        alone = static_point(module, p, Point(r["slew_deg"], r["telescope_m"]), FACTOR)
        assert {k: r[k] for k in alone} == alone
    evaluations = _lines(tmp_path / "evaluations.jsonl")
    assert len(evaluations) == sum(r["evaluations"] for r in rows)
    # killed before the points were written: a rerun replays every evaluation and runs nothing
    (tmp_path / "points.jsonl").unlink()
    assert load_chart(module, p, [90.0, 180.0], [1.0], FACTOR, tmp_path, progress=False) == rows
    assert _lines(tmp_path / "evaluations.jsonl") == evaluations
    # killed in the middle (half the evaluations, the last line cut): it runs what is missing, same result
    (tmp_path / "points.jsonl").unlink()
    half = evaluations[: len(evaluations) // 2]
    (tmp_path / "evaluations.jsonl").write_text("\n".join(half) + "\n" + evaluations[len(half)][:20])
    assert load_chart(module, p, [90.0, 180.0], [1.0], FACTOR, tmp_path, progress=False) == rows
    # a finished point is read from points.jsonl; another factor is another chart
    assert load_chart(module, p, [90.0], [1.0], FACTOR, tmp_path, progress=False) == rows[:1]
    other = load_chart(module, p, [90.0], [1.0], 1.5, tmp_path, progress=False)
    assert other[0]["rated_kg"] < rows[0]["rated_kg"]
    assert {json.loads(line)["factor"] for line in _lines(tmp_path / "points.jsonl")} == {FACTOR, 1.5}


@pytest.mark.audit
def test_the_chart_on_a_dask_cluster_equals_the_local_one(machine, tmp_path):
    from cranegen.study.sweep.run import dask_client
    from cranegen.study.sweep.worker import WarmUp

    module = machine.module("lumped")
    p = module.parameters()
    for sub in ("local", "dask"):
        (tmp_path / sub).mkdir()
    local = load_chart(module, p, [45.0, 135.0], [0.5], FACTOR, tmp_path / "local", progress=False)
    with dask_client(2) as client:
        client.register_plugin(WarmUp(["lumped"], machine.directory), name=WarmUp.name)
        remote = load_chart(module, p, [45.0, 135.0], [0.5], FACTOR, tmp_path / "dask", progress=False,
                            client=client, package=str(machine.directory))
    assert remote == local


@pytest.mark.audit
def test_the_dynamic_rated_load_is_below_the_static_and_holds_through_the_rotation(machine, tmp_path):
    """The run starts at the static equilibrium, so min_t μ ≤ μ_static: the dynamic rated load is the lower."""
    from cranegen.study.stability.motion import dynamic_margin, motion_of

    module = machine.module("lumped")
    p = module.parameters()
    motion = motion_of(machine, "lumped", "rotation")
    (dyn,) = load_chart(module, p, [180.0], [1.0], FACTOR, tmp_path, progress=False, motion=motion)
    (stat,) = load_chart(module, p, [180.0], [1.0], FACTOR, tmp_path, progress=False)
    assert dyn["mode"] == "dynamic:rotation" and stat["mode"] == "static"
    assert dyn["rated_kg"] <= stat["rated_kg"] and dyn["tipping_kg"] <= stat["tipping_kg"]
    mu, _r = dynamic_margin(module, p, Point(180.0, 1.0), dyn["rated_kg"], motion)
    assert mu >= FACTOR and np.isclose(mu, dyn["margin_at_rated"])
    mu_over, _r = dynamic_margin(module, p, Point(180.0, 1.0), dyn["rated_kg"] * 1.003, motion)
    assert mu_over < FACTOR
