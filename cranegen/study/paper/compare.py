"""The paper's indicators for any runs: Tables 2–4 with eq. (7) deviations against a reference the user names.

A *run* is a folder that ``cranegen simulate`` (or ``cranegen report``, in
``runs/``) wrote: its ``summary.json`` holds the load mass, the variant, the
per-phase indicators E_max, Ē, Ê (J) and the scenario it ran.  Each run
gets a *label* — its variant, or the name given as ``LABEL=DIR`` — and the
runs are grouped by load mass; in every group the run labelled
``reference`` is the reference of eq. (7),

``δX = (X_run − X_reference)/X_run · 100 %``,

the paper's deviation with the compared run's value as the denominator.
:func:`table_records` turns them into the records of :mod:`.tables`, which
lays them out as Tables 2–4; ``cranegen report`` builds its tables with the
same function (reference: the lumped mass), so ``cranegen compare`` on the
report's runs gives the report's tables.

Runs of different cycles (phase windows, law or strokes) are not compared
unless the caller says so: the same phase number would then name different
motions.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from ...errors import UserError
from ..cycle import indicators as ind

CYCLE_KEYS = ("cycle", "strokes", "drive_limits")


def read_run(spec: str) -> tuple[str | None, Path, dict]:
    """``(label or None, folder, summary)`` of one ``[LABEL=]DIR`` argument."""
    label, _, folder = spec.rpartition("=") if "=" in spec else (None, "", spec)
    if label is not None and not label.strip():
        raise UserError(f"{spec!r}: empty label (allowed: LABEL=DIR or DIR)")
    path = Path(folder) / "summary.json"
    if not path.is_file():
        raise UserError(f"{folder}: not a run folder: no summary.json (allowed: a folder written by "
                        f"`cranegen simulate -o DIR`, or a report's runs/<case>)")
    try:
        summary = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise UserError(f"{path}: not a readable run summary ({err})") from None
    for key in ("variant", "mass_kg", "phases", "scenario"):
        if not isinstance(summary, dict) or key not in summary:
            raise UserError(f"{path}: not a run summary: no {key!r} (allowed: a summary.json of cranegen simulate)")
    if not summary.get("complete", True):
        raise UserError(f"{path}: the run did not complete ({summary.get('failure')}); its indicators are partial")
    return label, Path(folder), summary


def cycle_of(summary: Mapping) -> dict:
    """What makes two runs the same cycle: the scenario's phase windows and law, strokes, drive limits."""
    sc = summary["scenario"]
    return {k: sc.get(k) for k in CYCLE_KEYS}


def check_same_cycle(runs: Sequence[tuple[str, Path, Mapping]], any_cycle: bool = False) -> None:
    """A UserError if the runs are of different cycles and ``any_cycle`` is not given."""
    if any_cycle or not runs:
        return
    label0, folder0, first = runs[0]
    for label, folder, s in runs[1:]:
        a, b = cycle_of(first), cycle_of(s)
        if a != b:
            what = next(k for k in CYCLE_KEYS if a[k] != b[k])
            raise UserError(f"{folder}: run {label!r} is of another cycle than {label0!r} ({folder0}): its "
                            f"[{what}] differs (allowed: runs of one cycle, or --any-cycle to compare them anyway)")


def labelled(specs: Sequence[str]) -> list[tuple[str, Path, dict]]:
    """The runs of ``specs``, each with its label; two runs of one label and load mass are a UserError."""
    runs, seen = [], {}
    for spec in specs:
        label, folder, s = read_run(spec)
        label = label or s["variant"]
        key = (float(s["mass_kg"]), label)
        if key in seen:
            raise UserError(f"{folder}: runs {seen[key]} and {folder} are both {label!r} at {key[0]:g} kg "
                            f"(allowed: name them, LABEL=DIR)")
        seen[key] = folder
        runs.append((label, folder, s))
    return runs


def table_records(runs: Sequence[tuple[str, Mapping]], reference: str | None) -> list[dict]:
    """Records of :mod:`.tables` (``mass_kg, variant, phase, name, E_max, E_mean, E_dev, delta_*``).

    ``runs`` are ``(label, summary)``; in each load-mass group the run labelled
    ``reference`` is the reference (δ None for it); ``reference`` None gives
    no deviations.  A group without the reference is a UserError.
    """
    masses = sorted({float(s["mass_kg"]) for _l, s in runs})
    records = []
    for mass in masses:
        group = {label: s["phases"] for label, s in runs if float(s["mass_kg"]) == mass}
        if reference is None:
            compared = group
        else:
            if reference not in group:
                raise UserError(f"no run {reference!r} at {mass:g} kg to compare against (runs there: "
                                f"{', '.join(group)}; allowed: --reference one of them)")
            try:
                compared = ind.compare_to_reference(group, reference)
            except ValueError as err:
                raise UserError(f"runs at {mass:g} kg: {err}") from None
        for label in group:
            for row in compared[label]:
                records.append({"mass_kg": mass, "variant": label, **row})
    return records
