"""The model-form study: its rules hang the rigid loads where they say, its scoring, its command line.

The suspension rules are checked by statics, not by reading parameters back: the equilibrium depth of
each rigid load's centre against the lumped mass's, below the same hook, must be the rule's ``h·r`` plus
the difference of the ropes' and slings' static stretch, computed here by hand from ``N = EA·Δℓ/ℓ₀``.
"""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from cranegen.engine.statics import solve_statics
from cranegen.study.cycle.machine import builtin_machine
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.cycle.run_inputs import run_parameters
from cranegen.study.modelform.alternatives import ALTERNATIVES, DEFAULT, by_name
from cranegen.study.modelform.statements import STATEMENTS, mass_spread, score
from cranegen.study.modelform.study import alternative_scenario


def _load_z(variant: str, scenario) -> tuple[float, float]:
    """Equilibrium height of ``variant``'s load centre (m) and the load's weight (N)."""
    module = builtin_machine().module(variant)
    p = run_parameters(module, scenario)
    sol = solve_statics(module, p)
    names = list(module.PARAMETERS)
    weight = p[names.index("gravity")] * p[names.index("load_mass")]
    return float(sol.q[list(module.COORDINATES).index("load_z")]), weight


@pytest.mark.slow
@pytest.mark.parametrize("name", ["top-at-lumped", "same-centre", "bottom-at-lumped", "same-rope-length"])
def test_each_rule_hangs_the_rigid_loads_where_it_says(name):
    alt = by_name(name)[0]
    base = default_scenario(builtin_machine())
    scenario = alternative_scenario(base, alt)
    d = base.machine.parameter_defaults()
    D, R, c = d["hang_depth"], d["sphere_radius"], d["box_size_z"]
    a, b = d["box_size_x"], d["box_size_y"]
    z_lumped, W = _load_z("lumped", scenario)
    # the lumped rope (length D) and the sphere's (D + (h - 1) R) carry the whole weight, vertically
    stretch_lumped = W * D / d["rope_EA"]
    z_sphere, _ = _load_z("sphere", scenario)
    rope = D + (alt.offset - 1) * R
    expected = alt.offset * R + W * rope / d["rope_EA"] - stretch_lumped
    assert (z_lumped - z_sphere) == pytest.approx(expected, abs=2e-7)
    # the box: four slings of length l to the top corners, each carrying W/(4 cos α), stretching along
    # itself; the apex-to-top-face height grows by the stretch over cos α (small strain, to first order)
    z_box, _ = _load_z("box", scenario)
    sling = D if alt.slings == "rope" else math.sqrt((D + (alt.offset - 1) * c / 2) ** 2 + (a / 2) ** 2 + (b / 2) ** 2)
    top = math.sqrt(sling**2 - (a / 2) ** 2 - (b / 2) ** 2)  # hook to the top face, unstretched
    cos = top / sling
    drop = W / (4 * cos) * sling / d["sling_EA"] / cos
    expected_box = (top + c / 2 - D) + drop - stretch_lumped
    assert (z_lumped - z_box) == pytest.approx(expected_box, abs=2e-6)


def test_the_default_model_hangs_its_rigid_loads_by_the_default_rule():
    """The calibrated model's own hang_offset and sling length are the default alternative's."""
    base = default_scenario(builtin_machine())
    d = base.machine.parameter_defaults()
    rule = by_name(DEFAULT)[0]
    changes = rule.scenario_changes(d)["parameters"]
    assert d["hang_offset"] == rule.offset
    assert d["sling_length"] == pytest.approx(changes["sling_length"], abs=1e-9)  # rounded in the model file


def test_alternative_names_are_unique_and_bad_names_say_what_is_allowed():
    names = [a.name for a in ALTERNATIVES]
    assert len(set(names)) == len(names) >= 6
    with pytest.raises(Exception) as err:
        by_name("top-at-lumpd")
    assert "did you mean 'top-at-lumped'" in str(err.value) and "allowed:" in str(err.value)


def test_scoring_needs_the_sign_and_the_distance():
    s = STATEMENTS[0]  # box E_max lowering +23.0
    assert score(s, 21.5)["within"] and score(s, 21.5)["goal"]
    assert score(s, 27.9)["within"] and not score(s, 27.9)["goal"]
    assert not score(s, -1.0)["sign"] and not score(s, -1.0)["within"]
    assert score(s, 30.0)["sign"] and not score(s, 30.0)["within"]
    assert not score(s, math.nan)["within"]


