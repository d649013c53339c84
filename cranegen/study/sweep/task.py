"""What a dask worker of a sweep runs, entered through the machine the sweep is about.

The study reads the machine's facts (phases, drives, variants) when it is
first imported, from the active generated package
(:func:`cranegen.engine.variant.use_package`).  A worker is a fresh process:
the built-in package would be the active one.  So the tasks and the worker
plugin live here, in a module that imports nothing of the study at load
time: each first makes the sweep's package the active one, then imports
:mod:`cranegen.study.sweep.worker`.  ``package`` is the package's folder,
or None for the built-in crane.  A worker process serves one machine; a
shared cluster's workers that already ran another machine's sweep refuse
(a UserError for that batch) rather than mix two machines.
"""

from __future__ import annotations

import signal

from ...engine.variant import use_package


def run_batch(package: str | None, tasks: list[tuple], timeseries_dir: str | None = None) -> dict:
    """:func:`cranegen.study.sweep.worker.run_batch` on the machine of ``package``."""
    use_package(package)
    from .worker import run_batch as run

    return run(tasks, timeseries_dir)


try:  # the worker plugin needs distributed; the rest of this module does not
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:  # pragma: no cover - distributed is a dependency
    WorkerPlugin = object  # type: ignore[assignment,misc]


class WarmUp(WorkerPlugin):
    """Load the variants' generated code when a worker starts (also a worker restarted after a crash)."""

    name = "cranegen-sweep-warm-up"

    def __init__(self, variants, package: str | None = None, ignore_sigint: bool = False):
        self.variants = tuple(variants)
        self.package = package
        self.ignore_sigint = ignore_sigint  # a local cluster's workers: the client handles Ctrl-C

    def setup(self, worker=None):
        if self.ignore_sigint:
            try:
                signal.signal(signal.SIGINT, signal.SIG_IGN)
            except ValueError:  # not the main thread
                pass
        try:
            use_package(self.package)
            from .worker import warm

            for v in self.variants:
                warm(v)
        except Exception:  # noqa: BLE001 - the runs report it, one row or error each
            pass
