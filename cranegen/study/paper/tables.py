"""The paper's Tables 2-4 from per-phase indicator records.

A *record* is one indicator set of one run and one phase::

    {"mass_kg": 1000.0, "variant": "sphere", "phase": 1,
     "E_max": 1702.0, "E_mean": ..., "E_dev": ...,                 # J
     "delta_E_max": 2.41, "delta_E_mean": ..., "delta_E_dev": ...} # %

with the deltas None for the lumped-mass reference. From a list of them this
module writes one CSV file per indicator (machine-readable, one row per
record), a Markdown file laid out like the paper's tables (rows = load mass
and variant, columns = phases), and the same layout as plain text for a
terminal.
"""

from __future__ import annotations

import csv
import io
import math
import textwrap
from collections.abc import Iterable, Mapping
from pathlib import Path

from ...files import write_atomic
from ..cycle.machine import Machine
from ..cycle.indicators import INDICATOR_KEYS

__all__ = ["TABLES", "write_tables", "format_tables_text"]

#: Indicator -> (paper's table number, one-line description with unit).
TABLES: dict[str, tuple[int, str]] = {
    "E_max": (2, "Maximum load kinetic energy E_max per phase, kJ"),
    "E_mean": (
        3,
        "Integral mean of the load kinetic energy Ē = (1/(t_f − t_i))∫E dt "
        "per phase, kJ",
    ),
    "E_dev": (
        4,
        "Arithmetic average deviation from the integral mean "
        "Ê = (1/n)Σ|E(t_j) − Ē| per phase, kJ",
    ),
}

# Rows follow the paper: the reference first, then the two rigid bodies.

_CSV_HEADER = ("mass_kg", "variant", "phase", "value_kJ", "delta_percent")
_REQUIRED_KEYS = ("mass_kg", "variant", "phase") + INDICATOR_KEYS

_EQ7 = "δ = (X_variant − X_lumped)/X_variant · 100 % (eq. (7))"


def _sort_key(record: Mapping, machine: Machine) -> tuple:
    variant = record["variant"]
    # Unknown variants go after the paper's three, alphabetically, rather
    # than being rejected: a new load model should still get a table.
    order = machine.variants
    rank = order.index(variant) if variant in order else len(order)
    return (float(record["mass_kg"]), rank, variant, int(record["phase"]))


def _checked_sorted(records: Iterable[Mapping], machine: Machine) -> list[Mapping]:
    """Validate the records and return them in table order."""
    records = list(records)
    if not records:
        raise ValueError("records is empty: nothing to tabulate")
    seen = set()
    for index, record in enumerate(records):
        missing = [key for key in _REQUIRED_KEYS if key not in record]
        if missing:
            raise ValueError(f"record {index} lacks the key(s) {missing}: {record!r}")
        key = (float(record["mass_kg"]), record["variant"], int(record["phase"]))
        if key in seen:
            raise ValueError(
                f"record {index} repeats mass {key[0]} kg, variant {key[1]!r}, "
                f"phase {key[2]}"
            )
        seen.add(key)
    return sorted(records, key=lambda record: _sort_key(record, machine))


def _format_mass(mass_kg) -> str:
    mass_kg = float(mass_kg)
    return str(int(mass_kg)) if mass_kg.is_integer() else repr(mass_kg)


def _delta(record: Mapping, indicator: str):
    """The record's δ of ``indicator`` in %, or None for the reference."""
    return record.get(f"delta_{indicator}")


def _format_delta_csv(delta) -> str:
    if delta is None:
        return ""
    return "nan" if math.isnan(delta) else f"{delta:.2f}"


def _format_cell(record: Mapping, indicator: str) -> str:
    """Table cell: ``value_kJ`` for the reference, ``value_kJ (δ %)`` otherwise."""
    value = f"{record[indicator] / 1000.0:.3f}"
    delta = _delta(record, indicator)
    if delta is None:
        return value
    if math.isnan(delta):
        return f"{value} (n/a)"
    return f"{value} ({delta:.2f} %)"


def _reference_text(reference: str) -> str:
    """Who the deviations are taken from: the paper's lumped mass, or the run a comparison names."""
    if reference == "lumped":
        return f"from the lumped mass of the same load mass, {_EQ7}"
    return (f"from {reference!r} of the same load mass, δ = (X_run − X_{reference})/X_run · 100 % "
            f"(eq. (7))")


def _layout(records: list[Mapping], indicator: str, machine: Machine,
            reference: str = "lumped") -> tuple[str, list[str], list[list[str]]]:
    """Caption, column headers and body rows of one paper-style table.

    Rows are (load mass, variant); columns are the phases found in the
    records. A phase missing for one row shows as an en dash.
    """
    number, description = TABLES[indicator]
    caption = (
        f"Table {number}. {description}; in parentheses the relative deviation "
        f"{_reference_text(reference)}."
    )
    phases = sorted({int(record["phase"]) for record in records})
    header = ["Load mass, kg", "Load model"] + [
        f"{phase} {machine.phase_numbers.get(phase, '')}".strip() for phase in phases
    ]

    rows: list[list[str]] = []
    cells_by_row: dict[tuple, dict[int, str]] = {}
    for record in records:  # already in table order, so rows come out sorted
        row_key = (float(record["mass_kg"]), record["variant"])
        if row_key not in cells_by_row:
            cells_by_row[row_key] = {}
        cells_by_row[row_key][int(record["phase"])] = _format_cell(record, indicator)
    for (mass_kg, variant), cells in cells_by_row.items():
        rows.append(
            [_format_mass(mass_kg), machine.variant_label(variant) if variant in machine.variants else variant]
            + [cells.get(phase, "–") for phase in phases]
        )
    return caption, header, rows


