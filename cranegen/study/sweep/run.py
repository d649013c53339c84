"""``cranegen sweep``: many runs of the work cycle on a dask cluster, results on disk as they arrive.

The pipeline, in the stages of :func:`run_sweep` (each a function below):

1. read the sweep file and expand it into runs, each with its ``run_id``
   (:mod:`cranegen.study.sweep.plan`);
2. open the results folder and drop the runs it already holds
   (:mod:`cranegen.study.sweep.store`);
3. record the runs the scenario rejected as ``bad_input`` rows;
4. compile the variants' code once, on the client, before any worker starts;
5. start a ``LocalCluster`` (or connect to ``--scheduler``, or start Slurm
   jobs: :mod:`cranegen.study.sweep.cluster`) and load the generated code in
   every worker (:class:`~cranegen.study.sweep.worker.WarmUp`);
6. pack the runs into batches of about :data:`BATCH_SECONDS` of work and
   submit them, longest first;
7. write each finished batch as a part file, consolidate ``runs.parquet`` /
   ``runs.csv`` every :data:`CONSOLIDATE_SECONDS` and at the end.

Nothing is lost: a worker process that dies costs its batch a retry (dask
reschedules it), a run appears once however often it was computed (the
consolidation keeps one row per ``run_id``), and an interrupted sweep —
Ctrl-C, or SIGTERM, which a batch system sends at its time limit and
``scancel`` and ``kill`` send — consolidates what it has, and started again
into the same folder runs only what is missing.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ...errors import Terminated, UserError  # Terminated: re-exported, the sweep raises it
from ..cycle.progress import Progress as _SharedProgress
from .plan import RunSpec, SweepPlan, load_sweep
from .store import ResultStore
from .worker import WarmUp, run_package_batch, warm
# where the runs go; importable from here as before (the CLI and the studies import them from run)
from .cluster import SLURM_DEFAULTS, check_cluster, cluster_options, dask_client, scheduler_address  # noqa: F401

#: warn when no worker has been connected for this long, and again as often (s)
NO_WORKER_SECONDS = 10.0

#: target work per task (s): long enough that scheduling (~ms per task) is noise,
#: short enough that a killed worker loses little and the progress bar moves
BATCH_SECONDS = 1.5
#: rebuild runs.parquet / runs.csv at least this often while a sweep runs (s)
CONSOLIDATE_SECONDS = 30.0
#: rough cost of one RK4 step with the compiled code (s); only the batch sizes depend on it
_SECONDS_PER_STEP = 12e-6
# at least this many batches per worker, so the last ones finish together
_BATCHES_PER_WORKER = 4


@dataclass
class Batch:
    key: str
    runs: list[RunSpec]
    cost: float  # estimated seconds of work


#: steps/s of the batched block against the single one (measured: ``make bench-sweep``); only batch sizes use it
_BATCH_SPEEDUP = 2.0


def estimated_seconds(run: RunSpec) -> float:
    """Rough wall time of one run (s): RK4 steps over the cycle times the cost of a step."""
    cycle = run.scenario_data["cycle"]
    t_end = max(float(w[1]) for k, w in cycle.items() if k != "law")
    return t_end / run.step * _SECONDS_PER_STEP


def make_batches(runs: list[RunSpec], workers: int, batch_seconds: float = BATCH_SECONDS,
                 lanes: int = 1) -> list[Batch]:
    """Pack ``runs`` into batches of one variant and about ``batch_seconds`` of work, longest first.

    Runs are packed in groups of ``lanes`` runs of one variant and one step
    (what the batched block steps together, at about :data:`_BATCH_SPEEDUP`
    times the single rate).  A batch never holds more than ``1 / (4 · workers)``
    of the groups, so a small sweep still keeps every worker busy until near
    its end.
    """
    lanes = max(1, lanes)
    by_kind: dict[tuple, list[RunSpec]] = {}
    for r in runs:
        by_kind.setdefault((r.variant, r.step), []).append(r)
    groups = [rs[i:i + lanes] for rs in by_kind.values() for i in range(0, len(rs), lanes)]
    cap = max(1, math.ceil(len(groups) / (_BATCHES_PER_WORKER * max(1, workers))))
    speedup = _BATCH_SPEEDUP if lanes > 1 else 1.0
    batches = []
    current, cost, n_groups, variant = [], 0.0, 0, None
    for g in groups:
        c = sum(estimated_seconds(r) for r in g) / (speedup if len(g) > 1 else 1.0)
        if current and (g[0].variant != variant or cost + c > batch_seconds or n_groups >= cap):
            batches.append(_batch(current, cost))
            current, cost, n_groups = [], 0.0, 0
        current.extend(g)
        cost += c
        n_groups += 1
        variant = g[0].variant
    if current:
        batches.append(_batch(current, cost))
    return sorted(batches, key=lambda b: -b.cost)


def _batch(runs: list[RunSpec], cost: float) -> Batch:
    digest = hashlib.sha256("".join(r.run_id for r in runs).encode()).hexdigest()[:16]
    return Batch(f"cranegen-sweep-{digest}", runs, cost)


# -- progress --------------------------------------------------------------------------

class Progress(_SharedProgress):
    """Runs done, failed, runs/s and time left (:class:`cranegen.study.cycle.progress.Progress`), labelled
    ``what`` ("sweep", or the study a sweep is part of)."""

    def __init__(self, total: int, enabled: bool, log, every: float | None = None, what: str = "sweep"):
        super().__init__(total, what, "run", enabled, log, every)


# -- the cluster -------------------------------------------------------------------------

@contextlib.contextmanager
def sigterm_as_interrupt():
    """Within: SIGTERM raises :class:`Terminated` in the main thread (once; a second one is ignored)."""
    def handler(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # the cleanup must not be cut short by a repeat
        raise Terminated()

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: the default disposition stays
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _n_workers(client) -> int:
    """Worker threads the cluster has now (at least 1: on a batch system workers may still be queued)."""
    return max(1, sum(client.nthreads().values()))


# -- the sweep ------------------------------------------------------------------------------

def run_sweep(spec: str | Path | SweepPlan, out: str | Path, *, workers: int | None = None,
              scheduler: str | None = None, client=None, keep_timeseries: bool = False,
              progress: bool = True, log=None, batch_seconds: float = BATCH_SECONDS,
              consolidate_seconds: float = CONSOLIDATE_SECONDS, on_result=None, machine=None,
              run_timeout: float | None = None, progress_seconds: float | None = None,
              no_worker_seconds: float = NO_WORKER_SECONDS, batched: bool = True, cluster: str | None = None,
              cluster_options: dict | None = None, jobs: int | None = None, label: str = "sweep") -> dict:
    """Run every run of the sweep file ``spec`` that ``out`` does not hold yet.

    Parameters
    ----------
    spec : sweep file (or an already read :class:`SweepPlan`)
    out : results folder (created); see :mod:`cranegen.study.sweep.store`
    workers : processes of the local cluster (default: the cores available)
    scheduler : address of a running dask scheduler, instead of a local cluster (:func:`scheduler_address`)
    client : a ``distributed.Client`` to use as it is (neither started nor closed here)
    keep_timeseries : also write ``timeseries/<run_id>.npz`` per run (workers write it: ``out`` must be
        visible to them)
    progress : show progress on stderr (a bar on a terminal, else a line every ``progress_seconds``)
    log : where messages go (default: stderr)
    batch_seconds : target work per dask task (s)
    consolidate_seconds : rebuild runs.parquet / runs.csv at least this often (s)
    on_result : called with the summary so far after every batch that reached disk
    machine : the :class:`~cranegen.study.cycle.machine.Machine` a sweep file is read for (required
        with a file); a :class:`SweepPlan` holds its own (its base scenario's)
    run_timeout : wall-clock seconds a run may take (s); it then stops, its row says ``timeout``, and a
        later sweep into ``out`` runs it again.  Runs stepped together share the limit.
    label : what the progress bar and lines are called (a study names its part, e.g. "robustness 2/3")
    progress_seconds : a progress line at least this often, results or not (s; default
        :func:`cranegen.study.cycle.progress.progress_seconds`: 30, or ``$CRANEGEN_PROGRESS_SECONDS``)
    no_worker_seconds : warn after this long without a connected worker, and again as often (s)
    batched : step runs of one variant and step together with the batched block (same rows)
    cluster, cluster_options, jobs : start the workers in ``jobs`` jobs of a batch system ("slurm", through
        dask-jobqueue; ``cluster_options`` are ``SLURMCluster``'s keywords, over :data:`SLURM_DEFAULTS`)

    Returns
    -------
    dict
        Counts (``runs``, ``skipped``, ``executed``, ``ok``, ``diverged``, ``bad_input``, ``timeout``,
        ``missing``, ``internal_errors``), ``errors`` (first few), times and rates.

    A KeyboardInterrupt (Ctrl-C) or SIGTERM (:class:`Terminated`, a
    KeyboardInterrupt too) cancels the batches in flight, keeps and
    consolidates everything recorded, and propagates; running the same
    command again resumes.  A bad ``scheduler`` address, or one where no
    scheduler answers, fails before ``out`` is created.
    """
    log = log or (lambda text: print(text, file=sys.stderr))
    t_start = time.perf_counter()
    plan, scheduler = _read_plan(spec, machine, scheduler, client, run_timeout, cluster, cluster_options, jobs,
                                 progress, log)                                   # 1. the runs
    with contextlib.ExitStack() as stack:
        stack.enter_context(sigterm_as_interrupt())
        if scheduler is not None and client is None:  # reach it before the folder is made
            client = stack.enter_context(dask_client(scheduler=scheduler))
        store = stack.enter_context(ResultStore(out, plan))
        todo, summary = _pending(store, plan)                                     # 2., 3.
        if not todo:
            _finish_despite_sigterm(store, plan, summary)
        else:
            _run_pending(todo, store, plan, summary, workers=workers, client=client, cluster=cluster,
                         cluster_options=cluster_options, jobs=jobs, keep_timeseries=keep_timeseries,
                         batched=batched, batch_seconds=batch_seconds, progress=progress, log=log,
                         progress_seconds=progress_seconds, label=label, consolidate_seconds=consolidate_seconds,
                         on_result=on_result, run_timeout=run_timeout, no_worker_seconds=no_worker_seconds)
    summary["wall_time_s"] = time.perf_counter() - t_start
    if summary.get("compute_wall_s"):
        summary["runs_per_s"] = summary["executed"] / summary["compute_wall_s"]
    return summary


def _read_plan(spec, machine, scheduler: str | None, client, run_timeout: float | None, cluster: str | None,
               cluster_options: dict | None, jobs: int | None, progress: bool, log) -> tuple[SweepPlan, str | None]:
    """Stage 1: the settings checked and the sweep read, before anything is created; ``(plan, the
    scheduler's address normalised)``.  A sweep whose every run the scenario rejects is a UserError."""
    if run_timeout is not None and not run_timeout > 0:
        raise UserError(f"--run-timeout: expected a number of seconds > 0, got {run_timeout!r}")
    if scheduler is not None and client is None:
        scheduler = scheduler_address(scheduler)  # before anything exists
    check_cluster(cluster, cluster_options, jobs)
    plan = spec if isinstance(spec, SweepPlan) else load_sweep(spec, machine)
    if plan.runs and all(r.status == "bad_input" for r in plan.runs):  # the file is wrong, not one value
        raise UserError(f"every run of the sweep is rejected, e.g. {plan.runs[0].message}")
    for note in plan.notes:
        if progress:
            log(f"sweep: {note}")
    return plan, scheduler


def _pending(store: ResultStore, plan: SweepPlan) -> tuple[list[RunSpec], dict]:
    """Stages 2 and 3: the runs the folder does not hold yet, the rejected ones among them recorded as
    ``bad_input`` rows; ``(the runs to compute, the summary so far)``."""
    done = store.done_ids()
    todo = [r for r in plan.runs if r.run_id not in done]
    rejected = [r for r in todo if r.status == "bad_input"]
    todo = [r for r in todo if r.status != "bad_input"]
    store.append([_bad_input_row(r) for r in rejected])  # rejected runs are results
    summary = {"out": str(store.out), "runs": len(plan.runs), "expanded": plan.expanded,
               "skipped": len(plan.runs) - len(todo) - len(rejected), "executed": 0,
               "recorded_now": len(rejected), "internal_errors": 0, "lost_batches": 0, "errors": []}
    return todo, summary


def _run_pending(todo: list[RunSpec], store: ResultStore, plan: SweepPlan, summary: dict, *, workers, client,
                 cluster, cluster_options, jobs, keep_timeseries: bool, batched: bool, batch_seconds: float,
                 progress: bool, log, progress_seconds, label: str, consolidate_seconds: float, on_result,
                 run_timeout, no_worker_seconds: float) -> None:
    """Stages 4 to 7 (the keywords are :func:`run_sweep`'s): compile the variants once here, start the
    cluster and warm its workers, pack ``todo`` into batches, collect them into ``store`` and write its
    tables, also after Ctrl-C or SIGTERM."""
    machine = plan.base.machine
    for v in sorted({r.variant for r in todo}):                   # 4. compile once, here
        warm(v, machine)
    ts_dir = None
    if keep_timeseries:
        ts_dir = store.out / "timeseries"
        ts_dir.mkdir(exist_ok=True)
    package = machine.directory  # the machine the workers run (None: the built-in crane)
    lanes = min(machine.module(v).BATCH_LANES for v in {r.variant for r in todo}) if batched else 1
    with dask_client(workers, None, client, cluster, cluster_options, jobs,
                     str(store.out / "slurm-logs")) as c:                          # 5. the cluster
        c.register_plugin(WarmUp(sorted({r.variant for r in todo}), package,
                                 ignore_sigint=client is None), name=WarmUp.name)
        n = _n_workers(c)
        batches = make_batches(todo, n, batch_seconds, lanes)     # 6. the tasks
        summary.update(workers=n, batches=len(batches))
        t0 = time.perf_counter()
        try:
            _collect(c, batches, store, summary, Progress(len(todo), progress, log, progress_seconds, label),
                     consolidate_seconds, on_result, None if ts_dir is None else str(ts_dir.resolve()),
                     package, run_timeout, no_worker_seconds, log if progress else (lambda text: None))
        finally:
            summary["compute_wall_s"] = time.perf_counter() - t0
            _finish_despite_sigterm(store, plan, summary)          # 7. the tables, also after Ctrl-C


def _bad_input_row(run: RunSpec) -> dict:
    return {"run_id": run.run_id, "status": "bad_input", "message": run.message, "variant": run.variant,
            **run.values}


def _connected_workers(client) -> int | None:
    """Workers the scheduler knows now (None if it could not be asked)."""
    try:
        return len(client.scheduler_info(n_workers=-1).get("workers", {}))
    except TypeError:  # an older distributed without n_workers
        return len(client.scheduler_info().get("workers", {}))
    except Exception:  # noqa: BLE001 - a status question; the results loop reports real trouble
        return None


def _collect(client, batches: list[Batch], store: ResultStore, summary: dict, bar: Progress,
             consolidate_seconds: float, on_result, ts_dir: str | None, package: str | None,
             run_timeout: float | None = None, no_worker_seconds: float = NO_WORKER_SECONDS, warn=None) -> None:
    """Submit ``batches`` and write each result as it arrives; a timer keeps progress and warnings going."""
    from distributed import as_completed

    futures = {client.submit(run_package_batch, package, [r.task() for r in b.runs], ts_dir, run_timeout,
                             key=b.key, pure=False): b
               for b in batches}
    last = time.perf_counter()
    pending = as_completed(list(futures))
    no_worker_since, warned_at, checked_at = None, None, -math.inf
    try:
        while not pending.is_empty():
            if not pending.has_ready():
                time.sleep(0.1)  # Ctrl-C and SIGTERM arrive here too
                now = time.perf_counter()
                bar.tick()
                if now - checked_at >= 1.0:
                    checked_at = now
                    if _connected_workers(client) == 0:
                        no_worker_since = no_worker_since or now
                        if now - no_worker_since >= no_worker_seconds and (
                                warned_at is None or now - warned_at >= no_worker_seconds):
                            warned_at = now
                            if warn is not None:
                                address = getattr(client.scheduler, "address", "the scheduler")
                                warn(f"sweep: warning: no dask worker connected to {address} for "
                                     f"{now - no_worker_since:.0f} s; start workers with `dask worker {address}`")
                    else:
                        no_worker_since = None
                continue
            for fut in pending.next_batch(block=False):
                _take(fut, futures.pop(fut), store, summary, bar)
                if on_result is not None:
                    on_result(dict(summary))
            if time.perf_counter() - last >= consolidate_seconds:
                store.consolidate()
                last = time.perf_counter()
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        bar.close()


def _take(fut, batch: Batch, store: ResultStore, summary: dict, bar: Progress) -> None:
    """Record one finished (or lost) batch."""
    if fut.status != "finished":  # lost more often than dask allows (KilledWorker), or cancelled
        summary["lost_batches"] += 1
        err = fut.exception() if fut.status == "error" else None
        reason = f"{type(err).__name__}: {err}" if err is not None else fut.status
        _note_error(summary, f"batch of {len(batch.runs)} {batch.runs[0].variant} runs: {reason}")
        bar.update(len(batch.runs), len(batch.runs))
        return
    result = fut.result()
    fut.release()
    store.append(result["rows"])
    summary["executed"] += len(result["rows"]) + len(result["errors"])
    summary["recorded_now"] += len(result["rows"])
    summary["internal_errors"] += len(result["errors"])
    for e in result["errors"]:
        _note_error(summary, f"run {e['run_id'][:12]} ({e['variant']}): {e['error']}")
    failed = sum(r["status"] != "ok" for r in result["rows"]) + len(result["errors"])
    bar.update(len(result["rows"]) + len(result["errors"]), failed)


def _note_error(summary: dict, text: str) -> None:
    if len(summary["errors"]) < 5:
        summary["errors"].append(text)


def _finish_despite_sigterm(store: ResultStore, plan: SweepPlan, summary: dict) -> None:
    """:func:`_finish`, completed even when SIGTERM arrives in the middle of it.

    The handler raises :class:`Terminated` once and then ignores SIGTERM, so a consolidation it cut short
    is simply made again, to the end, before the termination goes on: the tables are never left half written.
    """
    try:
        _finish(store, plan, summary)
    except Terminated:
        _finish(store, plan, summary)
        raise


def _finish(store: ResultStore, plan: SweepPlan, summary: dict) -> None:
    """Consolidate and count this sweep's runs by status."""
    table = store.consolidate()
    ids = {r.run_id for r in plan.runs}
    counts = {"ok": 0, "diverged": 0, "bad_input": 0, "timeout": 0}
    messages: list[str] = []
    if table is not None:
        for rid, status, message in zip(*(table.column(c).to_pylist() for c in ("run_id", "status", "message"))):
            if rid in ids:
                counts[status] = counts.get(status, 0) + 1
                if status != "ok" and message and message not in messages and len(messages) < 3:
                    messages.append(message)
    summary.update(counts)
    summary["missing"] = len(plan.runs) - sum(counts.values())  # timed-out runs have a row: not missing
    summary["failure_messages"] = messages


def format_summary(summary: dict) -> str:
    """The closing lines of ``cranegen sweep`` for a person."""
    rate = f", {summary['runs_per_s']:.2f} runs/s on {summary.get('workers')} workers" \
        if summary.get("runs_per_s") else ""
    lines = [f"sweep: {summary['runs']} runs: {summary['ok']} ok, {summary['diverged']} diverged, "
             f"{summary['bad_input']} bad input, "
             + (f"{summary['timeout']} timed out (run again to retry them), " if summary.get("timeout") else "")
             + f"{summary['missing']} missing "
             f"({summary['skipped']} were already in {summary['out']}/, {summary['executed']} ran now{rate}; "
             f"{summary['wall_time_s']:.1f} s)"]
    lines += [f"  e.g. {m}" for m in summary.get("failure_messages", [])]
    lines.append(f"wrote {summary['out']}/runs.parquet and runs.csv")
    return "\n".join(lines)