def test_mass_spread_is_the_largest_difference_between_the_masses():
    deltas = {("box", "E_max", "lowering", 1000.0): 10.0, ("box", "E_max", "lowering", 2000.0): 12.5,
              ("sphere", "E_dev", "swinging", 1000.0): -3.0, ("sphere", "E_dev", "swinging", 2000.0): -3.5}
    assert mass_spread(deltas, (1000.0, 2000.0)) == (2.5, ("box", "E_max", "lowering"))


@pytest.mark.parametrize("argv, fragment", [
    (["model-form", "--alternatives", "nope", "-o", "OUT"], "unknown alternative 'nope'"),
    (["model-form", "--alternatives", "same-centre", "--workers", "0", "-o", "OUT"], "--workers"),
    (["model-form", "--alternatives", "same-centre"], "-o/--out"),
])
def test_bad_model_form_options_exit_2_in_one_line(tmp_path, argv, fragment):
    argv = [str(tmp_path / "out") if a == "OUT" else a for a in argv]
    res = subprocess.run([sys.executable, "-m", "cranegen", *argv], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    assert fragment in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not (tmp_path / "out").exists()


def test_evaluate_and_write_read_back_from_known_rows(tmp_path):
    """Rows whose rigid loads carry 1.25 x the lumped energy everywhere: δ = 20 % in every cell, so the
    four positive statements within 5 points are met, the negative one is not, the mass spread is 0, and
    the files say so."""
    import csv as csv_module

    from cranegen.study.modelform.report import write_results
    from cranegen.study.modelform.study import evaluate

    machine = builtin_machine()
    ids, rows = {}, {}
    for variant in machine.variants:
        for mass in (1000.0, 2000.0):
            run_id = f"{variant}-{mass:g}"
            ids[("x", variant, mass)] = run_id
            factor = 1.0 if variant == "lumped" else 1.25
            row = {"run_id": run_id, "status": "ok"}
            for key in ("E_max", "E_mean", "E_dev"):
                for k, phase in enumerate(machine.phase_names, 1):
                    row[f"{key}_{phase}"] = factor * mass * k
            rows[run_id] = row
    result = evaluate("x", ids, rows, machine)
    assert all(d == pytest.approx(20.0) for d in result["deltas"].values())
    assert result["signs"][1000.0] == 6 and result["mass_spread"] == 0.0 and result["mass_invariant"]
    met = [s["within"] for s in result["statements"][1000.0]]
    assert met == [True, True, True, False, True, True, True]  # all but the sphere's -10 % in rotation
    alt = type("A", (), {"name": "x", "title": "t", "argument": "a"})()
    files = write_results(tmp_path, [alt], {"x": result}, machine)
    text = (tmp_path / "model-form.md").read_text()
    assert "| `x` | +20.0 ✓ | +20.0 ✓ | +20.0 ✓ | +20.0 |" in text
    with open(tmp_path / "deviations.csv") as fh:
        rows_back = list(csv_module.DictReader(fh))
    assert len(rows_back) == 2 * 3 * 5 * 2  # sphere, box x three indicators x five phases x two masses
    assert all(float(r["delta_pct"]) == pytest.approx(20.0) for r in rows_back)
    assert {f.name for f in files} >= {"deviations.csv", "statements.csv", "lumped.csv", "summary.json", "model-form.md"}


def test_a_refit_keeps_the_alternatives_slings():
    """The calibration's sling length follows the hang depth at the *scenario's* hang offset: a refit of an
    alternative that hangs the box deeper must not put its slings back at the model's default offset."""
    from cranegen.study.calibration.unknowns import Space
    from cranegen.study.cycle.hang_depth import sling_reach

    base = default_scenario(builtin_machine())
    alt = alternative_scenario(base, by_name("top-at-lumped")[0])
    d = base.machine.parameter_defaults()
    space = Space(base.machine, alt.data["parameters"])
    values = dict(space.values_of(alt), hang_depth_m=1.9)
    sling = space.changes(values)["parameters"]["sling_length"]
    assert sling == pytest.approx(sling_reach(1.9, d["box_size_x"], d["box_size_y"], d["box_size_z"], 1.0), abs=1e-12)
    assert sling != pytest.approx(Space(base.machine).changes(values)["parameters"]["sling_length"], abs=1e-3)


def test_the_page_shows_the_committed_study_s_table():
    """docs/model-form.md quotes the statements table of the committed study (docs/model-form/) verbatim."""
    from pathlib import Path

    repo = Path(__file__).resolve().parents[3]
    generated = (repo / "docs" / "model-form" / "model-form.md").read_text()
    table = generated.split("\n\n")[1]
    assert table.startswith("| alternative |") and table in (repo / "docs" / "model-form.md").read_text()
