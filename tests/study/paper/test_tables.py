"""The CSV and Markdown forms of the paper's Tables 2-4."""

import csv
import itertools

import pytest

from cranegen.study.cycle.indicators import relative_deviation
from cranegen.study.paper.tables import format_tables_text, write_tables
from cranegen.study.cycle.machine import builtin_machine

MASSES = (1000.0, 2000.0)
VARIANTS = ("lumped", "sphere", "box")
PHASES = (1, 2, 3, 4, 5)
INDICATORS = ("E_max", "E_mean", "E_dev")
FILES = {"E_max": "table2.csv", "E_mean": "table3.csv", "E_dev": "table4.csv"}


def indicator_value(mass, variant, phase, indicator):
    """Distinct, easily recomputed values in J for every cell."""
    scale = {"lumped": 1.0, "sphere": 1.0247, "box": 0.95}[variant]
    base = {"E_max": 1661.0, "E_mean": 700.0, "E_dev": 250.0}[indicator]
    return base * scale * (mass / 1000.0) * (1.0 + 0.1 * phase)


def make_records(variants=VARIANTS):
    records = []
    for mass, variant, phase in itertools.product(MASSES, variants, PHASES):
        record = {"mass_kg": mass, "variant": variant, "phase": phase}
        for key in INDICATORS:
            value = indicator_value(mass, variant, phase, key)
            record[key] = value
            lumped = indicator_value(mass, "lumped", phase, key)
            record[f"delta_{key}"] = (
                None if variant == "lumped" else relative_deviation(value, lumped)
            )
        records.append(record)
    return records


def read_csv(path):
    with path.open(newline="", encoding="utf-8") as stream:
        return list(csv.reader(stream))


@pytest.fixture
def written(tmp_path):
    # Shuffled input: the writer, not the caller, owns the row order.
    records = make_records()[::-1]
    paths = write_tables(records, tmp_path / "out", builtin_machine())
    return tmp_path / "out", paths


def test_returns_the_written_files(written):
    out_dir, paths = written
    assert [p.name for p in paths] == ["table2.csv", "table3.csv", "table4.csv", "tables.md"]
    assert all(p.parent == out_dir and p.stat().st_size > 0 for p in paths)


@pytest.mark.parametrize("indicator", INDICATORS)
def test_csv_header_rows_order_and_units(written, indicator):
    out_dir, _ = written
    header, *rows = read_csv(out_dir / FILES[indicator])
    assert header == ["mass_kg", "variant", "phase", "value_kJ", "delta_percent"]
    assert len(rows) == len(MASSES) * len(VARIANTS) * len(PHASES)

    expected_order = [
        (f"{int(m)}", v, str(p)) for m, v, p in itertools.product(MASSES, VARIANTS, PHASES)
    ]
    assert [tuple(row[:3]) for row in rows] == expected_order

    for mass, variant, phase, value_kj, delta in rows:
        joules = indicator_value(float(mass), variant, int(phase), indicator)
        assert float(value_kj) == pytest.approx(joules / 1000.0, abs=5e-5)
        assert value_kj == f"{joules / 1000.0:.4f}"
        if variant == "lumped":
            assert delta == ""
        else:
            lumped = indicator_value(float(mass), "lumped", int(phase), indicator)
            assert delta == f"{relative_deviation(joules, lumped):.2f}"


def test_sphere_delta_uses_eq7(written):
    out_dir, _ = written
    _, *rows = read_csv(out_dir / "table2.csv")
    sphere = next(r for r in rows if r[1] == "sphere")
    # (1.0247 - 1)/1.0247 · 100 = 2.41 %
    assert sphere[4] == "2.41"


def test_markdown_has_three_tables_with_every_cell(written):
    out_dir, _ = written
    text = (out_dir / "tables.md").read_text(encoding="utf-8")
    for number in (2, 3, 4):
        assert f"Table {number}." in text
    assert text.count("eq. (7)") == 3
    assert text.count("| Load mass, kg | Load model | 1 lifting | 2 telescoping |") == 3

    table_rows = [line for line in text.splitlines() if line.startswith(("| 1000 ", "| 2000 "))]
    assert len(table_rows) == 3 * len(MASSES) * len(VARIANTS)
    for indicator in INDICATORS:
        for mass, variant, phase in itertools.product(MASSES, VARIANTS, PHASES):
            value = indicator_value(mass, variant, phase, indicator) / 1000.0
            if variant == "lumped":
                cell = f"| {value:.3f} |"
            else:
                lumped = indicator_value(mass, "lumped", phase, indicator) / 1000.0
                cell = f" {value:.3f} ({relative_deviation(value, lumped):.2f} %) |"
            assert cell in text, cell


def test_markdown_example_cell_format(tmp_path):
    records = []
    for variant, e_max, delta in (("lumped", 1661.0, None), ("sphere", 1702.0, 2.41)):
        records.append(
            {"mass_kg": 1000.0, "variant": variant, "phase": 1, "E_max": e_max,
             "E_mean": 1.0, "E_dev": 1.0, "delta_E_max": delta,
             "delta_E_mean": None if delta is None else 0.0,
             "delta_E_dev": None if delta is None else 0.0}
        )
    write_tables(records, tmp_path, builtin_machine())
    text = (tmp_path / "tables.md").read_text(encoding="utf-8")
    assert "| 1000 | lumped mass | 1.661 |" in text
    assert "| 1000 | sphere | 1.702 (2.41 %) |" in text


def test_output_is_reproducible(tmp_path):
    write_tables(make_records(), tmp_path / "a", builtin_machine())
    write_tables(make_records()[::-1], tmp_path / "b", builtin_machine())
    for name in ("table2.csv", "table3.csv", "table4.csv", "tables.md"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_text_tables_hold_the_same_cells():
    records = make_records()
    text = format_tables_text(records, builtin_machine())
    assert "Table 2." in text and "Table 3." in text and "Table 4." in text
    for mass, variant, phase in itertools.product(MASSES, VARIANTS, PHASES):
        value = indicator_value(mass, variant, phase, "E_dev") / 1000.0
        assert f"{value:.3f}" in text
    # Plain text, not Markdown: no table rows or alignment rules.
    assert not any(line.startswith("|") for line in text.splitlines())
    assert "---:" not in text


def test_undefined_delta_is_marked(tmp_path):
    records = make_records()
    target = next(r for r in records if r["variant"] == "box" and r["phase"] == 2)
    target["delta_E_dev"] = float("nan")
    write_tables(records, tmp_path, builtin_machine())
    _, *rows = read_csv(tmp_path / "table4.csv")
    (row,) = [r for r in rows if r[:3] == ["1000", "box", "2"]]
    assert row[4] == "nan"
    assert "(n/a)" in (tmp_path / "tables.md").read_text(encoding="utf-8")


@pytest.mark.parametrize(
    "records, message",
    [
        ([], "empty"),
        ([{"mass_kg": 1000.0, "variant": "lumped", "phase": 1, "E_max": 1.0}], "lacks"),
    ],
)
def test_bad_records_raise(tmp_path, records, message):
    with pytest.raises(ValueError, match=message):
        write_tables(records, tmp_path, builtin_machine())


def test_duplicate_records_raise(tmp_path):
    records = make_records()
    records.append(dict(records[0]))
    with pytest.raises(ValueError, match="repeats"):
        write_tables(records, tmp_path, builtin_machine())
