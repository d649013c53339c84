"""A Saltelli study's indices beside the surrogate's: read its ``sensitivity.csv``, and count agreement.

The check of the surrogate against the sampling estimator: for every cell,
the ``top`` (5) parameters with the largest Saltelli ST; an entry agrees
when the PCE index lies inside the Saltelli index's confidence interval
(``index ± half-width``).  The share is counted for ST and for S1.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ...errors import UserError
from .plan import SensitivitySpec
from .study import CSV_COLUMNS, cells


def _float(text: str) -> float:
    return float(text) if text not in ("", None) else math.nan


def read_saltelli(path: Path, spec: SensitivitySpec) -> dict:
    """Cell -> {S1, S1_conf, ST, ST_conf arrays over ``spec.parameters``} of a Saltelli study.

    ``path`` is its folder or its ``sensitivity.csv``.  A missing file, another header, or cells and
    parameters other than ``spec``'s are a UserError naming ``--compare``.
    """
    path = Path(path)
    f = path / "sensitivity.csv" if path.is_dir() else path
    what = f"--compare {str(path)!r}"
    if not f.is_file():
        raise UserError(f"{what}: {str(f)!r} does not exist (give a Saltelli study's folder or its sensitivity.csv)")
    with open(f, newline="") as fh:
        reader = csv.DictReader(fh)
        if tuple(reader.fieldnames or ()) != CSV_COLUMNS:
            raise UserError(f"{what}: not a Saltelli study's sensitivity.csv (expected the columns "
                            f"{','.join(CSV_COLUMNS)})")
        lines = list(reader)
    index = {n: k for k, n in enumerate(spec.parameters)}
    out = {}
    for ln in lines:
        try:
            cell = (int(ln["table"]), float(ln["mass_kg"]), ln["variant"], int(ln["phase"]))
            values = {c: _float(ln[c]) for c in CSV_COLUMNS[5:]}
        except ValueError:
            raise UserError(f"{what}: line {reader.line_num}: not numbers where the columns need them") from None
        if ln["parameter"] not in index:
            raise UserError(f"{what}: parameter {ln['parameter']!r} is not one of this study's "
                            f"({', '.join(spec.parameters)})")
        slot = out.setdefault(cell, {c: np.full(len(index), np.nan) for c in CSV_COLUMNS[5:]})
        for c, v in values.items():
            slot[c][index[ln["parameter"]]] = v
    missing = [c for c in cells(spec) if c not in out]
    if missing:
        raise UserError(f"{what}: has no rows for {len(missing)} of this study's cells, e.g. table {missing[0][0]}, "
                        f"{missing[0][1]:g} kg, {missing[0][2]}, phase {missing[0][3]}")
    return out


def agreement(spec: SensitivitySpec, results: dict, saltelli: dict) -> dict:
    """Shares of the Saltelli top-``top`` entries whose interval holds the PCE index (ST and S1), over every
    cell both have, over the cells with a good surrogate, and over the *material* entries: those whose
    Saltelli ST is at least the study's target half-width ``half_width`` (0.05).

    Below that an index is zero at the study's precision, and a cell with two or three parameters that
    matter fills its top five with such entries, whose Jansen intervals at small N shrink with the index
    itself (often to 1e-5 and less): they hold a PCE ST of 0.0003 no better than one of 0.03.  Both
    shares are reported; neither replaces the other.
    """
    counts = {k: [0, 0] for k in ("ST", "S1", "ST_good", "S1_good", "ST_material")}
    for cell, r in results.items():
        s = saltelli.get(cell)
        if r is None or s is None or not np.all(np.isfinite(s["ST"])):
            continue
        good = r["q2"] >= spec.q2_min
        for k in np.argsort(-s["ST"])[:spec.top]:
            for name in ("ST", "S1"):
                inside = abs(r[name][k] - s[name][k]) <= s[f"{name}_conf"][k]
                keys = [name] + ([f"{name}_good"] if good else [])
                if name == "ST" and s["ST"][k] >= spec.half_width:
                    keys.append("ST_material")
                for key in keys:
                    counts[key][0] += bool(inside)
                    counts[key][1] += 1
    return {f"{k}_inside_share": (a / b if b else math.nan) for k, (a, b) in counts.items()} | \
        {"entries": counts["ST"][1], "entries_good": counts["ST_good"][1], "entries_material": counts["ST_material"][1]}
