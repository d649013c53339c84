"""One batch of sweep runs, on a dask worker: simulate each run and condense it into a row.

A row is plain data: ``run_id``, ``status`` (``ok``, ``diverged``,
``bad_input``, ``timeout``), ``message``, ``variant``, the run's varied
values, the indicators ``E_max_<phase>``, ``E_mean_<phase>``,
``E_dev_<phase>`` (J), the audit figures ``max_constraint_residual`` and
``energy_balance_relative``, ``wall_time_s``, and where and when it ran:
``host``, ``worker`` (the dask worker's address, or ``pid:<n>`` outside a
worker), ``started_at`` and ``ended_at`` (UTC).  A run that stops early
gives the indicators of the phases it finished before it stopped; the
phase it diverged in, and every later one, are null
(:meth:`cranegen.study.cycle.simulation.CycleRun.indicators`).

Runs of one variant and one step in a batch are stepped together, by the
generated batched block (:mod:`cranegen.engine.batched`), which gives each
run the rows its single run gives; a batch of one, or a back end without
the batched block, steps them one by one.

The worker process keeps what it imported — the generated modules with their compiled code — for all its tasks;
:class:`WarmUp` loads them when the worker starts, so the first task does not pay for it.  A task names
the machine it runs by its package's folder (:func:`run_package_batch`): a worker may serve several.
"""

from __future__ import annotations

import datetime
import os
import signal
import socket
import time
from pathlib import Path

import numpy as np

from ...errors import NumericalFailure, UserError
from ..cycle.indicators import INDICATOR_KEYS
from ..cycle.machine import Machine
from ..cycle.results import columns, write_npz
from ..cycle.scenario import Scenario
from ..cycle.simulation import simulate, simulate_many

INDICATORS = INDICATOR_KEYS
AUDIT = ("max_constraint_residual", "energy_balance_relative")
#: where and when a run ran (not results: a rerun elsewhere changes them)
PLACE = ("host", "worker", "started_at", "ended_at")
#: the row status of each way a run ends
STATUS = {"complete": "ok", "diverged": "diverged", "bad_input": "bad_input", "timed_out": "timeout"}
# numerical trouble raised from inside the numerics (a singular matrix, an overflow) ends a run, not the sweep
_NUMERICAL = (NumericalFailure, ArithmeticError, np.linalg.LinAlgError)

def result_columns(machine: Machine) -> list[str]:
    """The indicator and audit columns of a row of ``machine``, in order."""
    phase_names = machine.phase_names
    return [f"{k}_{p}" for k in INDICATORS for p in phase_names] + list(AUDIT) + ["wall_time_s"]


def place_columns() -> tuple[str, ...]:
    """The columns of where and when a run ran."""
    return PLACE


def simulate_case(variant: str, scenario: Scenario, step: float | None, timeout: float | None = None):
    """Run one case; return ``(state, message, run)``.

    The one place the sweep calls the simulation.  ``state`` is ``"complete"``,
    ``"diverged"``, ``"interrupted"`` or ``"bad_input"``; ``run`` is None when
    the run failed before its first step (statics, or its input).
    """
    try:
        deadline = None if timeout is None else time.perf_counter() + timeout
        run = simulate(variant, scenario, step=step, deadline=deadline)
    except NumericalFailure as err:  # the statics, before the first step
        return "diverged", statics_failure(err), None
    except _NUMERICAL as err:
        return "diverged", f"{type(err).__name__}: {err}", None
    except UserError as err:
        return "bad_input", str(err), None
    state = run.status.value
    return state, ("" if run.complete else str(run.failure or state)), run


def statics_failure(err: Exception) -> str:
    """The message of a run whose static equilibrium was not found."""
    return f"at t = 0 s (static equilibrium): {err}"


def warm(variant: str, machine: Machine) -> None:
    """Import ``variant``'s generated module and open its compiled code, the batched block too.

    Compiled into the cache if new: the client does it once before the
    workers start, so they do not all wait for gcc.
    """
    from ...engine.batched import batch_lanes

    module = machine.module(variant)
    module.compiled.load()
    batch_lanes(module)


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


def _utc(t: float) -> datetime.datetime:
    return datetime.datetime.fromtimestamp(t, datetime.timezone.utc)


def where_am_i() -> tuple[str, str]:
    """``(host, worker)``: this machine's name and the dask worker's address (``pid:<n>`` outside a worker)."""
    try:
        from distributed import get_worker

        worker = get_worker().address
    except (ImportError, ValueError):  # not inside a dask task
        worker = f"pid:{os.getpid()}"
    return socket.gethostname(), worker


