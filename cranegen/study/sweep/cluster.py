"""Where a sweep's runs go: a dask client of a local cluster, a running scheduler or a batch system's jobs.

:func:`dask_client` gives the client every study runs its batches through:
the one a caller passes, one to ``--scheduler`` (:func:`scheduler_address`
checks the address before anything is created or contacted), one of the
workers in Slurm jobs (``--cluster slurm``, dask-jobqueue; checked early by
:func:`check_cluster`), or a ``LocalCluster`` of single-threaded worker
processes started and closed with it.  The sweep itself:
:mod:`cranegen.study.sweep.run`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import signal

from ...errors import UserError

#: the address forms --scheduler takes
ADDRESS_FORMS = "tcp://HOST:PORT, tls://HOST:PORT or HOST:PORT (PORT 1-65535)"
#: how long the client tries to reach a --scheduler before it gives up
CONNECT_TIMEOUT = "20s"
#: batch systems whose jobs can hold a sweep's workers (dask-jobqueue)
CLUSTERS = ("slurm",)
#: a Slurm job's defaults: one single-threaded worker process per core, as a local cluster has
SLURM_DEFAULTS = {"cores": 1, "processes": 1, "memory": "2GB", "walltime": "01:00:00"}


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def cluster_options(pairs) -> dict:
    """``--cluster-option NAME=VALUE`` lines as keywords of the jobqueue cluster (a number where it reads as one)."""
    out = {}
    for text in pairs or ():
        name, eq, value = text.partition("=")
        if not eq or not name.strip() or not value.strip():
            raise UserError(f"--cluster-option {text!r}: expected NAME=VALUE, e.g. queue=debug, cores=4, "
                            f"memory=8GB, walltime=02:00:00 (the keywords of dask_jobqueue.SLURMCluster)")
        value = value.strip()
        for cast in (int, float):
            try:
                value = cast(value)
                break
            except ValueError:
                continue
        out[name.strip()] = value
    return out


def check_cluster(cluster: str | None, options: dict | None = None, jobs: int | None = None) -> None:
    """Fail early, before anything is created, on a batch system that cannot be used here."""
    if cluster is None:
        if options:
            raise UserError("--cluster-option is for --cluster slurm (the keywords of its jobs)")
        if jobs is not None:
            raise UserError("--cluster-jobs is for --cluster slurm (how many batch jobs hold workers)")
        return
    if cluster not in CLUSTERS:
        raise UserError(f"--cluster {cluster!r}: unknown batch system (allowed: {', '.join(CLUSTERS)})")
    if shutil.which("sbatch") is None:
        raise UserError("--cluster slurm: sbatch not found on PATH; run on a Slurm login node (or bring one up "
                        "with benchmarks/slurm_sweep.sh)")
    try:
        import dask_jobqueue  # noqa: F401
    except ImportError:
        raise UserError("--cluster slurm needs dask-jobqueue: pip install dask-jobqueue") from None


@contextlib.contextmanager
def _slurm_client(options: dict, jobs: int, log_directory: str | None = None):
    """A SLURMCluster of ``jobs`` jobs (each ``processes`` workers) and its client; the jobs end with it."""
    from dask_jobqueue import SLURMCluster
    from distributed import Client

    from ...engine.compiler import cache_dir

    settings = {**SLURM_DEFAULTS, **options}
    # the workers find the compiled code where the client compiled it
    settings.setdefault("job_script_prologue", [f"export CRANEGEN_CACHE={cache_dir()}"])
    if log_directory is not None:  # the jobs' own output, not in the folder the command was started from
        settings.setdefault("log_directory", log_directory)
    try:
        cluster = SLURMCluster(**settings)
    except (TypeError, ValueError) as err:
        raise UserError(f"--cluster-option: {err}") from None
    with cluster, Client(cluster) as c:
        cluster.scale(jobs=jobs)
        yield c


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, client=None,
                cluster: str | None = None, options: dict | None = None, jobs: int | None = None,
                log_directory: str | None = None):
    """A dask ``Client``: ``client`` as given, one to ``scheduler``, one of a batch system's jobs (``cluster``
    "slurm", with ``options`` and ``jobs``), or a LocalCluster started and closed here."""
    if client is not None:
        yield client
        return
    from distributed import Client, LocalCluster

    if cluster is not None:
        check_cluster(cluster, options, jobs)
        with _slurm_client(options or {}, jobs or 1, log_directory) as c:
            yield c
        return

    if scheduler is not None:
        scheduler = scheduler_address(scheduler)
        try:
            c = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as err:
            raise UserError(f"--scheduler {scheduler!r}: cannot connect ({err}); start one with `dask scheduler` "
                            f"and workers with `dask worker {scheduler}`, or leave --scheduler out for a local "
                            f"cluster") from None
        with c:
            yield c
        return
    n = workers or default_workers()
    # Ctrl-C reaches the whole process group; the client handles it and closes the cluster, so the
    # workers ignore it (a worker inherits SIG_IGN through its start; WarmUp keeps it after a restart)
    with _sigint_ignored():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
    with cluster, Client(cluster) as c:
        yield c


def scheduler_address(text) -> str:
    """``text`` as a dask scheduler address ``proto://host:port``, or a UserError saying what is allowed.

    Checked before anything is created or contacted: a typo must not leave a
    results folder behind or surface as an internal error of the client.
    """
    where = "--scheduler"
    if not isinstance(text, str) or not text.strip():
        raise UserError(f"{where}: empty address (allowed: {ADDRESS_FORMS}); leave --scheduler out for a local "
                        f"cluster")
    text = text.strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme not in ("tcp", "tls"):
        raise UserError(f"{where} {text!r}: protocol {scheme!r} is not a dask scheduler's (allowed: {ADDRESS_FORMS})")
    host, colon, port = rest.rpartition(":")
    if not colon or not host or "/" in rest or any(c.isspace() for c in rest):
        raise UserError(f"{where} {text!r}: expected a host and a port (allowed: {ADDRESS_FORMS})")
    if host.startswith("[") != host.endswith("]"):
        raise UserError(f"{where} {text!r}: unbalanced brackets around an IPv6 host (allowed: {ADDRESS_FORMS})")
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise UserError(f"{where} {text!r}: port {port!r} is not a number in 1-65535 (allowed: {ADDRESS_FORMS})")
    return f"{scheme}://{host}:{int(port)}"


@contextlib.contextmanager
def _sigint_ignored():
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: nothing to do
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
