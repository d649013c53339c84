"""docs/outputs.md names every column a run writes, with its unit: the data dictionary cannot go stale."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from conftest import VARIANTS, generated

DOC = Path(__file__).resolve().parents[3] / "docs" / "outputs.md"


def _rows() -> dict[str, str]:
    """First cell (names in backticks) -> unit cell of the column table."""
    out = {}
    for line in DOC.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 3 and cells[0].startswith("`"):
            out[cells[0]] = cells[1]
    return out


def _documented(name: str, rows: dict[str, str], coordinates) -> str | None:
    """The unit cell of the row that documents ``name``: by its own name, or as a member of a range ``a … b``
    (the coordinates' range and their rates' stand for all of them; another range for the names that share
    its ends' prefix, the longest such prefix winning)."""
    best, best_len = None, -1
    for names, unit in rows.items():
        for entry in re.findall(r"`([^`]+)`", names):
            if entry == name:
                return unit
            if " … " not in entry:
                continue
            first, last = entry.split(" … ")
            if first.removesuffix("_dot") == coordinates[0]:  # `base_x … load_phi`, `base_x_dot … load_phi_dot`
                rate = first.endswith("_dot")
                if name.removesuffix("_dot") in coordinates and name.endswith("_dot") == rate:
                    return unit
                continue
            if not last.startswith(first[:1]):  # `tension_sling1 … 4`: the first less its number
                last = first.rstrip("0123456789") + last
            prefix = first[:next((k for k, (a, b) in enumerate(zip(first, last)) if a != b), len(first))]
            if prefix and name.startswith(prefix) and len(prefix) > best_len:
                best, best_len = unit, len(prefix)
    return best


@pytest.mark.parametrize("variant", VARIANTS)
def test_every_column_is_documented_with_its_unit(variant):
    module = generated(variant)
    rows = _rows()
    n = len(module.COORDINATES)
    units = dict(zip(module.OUTPUTS, module.OUTPUT_UNITS))
    for name in ["t", *module.STATE[:n], *module.STATE[n:2 * n], *module.OUTPUTS, "phase"]:
        unit = _documented(name, rows, list(module.COORDINATES))
        assert unit is not None, f"docs/outputs.md does not document the column {name!r}"
        if name in units:
            shown = unit.replace("·", "*").replace(" ", "")
            assert units[name] in re.split(r"or|,", shown), (name, units[name], unit)
