"""The paper's indicators for any runs: Tables 2–4 with eq. (7) deviations against a reference run.

A *run* is a folder that ``cranegen simulate`` (or ``cranegen report``, in
``runs/``) wrote: its ``summary.json`` holds the load mass, the variant, the
per-phase indicators E_max, Ē, Ê (J) and the scenario it ran.  Each run
gets a *label* — its variant, or the name given as ``LABEL=DIR`` — and the
runs are grouped by load mass; in every group the run labelled
``reference`` is the reference of eq. (7) (by default the lumped mass's run,
else the first: :func:`default_reference`),

``δX = (X_run − X_reference)/X_run · 100 %``,

the paper's deviation with the compared run's value as the denominator.
:func:`table_records` turns them into the records of :mod:`.tables`, which
lays them out as Tables 2–4; ``cranegen report`` builds its tables with the
same function (reference: the lumped mass), so ``cranegen compare`` on the
report's runs gives the report's tables.

Runs of different cycles (phase windows, law or strokes) are not compared
unless the caller says so: the same phase number would then name different
motions.

Figures (:func:`write_figures`, ``cranegen compare -o DIR``): the load's
kinetic energy against time for every load mass (Fig. 4, from each run's
``timeseries.npz`` or ``.csv``), the indicators E_max, Ē, Ê per phase as
bars (Figs. 7 and 8 and the same for E_max) and the δ of eq. (7) (the
report's Fig. 9), each run named by its label.  They are drawn by the
report's functions (:mod:`.figures`, :mod:`.delta_figures`);
:func:`indicator_figure_jobs` is what both commands call for the bars.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ...errors import UserError
from ..cycle import indicators as ind
from ..cycle.machine import Machine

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


#: the variant of the paper's reference load (eq. (7)): the lumped mass
LUMPED = "lumped"


def default_reference(runs: Sequence[tuple[str, Path, Mapping]]) -> str:
    """The label ``compare`` takes as the reference when none is named: the first run whose load is the
    lumped mass (the paper's reference of eq. (7), as in the report), else the first run."""
    if not runs:
        raise UserError("no runs to compare (allowed: one or more run folders)")
    return next((label for label, _f, s in runs if s["variant"] == LUMPED), runs[0][0])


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


#: the bars of one indicator: (file name, title) in the report (Figs. 7, 8) and in compare
PER_PHASE_FIGURES = {
    "E_max": ("max_per_phase.png", "Maximum of the load kinetic energy per phase"),
    "E_mean": ("fig7_mean_per_phase.png", "Integral mean of the load kinetic energy per phase"),
    "E_dev": ("fig8_deviation_per_phase.png", "Average deviation from the integral mean per phase"),
}


def indicator_figure_jobs(records: list[dict], out_dir: Path, machine, quantities: Sequence[str],
                          delta_labels: Mapping[str, str] | None, delta_title: str | None = None,
                          legend_title: str = "load model") -> list[tuple]:
    """The bar figures of the indicators, as ``(function, args, kwargs)`` jobs (``report`` runs them in its pool).

    Parameters
    ----------
    records : table records (:func:`table_records`), energies in J, δ in %
    out_dir : the folder the PNG files go to
    machine : names the phases and the paper's variants in the legends
    quantities : the indicators drawn as bars per phase (keys of :data:`PER_PHASE_FIGURES`)
    delta_labels : label -> legend name for the δ figure (``fig9_delta.png``); None: no δ figure
    delta_title : the δ figure's title (default: the report's)
    legend_title : what the bars of one phase differ in
    """
    from .delta_figures import DEFAULT_TITLE, plot_delta
    from .figures import plot_per_phase

    jobs = []
    if delta_labels is not None:
        jobs.append((plot_delta, (records, out_dir / "fig9_delta.png", dict(delta_labels)),
                     {"title": delta_title or DEFAULT_TITLE}))
    for quantity in quantities:
        name, title = PER_PHASE_FIGURES[quantity]
        kwargs = {"machine": machine} | ({"legend_title": legend_title} if legend_title != "load model" else {})
        jobs.append((plot_per_phase, (records, quantity, out_dir / name, title), kwargs))
    return jobs


def energy_series(folder: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """``(t, E_load)`` (s, J) of a run folder's time series (``timeseries.npz``, else ``.csv``); None without one."""
    npz, csv = folder / "timeseries.npz", folder / "timeseries.csv"
    try:
        if npz.is_file():
            with np.load(npz, allow_pickle=False) as z:
                names, data = [str(n) for n in z["names"]], np.asarray(z["data"], dtype=float)
        elif csv.is_file():
            with open(csv) as fh:
                names = [h.rsplit(" [", 1)[0] for h in fh.readline().strip().split(",")]
            data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
        else:
            return None
        return data[:, names.index("t")], data[:, names.index("E_load")]
    except (OSError, ValueError, KeyError) as err:
        raise UserError(f"{folder}: cannot read the run's time series for the figures ({err})") from None


def write_figures(runs: Sequence[tuple[str, Path, Mapping]], records: list[dict], reference: str | None,
                  out_dir: Path, machine: Machine, log=print) -> list[Path]:
    """The compare figures as PNG files in ``out_dir``; returns the files written.

    * ``fig4_kinetic_energy_<mass>kg.png``: E_load(t) (kJ) of every run of
      that load mass, labelled as the user labelled it, the phase windows of
      the first run's scenario shaded — left out, with a line in ``log``,
      when a run of the group has no time series;
    * ``max_per_phase.png``, ``fig7_mean_per_phase.png``,
      ``fig8_deviation_per_phase.png``: E_max, Ē, Ê (kJ) per phase, a bar per
      (mass, run);
    * ``fig9_delta.png``: δ of eq. (7) (%) of every run against ``reference``
      (not drawn without deviations).
    """
    from .figures import plot_kinetic_energy

    out_dir = Path(out_dir)
    labels = {label: label for label, _f, _s in runs}
    written = []
    for mass in sorted({float(s["mass_kg"]) for _l, _f, s in runs}):
        group = [(label, folder, s) for label, folder, s in runs if float(s["mass_kg"]) == mass]
        series = {label: energy_series(folder) for label, folder, _s in group}
        missing = [label for label, v in series.items() if v is None]
        if missing:
            log(f"compare: no Fig. 4 at {mass:g} kg: run{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
                f"kept no time series (timeseries.npz or .csv)")
            continue
        windows = _windows(group[0][2])
        t0 = next(iter(series.values()))[0]
        written.append(plot_kinetic_energy(t0, dict(series), windows, out_dir / f"fig4_kinetic_energy_{mass:g}kg.png",
                                           title=f"Kinetic energy of the load, {mass:g} kg", machine=machine,
                                           legend_title="run"))
    has_delta = any(r.get("delta_E_max") is not None for r in records)
    ref_title = f"Deviation δ from {reference!r} of the same load mass, eq. (7)"
    for function, args, kwargs in indicator_figure_jobs(records, out_dir, machine, ("E_max", "E_mean", "E_dev"),
                                                        labels if has_delta else None, ref_title, "run"):
        written.append(function(*args, **kwargs))
    return written


def _windows(summary: Mapping) -> list[tuple[str, float, float]]:
    """The phase windows ``(name, start, end)`` (s) of a run's scenario, in the order of its phases."""
    cycle = summary["scenario"].get("cycle") or {}
    return [(p["name"], float(cycle[p["name"]][0]), float(cycle[p["name"]][1])) for p in summary["phases"]
            if p.get("name") in cycle]
