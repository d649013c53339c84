"""The step-size study's table: at most 100 characters wide for any number of phases, and its CSV and JSON."""

from __future__ import annotations

import csv
import json

import pytest

from cranegen import cli
from cranegen.study.cycle import convergence as cv


def _study(phases: int, steps=(1e-3, 5e-4, 1e-4), failed=()) -> dict:
    """A study as convergence_study returns it, with made-up numbers that differ in every cell."""
    rows = []
    for k, h in enumerate(steps):
        if h in failed:
            rows.append({"step_s": h, "complete": False, "wall_time_s": 0.1, "phases": [],
                         "relative_change_percent": None, "max_constraint_residual": 1.0,
                         "failure": "the constraint residual Phi_loop1_x = 3.2e-01 exceeded max_constraint_residual "
                                    "0.001 at t = 4.123 s, long enough a text to need more than one line of output"})
            continue
        ph = [{"phase": p, "name": f"phase-name-{p}", "E_max": 1000.0 + p, "E_mean": 500.0 + p, "E_dev": 200.0 + p}
              for p in range(1, phases + 1)]
        ch = [{key: -(k + 1) * (p + 1) * 1.234e-5 * (n + 1) for n, key in enumerate(cv.KEYS)} for p in range(phases)]
        rows.append({"step_s": h, "complete": True, "failure": "", "wall_time_s": 0.5 * (k + 1), "phases": ph,
                     "relative_change_percent": ch, "max_constraint_residual": 1e-9})
    return {"variant": "lumped", "mass_kg": 1000.0, "reference_step_s": min(h for h in steps if h not in failed),
            "rows": rows}


@pytest.mark.parametrize("phases", [1, 5, 7, 8, 13])
def test_the_table_fits_in_100_columns_and_shows_every_cell(phases):
    study = _study(phases, failed=(5e-4,))
    text = cv.format_study(study)
    widths = [len(line) for line in text.splitlines()]
    assert max(widths) <= cv.WIDTH, "\n".join(line for line in text.splitlines() if len(line) > cv.WIDTH)
    for r in study["rows"]:
        for ch in r["relative_change_percent"] or []:
            for v in ch.values():
                assert f"{v:.2e}" in text  # no cell dropped to make it fit
    assert "exceeded max_constraint_residual" in text
    assert all(f"p{p} phase-name-{p}" in text for p in range(1, phases + 1))


def test_every_failed_study_fits_too():
    study = _study(3, steps=(1e-3,), failed=())
    study["rows"][0] |= {"complete": False, "failure": "x " * 200}
    study["reference_step_s"] = None
    assert max(len(line) for line in cv.format_study(study).splitlines()) <= cv.WIDTH


def test_the_csv_has_a_row_per_step_and_phase_and_matches_the_json(tmp_path):
    study = _study(5, failed=(5e-4,))
    files = cv.write_study(study, tmp_path)
    assert [f.name for f in files] == ["convergence.csv", "convergence.json"]
    rows = list(csv.DictReader(open(tmp_path / "convergence.csv")))
    assert tuple(rows[0]) == cv.CSV_COLUMNS
    assert len(rows) == 2 * 5 + 1  # a failed step is one row
    failed = [r for r in rows if r["complete"] == "False"]
    assert len(failed) == 1 and "exceeded" in failed[0]["failure"] and failed[0]["phase"] == ""
    back = json.loads((tmp_path / "convergence.json").read_text())
    first = back["rows"][0]
    r = next(r for r in rows if r["step_s"] == repr(first["step_s"]) and r["phase"] == "3")
    assert float(r["E_mean"]) == first["phases"][2]["E_mean"]
    assert float(r["change_E_dev_percent"]) == first["relative_change_percent"][2]["E_dev"]


@pytest.mark.slow
def test_convergence_writes_its_table_into_dir(tmp_path, capsys):
    out = tmp_path / "steps"
    rc = cli.main(["convergence", "lumped", "--steps", "1e-3", "5e-4", "-o", str(out)])
    text = capsys.readouterr().out
    assert rc == 0
    table = [line for line in text.splitlines() if not line.startswith("wrote ")]  # the paths are as long as they are
    assert len(table) > 10 and max(len(line) for line in table) <= cv.WIDTH
    rows = list(csv.DictReader(open(out / "convergence.csv")))
    study = json.loads((out / "convergence.json").read_text())
    assert len(rows) == 2 * len(study["rows"][0]["phases"]) and study["reference_step_s"] == 5e-4
    assert f"wrote {out / 'convergence.csv'}" in text


def test_convergence_out_must_be_a_folder(tmp_path, capsys):
    a_file = tmp_path / "table.csv"
    a_file.write_text("")
    assert cli.main(["convergence", "lumped", "--steps", "1e-3", "-o", str(a_file)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a file, not a folder" in err[0] and "-o/--out" in err[0]