def _render_markdown(caption: str, header: list[str], rows: list[list[str]]) -> str:
    align = ["---:", ":---"] + ["---:"] * (len(header) - 2)
    lines = [f"**{caption}**", ""]
    for cells in (header, align, *rows):
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _render_text(caption: str, header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(row[col]) for row in (header, *rows)) for col in range(len(header))]

    def line(cells: list[str]) -> str:
        # Labels left-aligned, numbers right-aligned, as in the Markdown.
        parts = [
            cell.ljust(width) if col == 1 else cell.rjust(width)
            for col, (cell, width) in enumerate(zip(cells, widths))
        ]
        return "  ".join(parts).rstrip()

    rule = "  ".join("-" * width for width in widths)
    # The caption is long; wrap it to the table's width so a terminal shows
    # a block rather than one overlong line.
    wrapped = textwrap.wrap(caption, width=max(len(rule), 60))
    return "\n".join([*wrapped, line(header), rule, *(line(row) for row in rows)])


def format_tables_text(records: Iterable[Mapping], machine: Machine, reference: str = "lumped") -> str:
    """The paper's Tables 2-4 as plain text for a terminal.

    Same content and layout as ``tables.md`` written by :func:`write_tables`:
    one table per indicator (E_max, Ē, Ê), rows = (load mass, variant),
    columns = phases, cells ``value_kJ`` for the lumped mass and
    ``value_kJ (δ %)`` for the other variants, with
    δ = (X_variant − X_lumped)/X_variant · 100 % (eq. (7)).

    Parameters
    ----------
    records : iterable of dict
        See :func:`write_tables`.

    Returns
    -------
    str
        The three tables separated by blank lines, without a trailing newline.
    """
    ordered = _checked_sorted(records, machine)
    return "\n\n".join(_render_text(*_layout(ordered, key, machine, reference)) for key in INDICATOR_KEYS)


def write_tables(records: Iterable[Mapping], out_dir, machine: Machine,
                 reference: str = "lumped") -> list[Path]:
    """Write the paper's Tables 2-4 as CSV files and as Markdown.

    Files written in ``out_dir`` (created if needed):

    * ``table2.csv``, ``table3.csv``, ``table4.csv`` for E_max, Ē and Ê, with
      header ``mass_kg,variant,phase,value_kJ,delta_percent``: the value in
      kJ (``%.4f``), δ of eq. (7) in % (``%.2f``, empty for the lumped-mass
      reference, ``nan`` where undefined). Rows are ordered by load mass,
      then variant (lumped, sphere, box, then any other alphabetically),
      then phase.
    * ``tables.md``: the three tables laid out like the paper, rows =
      (load mass, variant), columns = phases 1..5, cells ``1.661`` for the
      reference and ``1.702 (2.41 %)`` for the others (kJ, δ in %), each
      with a one-line caption.

    Parameters
    ----------
    records : iterable of dict
        One dict per (load mass, variant, phase) with keys ``mass_kg``
        (float, kg), ``variant`` (str), ``phase`` (int), ``E_max``,
        ``E_mean``, ``E_dev`` (J) and ``delta_E_max``, ``delta_E_mean``,
        ``delta_E_dev`` (%, None or absent for the reference).
    out_dir : str or os.PathLike
        Directory to write into.

    Returns
    -------
    list of pathlib.Path
        The written files: the three CSV files, then ``tables.md``.

    Raises
    ------
    ValueError
        If ``records`` is empty, a record lacks a required key, or a
        (mass, variant, phase) appears twice.
    """
    ordered = _checked_sorted(records, machine)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    written: list[Path] = []
    for indicator in INDICATOR_KEYS:
        number, _ = TABLES[indicator]
        path = out_dir / f"table{number}.csv"
        # "\n" line ends and fixed formats: two runs give identical bytes.
        stream = io.StringIO()
        writer = csv.writer(stream, lineterminator="\n")
        writer.writerow(_CSV_HEADER)
        for record in ordered:
            writer.writerow(
                [
                    _format_mass(record["mass_kg"]),
                    record["variant"],
                    int(record["phase"]),
                    f"{record[indicator] / 1000.0:.4f}",
                    _format_delta_csv(_delta(record, indicator)),
                ]
            )
        written.append(write_atomic(path, stream.getvalue()))

    markdown = "\n\n".join(_render_markdown(*_layout(ordered, key, machine, reference)) for key in INDICATOR_KEYS)
    written.append(write_atomic(out_dir / "tables.md",
                                "# Load kinetic-energy indicators per phase\n\n" + markdown + "\n"))
    return written
