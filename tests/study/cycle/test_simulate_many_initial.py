"""A sweep's runs (the batched path, ``simulate_many``) keep a scenario's ``[initial]`` start.

The batched block starts every lane from its statics at rest; a run that starts away from rest went
through it too and silently lost its offsets (a sweep of a turned box gave the unturned box's rows).
"""

import pytest

from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.cycle.simulation import simulate, simulate_many
from cranegen.study.cycle.machine import builtin_machine


@pytest.mark.slow
def test_a_start_away_from_rest_survives_the_batched_path():
    base = default_scenario(builtin_machine())
    moved = base.with_changes({"cycle": {"swinging": [base.data["cycle"]["swinging"][0],
                                                      base.data["cycle"]["swinging"][0] + 1.0]},
                               "initial": {"load_x": {"offset": 0.2, "velocity": 0.0}}}, "test")
    still = base.with_changes({"cycle": {"swinging": moved.data["cycle"]["swinging"]}}, "test")
    many = simulate_many("lumped", [moved, still, moved, still])
    one = simulate("lumped", moved)
    first = [p["E_max"] for p in one.indicators()]
    assert [p["E_max"] for p in many[0].indicators()] == pytest.approx(first, rel=1e-12)
    assert [p["E_max"] for p in many[1].indicators()] != pytest.approx(first, rel=1e-3)
