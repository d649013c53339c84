"""The study: six cases (three load variants × 1000 kg and 2000 kg) → Tables 2–4, Figs. 3–8.

Three stages, each a function: :func:`run_cases` (the independent runs, in a
process pool sized to the machine's cores), :func:`tabulate` (indicators and
the paper's eq. (7) deviations as table records) and :func:`draw` (the
figures, in the same pool); :func:`run_report` chains them and writes ``summary.json``.
Everything in the tables except the lumped-mass 1000 kg maxima (the
calibration target of the phase windows) is a prediction of the model.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager, nullcontext, suppress
from pathlib import Path


from ...engine.integrate import RunStatus
from ...errors import NumericalFailure, Terminated
from ...files import write_json, writable_dir
from ..cycle import indicators as ind
from ..cycle.machine import Machine
from ..cycle.progress import Progress
from . import compare, tables
from ..calibration.targets import MASSES, all_targets
from ..cycle.results import TIMESERIES_FORMATS, write_run
from ..cycle.scenario import Scenario
from ..cycle.simulation import simulate



#: in a worker of the report's pool: the event that says the report was interrupted (see _stopped_on_interrupt)
_STOP = None


def _init_worker(stop) -> None:
    global _STOP
    _STOP = stop
    # _stopped_on_interrupt stops a running case with SIGINT: a worker must not keep an ignored SIGINT it
    # inherited (a report started in the background, `cmd &`, or under nohup, ignores it from the start)
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _run_case(args) -> dict:
    variant, mass, scenario_data, source, machine, out_dir, step, keep = args
    if _STOP is not None and _STOP.is_set():  # a case the pool had queued before the interrupt: not started
        raise KeyboardInterrupt()
    scenario = Scenario(scenario_data, source, machine).with_changes({"load": {"mass_kg": mass}}, "report")
    try:
        run = simulate(variant, scenario, step=step)
    except NumericalFailure as err:  # the statics, before t = 0: say which case of the report failed
        raise NumericalFailure(f"report: {variant} {mass:g} kg, at t = 0 s (static equilibrium): {err}") from None
    s = write_run(run, Path(out_dir) / "runs" / f"{variant}_{int(mass)}kg", keep)
    if run.status is RunStatus.INTERRUPTED:  # Ctrl-C or SIGTERM, not a numerical failure: the command ends
        raise Terminated() if run.failure.startswith("terminated") else KeyboardInterrupt()
    drives = {name: run.column(rec["coordinate"]) for name, rec in machine.drives.items()}
    return {"variant": variant, "mass": mass, "t": run.t, "E": run.load_energy, "summary": s, "drives": drives,
            "complete": run.complete, "failure": run.failure}


def run_cases(out_dir: Path, scenario: Scenario, variants, masses, step: float | None = None,
              pool: ProcessPoolExecutor | None = None, keep: tuple[str, ...] = TIMESERIES_FORMATS,
              log=None, progress: bool = False) -> dict:
    """Simulate every (variant, mass) case, in ``pool`` if given; write each run's files under ``out_dir/runs``.

    Returns ``{(variant, mass): case}`` with the time grid, the load's kinetic
    energy, the drive coordinates (SI) and the run summary.  ``progress``: a bar or timed lines on stderr
    (:class:`~cranegen.study.cycle.progress.Progress`).

    Raises
    ------
    NumericalFailure
        A case did not complete (its partial files are kept).
    """
    machine = scenario.machine
    for v in variants:  # compile (or fetch from the cache) before forking
        machine.module(v).compiled.load()
    # the longest runs first, so the pool finishes together
    cases = sorted(((v, m) for v in variants for m in masses), key=lambda c: c[0] == "lumped")
    args = [(v, m, scenario.data, scenario.source, machine, str(out_dir), step, keep) for v, m in cases]
    results, t0 = [], time.perf_counter()
    # a bar on a terminal, else a line every few seconds: a case takes 5-40 s and nothing else moves meanwhile
    with Progress(len(args), "report", "run", enabled=progress, ticking=True) as bar:
        for r in (pool.map(_run_case, args) if pool is not None else map(_run_case, args)):
            results.append(r)
            bar.update(1, failed=0 if r["complete"] else 1)
            if log and bar.bar is None:  # a line per finished case (a bar on a terminal says as much)
                log(f"  run {len(results)}/{len(args)}: {r['variant']} {r['mass']:g} kg "
                    f"{'done' if r['complete'] else 'FAILED'} ({time.perf_counter() - t0:.1f} s)")
    failed = [r for r in results if not r["complete"]]
    if failed:
        msg = "; ".join(f"{r['variant']} {r['mass']:g} kg: {r['failure']}" for r in failed)
        raise NumericalFailure(f"report incomplete: {msg} (partial runs in {out_dir / 'runs'})")
    return {(r["variant"], r["mass"]): r for r in results}


def tabulate(by: dict, variants, masses) -> list[dict]:
    """Table records ``{mass_kg, variant, phase, name, E_max, E_mean, E_dev, delta_*}`` (J, %).

    δ by the paper's eq. (7) against the lumped mass, when it is among the variants.
    """
    runs = [(v, by[(v, mass)]["summary"]) for mass in masses for v in variants]
    return compare.table_records(runs, "lumped" if "lumped" in variants else None)


def _draw_one(job) -> Path:
    function, args, kwargs = job
    return function(*args, **kwargs)


def draw(by: dict, records: list[dict], windows, variants, masses, out_dir: Path,
         pool: ProcessPoolExecutor | None = None, *, machine: Machine) -> list[Path]:
    """Figs. 3–8 of the paper (and Fig. 4 for every further mass) as PNG files in ``out_dir``.

    Each figure is one job; with a ``pool`` they are drawn in parallel (a
    figure takes 0.3–0.6 s, most of it matplotlib's layout and PNG encoding).  ``machine`` names the
    drives and the variants.
    """
    from . import figures  # matplotlib: imported here, not at the module's import (see run_report)

    ref = by[(variants[0], masses[0])]
    t = ref["t"]
    drives = {}
    for name, rec in machine.drives.items():
        # SI → the unit a person reads (degrees for the column)
        drives[name] = (ref["drives"][name] / rec["display_factor"], rec["display_unit"], rec["label"])
    jobs = [(figures.plot_drives, (t, drives, windows, out_dir / "fig3_drives.png"), {})]
    for mass in masses:
        energies = {v: by[(v, mass)]["E"] for v in variants}
        name = "fig4_kinetic_energy.png" if mass == masses[0] else f"fig4_kinetic_energy_{int(mass)}kg.png"
        jobs.append((figures.plot_kinetic_energy, (t, energies, windows, out_dir / name),
                     {"title": f"Kinetic energy of the load, {mass:g} kg", "machine": machine}))
    lump = by[("lumped", masses[0])] if "lumped" in variants else ref
    lump_ind = lump["summary"]["phases"]
    case = f"{machine.variant_label(lump['variant'])}, {lump['mass']:g} kg"  # the figures name the run they read
    jobs.append((figures.plot_mean_illustration, (lump["t"], lump["E"], windows, lump_ind, out_dir / "fig5_mean.png"),
                 {"case": case}))
    jobs.append((figures.plot_deviation_illustration,
                 (lump["t"], lump["E"], windows, lump_ind, out_dir / "fig6_deviation.png"), {"case": case}))
    # Figs. 7, 8 and the δ chart: the code cranegen compare draws its bars with
    delta_labels = ({v: machine.variant_label(v) for v in variants} if "lumped" in variants and len(variants) > 1
                    else None)
    jobs += compare.indicator_figure_jobs(records, out_dir, machine, ("E_mean", "E_dev"), delta_labels)
    return list(pool.map(_draw_one, jobs)) if pool is not None else [_draw_one(j) for j in jobs]


def _mass_ratios(by: dict, variants, masses) -> dict:
    """Per variant and phase, each indicator at the second mass over the first."""
    if len(masses) != 2:
        return {}
    out = {}
    for v in variants:
        a, b = by[(v, masses[0])]["summary"]["phases"], by[(v, masses[1])]["summary"]["phases"]
        out[v] = [{"phase": x["phase"], **{k: (y[k] / x[k] if x[k] else None) for k in ind.INDICATOR_KEYS}}
                  for x, y in zip(a, b)]
    return out


def paper_fit(records: list[dict]) -> dict:
    """Relative error of the lumped-mass indicators against the paper's numbers they have (target key -> error)."""
    have = {(r["mass_kg"], r["phase"]): r for r in records if r["variant"] == "lumped"}
    return {t.key: have[(t.mass, t.phase)][t.indicator] / t.value - 1.0
            for t in all_targets() if (t.mass, t.phase) in have}


def fit_line(errors: dict) -> str:
    """One line: how the lumped runs meet the paper's numbers (worst error and where, median)."""
    worst_key = max(errors, key=lambda k: abs(errors[k]))
    median = statistics.median(abs(e) for e in errors.values())
    return (f"lumped fit to the paper's {len(errors)} numbers (Tables 2-4): worst {100 * abs(errors[worst_key]):.1f} % "
            f"({worst_key}), median {100 * median:.1f} %")


@contextmanager
def _stopped_on_interrupt(pool: ProcessPoolExecutor | None, stop):
    """On Ctrl-C or SIGTERM, end the pool's work now: the queued cases are cancelled, the running ones interrupted.

    Without this, leaving the pool waits for every case already submitted (the pool's exit runs its queue):
    a Ctrl-C took 15-22 s, a SIGTERM to the main process alone as long as the cases it had queued.  A running
    case gets SIGINT, as at a terminal: its simulate keeps the part it computed and the worker reports the
    interruption back; a case already handed to a worker's queue sees ``stop`` set and does not start.
    """
    try:
        yield
    except KeyboardInterrupt:
        if pool is not None:
            stop.set()
            # the pool's own processes (no public accessor): stopped by pid, never by name
            for proc in list((getattr(pool, "_processes", None) or {}).values()):
                if proc.is_alive() and proc.pid is not None:
                    with suppress(ProcessLookupError):
                        os.kill(proc.pid, signal.SIGINT)
            pool.shutdown(wait=True, cancel_futures=True)
        raise


def run_report(out_dir, scenario: Scenario, jobs: int | None = None,
               variants=None, masses=MASSES, step: float | None = None, log=print,
               keep: tuple[str, ...] = TIMESERIES_FORMATS, progress: bool = False) -> dict:
    """Run every case of the scenario's machine and write tables, figures and ``summary.json`` into
    ``out_dir``; each run's time series in the formats ``keep``; ``progress``: a bar (or timed lines)
    on stderr while the cases run."""
    machine = scenario.machine
    variants = tuple(variants or machine.variants)
    out_dir = writable_dir(Path(out_dir), "output folder")
    jobs = jobs or os.cpu_count() or 1
    t0 = time.perf_counter()
    cases = len(variants) * len(masses)
    # one pool for the runs and the figures (its processes fork once)
    stop = multiprocessing.Event() if jobs > 1 else None
    with ProcessPoolExecutor(max_workers=min(jobs, cases), initializer=_init_worker, initargs=(stop,)) \
            if jobs > 1 else nullcontext() as pool, _stopped_on_interrupt(pool, stop):
        log(f"report: {cases} runs ({', '.join(variants)} × {', '.join(f'{m:g}' for m in masses)} kg) "
            f"on {min(jobs, cases)} worker{'s' if min(jobs, cases) > 1 else ''} into {out_dir}/")
        # matplotlib takes 2-4 s to import: after the first line (a report says what it does at once), and before
        # the pool's processes fork, so they inherit it for the figures
        from . import figures  # noqa: F401
        by = run_cases(out_dir, scenario, variants, masses, step, pool, keep, log, progress)  # stage 1: run
        wall = time.perf_counter() - t0
        records = tabulate(by, variants, masses)  # stage 2: tabulate
        written = [str(p) for p in tables.write_tables(records, out_dir, machine)]
        figs = draw(by, records, scenario.windows, variants, masses, out_dir, pool, machine=machine)  # stage 3: draw
    summary = {
        "scenario": scenario.data,
        "masses_kg": list(masses),
        "variants": list(variants),
        "records": records,
        "mass_ratio_2000_over_1000": _mass_ratios(by, variants, masses),
        "runs": {f"{v}_{int(m)}kg": {k: case["summary"][k] for k in
                                     ("wall_time_s", "step_s", "rk4_steps", "audit", "statics", "backend")}
                 for (v, m), case in by.items()},
        "paper_fit": paper_fit(records),
        "wall_time_s": wall,
        "jobs": jobs,
        "files": written + [str(f) for f in figs],
    }
    write_json(out_dir / "summary.json", summary)
    log(tables.format_tables_text(records, machine))
    if summary["paper_fit"]:
        log(fit_line(summary["paper_fit"]))
    return summary