def _row(task: tuple, state: str, message: str, run, wall: float, started: float, ended: float,
         timeseries_dir: str | None) -> dict:
    rid, variant, values, *_ = task
    row = {"run_id": rid, "variant": variant, **values, "status": STATUS.get(state, "diverged"),
           "message": message}
    if run is not None:
        row.update(_row_of(run))
        if timeseries_dir is not None:
            write_npz(Path(timeseries_dir) / f"{rid}.npz", *columns(run))
    host, worker = where_am_i()
    row.update(wall_time_s=wall, host=host, worker=worker, started_at=_utc(started), ended_at=_utc(ended))
    return row


def run_one(task: tuple, timeseries_dir: str | None, machine: Machine,
            timeout: float | None = None) -> dict | None:
    """The row of one run (:meth:`RunSpec.task`) of ``machine``, or None if it was interrupted (it is
    not a result); its time series into ``timeseries_dir`` (None: not kept)."""
    rid, variant, values, data, source, step = task
    started, t0 = time.time(), time.perf_counter()
    state, message, run = simulate_case(variant, Scenario(data, source, machine, mass_given=True), step, timeout)
    if state == "interrupted":
        return None
    return _row(task, state, message, run, time.perf_counter() - t0, started, time.time(), timeseries_dir)


def run_together(tasks: list[tuple], timeseries_dir: str | None, machine: Machine,
                 timeout: float | None = None) -> list:
    """The rows of runs of one variant and one step, stepped together by the batched block.

    Same rows as :func:`run_one` of each; ``wall_time_s`` is each run's share
    of the group's time, ``started_at``/``ended_at`` the group's.  The timeout
    applies to each group of lanes as a whole.
    """
    variant, step = tasks[0][1], tasks[0][5]
    scenarios = [Scenario(data, source, machine, mass_given=True) for _, _, _, data, source, _ in tasks]
    started, t0 = time.time(), time.perf_counter()
    runs = simulate_many(variant, scenarios, step, timeout)
    ended = time.time()
    rows = []
    for task, run in zip(tasks, runs):
        if isinstance(run, Exception):  # its statics
            rows.append(_row(task, "diverged", statics_failure(run), None, (time.perf_counter() - t0) / len(tasks),
                             started, ended, timeseries_dir))
            continue
        if run.status.value == "interrupted":
            continue
        message = "" if run.complete else str(run.failure or run.status.value)
        rows.append(_row(task, run.status.value, message, run, run.wall_time, started, ended, timeseries_dir))
    return rows


def _groups(tasks: list[tuple]) -> list[list[tuple]]:
    """Tasks of one variant and one step together, in their order of first appearance."""
    groups: dict = {}
    for task in tasks:
        groups.setdefault((task[1], task[5]), []).append(task)
    return list(groups.values())


def _batched(variant: str, machine: Machine) -> bool:
    from ...engine.batched import batch_lanes

    return batch_lanes(machine.module(variant)) > 0


def run_batch(tasks: list[tuple], timeseries_dir: str | None, machine: Machine,
              timeout: float | None = None) -> dict:
    """Run ``tasks`` of ``machine``; return ``{"rows": [...], "errors": [...]}``.

    Runs of one variant and one step go through the batched block together
    (:func:`run_together`); should that fail as a whole, they run one by one.
    An exception that is neither bad input nor numerical is a bug: it does
    not become a row (a later run of the sweep retries the run) but is
    reported in ``errors`` with the run's id, and the batch goes on.
    """
    rows, errors = [], []
    for group in _groups(tasks):
        if len(group) > 1 and _batched(group[0][1], machine):
            try:
                rows.extend(run_together(group, timeseries_dir, machine, timeout))
                continue
            except (UserError, *_NUMERICAL):  # one run's input or numbers: find it run by run
                pass
        for task in group:
            try:
                row = run_one(task, timeseries_dir, machine, timeout)
            except Exception as err:  # noqa: BLE001 - reported to the client, which tells the user
                errors.append({"run_id": task[0], "variant": task[1], "error": f"{type(err).__name__}: {err}"})
                continue
            if row is not None:
                rows.append(row)
    return {"rows": rows, "errors": errors, "pid": os.getpid()}


def run_package_batch(package: str | None, tasks: list[tuple], timeseries_dir: str | None = None,
                      timeout: float | None = None) -> dict:
    """:func:`run_batch` on the machine of the package folder ``package`` (None: the built-in crane): what a
    dask task of a sweep runs."""
    return run_batch(tasks, timeseries_dir, Machine.load(package), timeout)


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
