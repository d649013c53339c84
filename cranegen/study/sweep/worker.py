"""One batch of sweep runs, on a dask worker: simulate each run and condense it into a row.

A row is plain data: ``run_id``, ``status`` (``ok``, ``diverged``,
``bad_input``), ``message``, ``variant``, the run's varied values, the
indicators ``E_max_<phase>``, ``E_mean_<phase>``, ``E_dev_<phase>`` (J), the
audit figures ``max_constraint_residual`` and ``energy_balance_relative``,
and ``wall_time_s``.  A run that stops early still gives the indicators of
the phases it finished.

The worker process keeps what it imported — the generated modules with their compiled code — for all its tasks;
:class:`WarmUp` loads them when the worker starts, so the first task does not pay for it.  A task names
the machine it runs by its package's folder (:func:`run_package_batch`): a worker may serve several.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np

from ...errors import NumericalFailure, UserError
from ..cycle.indicators import INDICATOR_KEYS
from ..cycle.machine import Machine, machine_of
from ..cycle.results import columns, write_npz
from ..cycle.scenario import Scenario
from ..cycle.simulation import simulate

INDICATORS = INDICATOR_KEYS
AUDIT = ("max_constraint_residual", "energy_balance_relative")
# numerical trouble raised from inside the numerics (a singular matrix, an overflow) ends a run, not the sweep
_NUMERICAL = (NumericalFailure, ArithmeticError, np.linalg.LinAlgError)

def result_columns(machine: Machine | None = None) -> list[str]:
    """The indicator and audit columns of a row of ``machine`` (default: the built-in crane), in order."""
    phase_names = machine_of(machine).phase_names
    return [f"{k}_{p}" for k in INDICATORS for p in phase_names] + list(AUDIT) + ["wall_time_s"]


def simulate_case(variant: str, scenario: Scenario, step: float | None):
    """Run one case; return ``(state, message, run)``.

    The one place the sweep calls the simulation.  ``state`` is ``"complete"``,
    ``"diverged"``, ``"interrupted"`` or ``"bad_input"``; ``run`` is None when
    the run failed before its first step (statics, or its input).
    """
    try:
        run = simulate(variant, scenario, step=step)
    except NumericalFailure as err:  # the statics, before the first step
        return "diverged", f"at t = 0 s (static equilibrium): {err}", None
    except _NUMERICAL as err:
        return "diverged", f"{type(err).__name__}: {err}", None
    except UserError as err:
        return "bad_input", str(err), None
    state = run.status.value
    return state, ("" if run.complete else str(run.failure or state)), run


def warm(variant: str, machine: Machine | None = None) -> None:
    """Import ``variant``'s generated module and open its compiled code (compiling it into the cache if new)."""
    machine_of(machine).module(variant).compiled.load()


def _row_of(run) -> dict:
    row = {}
    by_phase = {ph["name"]: ph for ph in run.indicators()}
    for k in INDICATORS:
        for p in run.scenario.machine.phase_names:
            row[f"{k}_{p}"] = float(by_phase[p][k]) if p in by_phase else None
    audit = run.audit()
    for k in AUDIT:
        row[k] = float(audit[k])
    return row


def run_one(task: tuple, timeseries_dir: str | None = None, machine: Machine | None = None) -> dict | None:
    """The row of one run (:meth:`RunSpec.task`) of ``machine`` (default: the built-in crane), or None if it
    was interrupted (it is not a result)."""
    rid, variant, values, data, source, step = task
    row = {"run_id": rid, "variant": variant, **values}
    t0 = time.perf_counter()
    state, message, run = simulate_case(variant, Scenario(data, source, machine_of(machine), mass_given=True), step)
    if state == "interrupted":
        return None
    row["status"] = {"complete": "ok", "diverged": "diverged", "bad_input": "bad_input"}.get(state, "diverged")
    row["message"] = message
    if run is not None:
        row.update(_row_of(run))
        if timeseries_dir is not None:
            write_npz(Path(timeseries_dir) / f"{rid}.npz", *columns(run))
    row["wall_time_s"] = time.perf_counter() - t0
    return row


def run_batch(tasks: list[tuple], timeseries_dir: str | None = None, machine: Machine | None = None) -> dict:
    """Run ``tasks`` of ``machine`` (default: the built-in crane) one after the other; return
    ``{"rows": [...], "errors": [...]}``.

    An exception that is neither bad input nor numerical is a bug: it does not
    become a row (a later run of the sweep retries the run) but is reported in
    ``errors`` with the run's id, and the batch goes on.
    """
    rows, errors = [], []
    for task in tasks:
        try:
            row = run_one(task, timeseries_dir, machine)
        except Exception as err:  # noqa: BLE001 - reported to the client, which tells the user
            errors.append({"run_id": task[0], "variant": task[1], "error": f"{type(err).__name__}: {err}"})
            continue
        if row is not None:
            rows.append(row)
    return {"rows": rows, "errors": errors, "pid": os.getpid()}


def run_package_batch(package: str | None, tasks: list[tuple], timeseries_dir: str | None = None) -> dict:
    """:func:`run_batch` on the machine of the package folder ``package`` (None: the built-in crane): what a
    dask task of a sweep runs."""
    return run_batch(tasks, timeseries_dir, Machine.load(package))


try:  # the worker plugin needs distributed; the rest of this module does not
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:  # pragma: no cover - distributed is a dependency
    WorkerPlugin = object  # type: ignore[assignment,misc]


class WarmUp(WorkerPlugin):
    """Load the variants' generated code when a worker starts (also a worker restarted after a crash)."""

    name = "cranegen-sweep-warm-up"

    def __init__(self, variants, package: str | None = None, ignore_sigint: bool = False):
        self.variants = tuple(variants)
        self.package = package  # the machine's package folder; None for the built-in crane
        self.ignore_sigint = ignore_sigint  # a local cluster's workers: the client handles Ctrl-C

    def setup(self, worker=None):
        if self.ignore_sigint:
            try:
                signal.signal(signal.SIGINT, signal.SIG_IGN)
            except ValueError:  # not the main thread
                pass
        try:
            machine = Machine.load(self.package)
            for v in self.variants:
                warm(v, machine)
        except Exception:  # noqa: BLE001 - the runs report it, one row or error each
            pass
