"""Runs of candidate cycles for the calibration: on the sweep's Dask engine, remembered on disk.

A candidate is a point of the calibration's unknowns (:mod:`.unknowns`);
evaluating it runs the reference variant (the lumped mass) through the
cycle it describes at every target mass and returns the indicators of each
phase.  :class:`Evaluator` sends the runs of a batch to a Dask cluster (or
runs them in this process), and appends every result to a JSON-lines store
keyed by what decides the runs (the generated C and the parameter vector) —
so a calibration that is interrupted, or run again, redoes no run.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path

from ...errors import UserError
from ...files import write_atomic

REFERENCE = "lumped"


def run_candidate(base_data: dict, source: str, machine, changes: dict, masses, variant: str = REFERENCE,
                  upto: int | None = None):
    """Indicators of ``variant`` for one candidate at each mass: ``[[row per phase] per mass]``, or None.

    None means a run that could not be made (statics failed, the run diverged,
    or the candidate is not a valid scenario): the search treats it as a bad point.
    ``upto`` stops the runs at the end of that phase (1-based; a causal step of the search needs only the
    first phases).
    """
    from ...errors import NumericalFailure, UserError
    from ..cycle.scenario import Scenario
    from ..cycle.simulation import simulate

    try:
        base = Scenario(base_data, source, machine)
        out = []
        for mass in masses:
            sc = base.with_changes({**changes, "load": {"mass_kg": float(mass)}}, "calibration candidate")
            run = simulate(variant, sc, t_end=None if upto is None else sc.windows[upto - 1][2])
            if not run.complete:
                return None
            out.append([{k: row[k] for k in ("phase", "E_max", "E_mean", "E_dev")} for row in run.indicators()])
        return out
    except (NumericalFailure, UserError):
        return None


class Evaluator:
    """Evaluate batches of candidates in parallel, once each; results kept in ``store`` (JSON lines).

    Parameters
    ----------
    space : the calibration's :class:`~.unknowns.Space`
    base : the scenario the candidates change
    client : a ``distributed.Client`` (None: run in this process)
    store : the JSON-lines file of every result (None: keep them in memory only)
    progress : a :class:`~cranegen.study.cycle.progress.Progress` told of every run made (None: nothing)
    """

    def __init__(self, space, base, client=None, store: Path | None = None, progress=None):
        self.space, self.base, self.client, self.store = space, base, client, store
        self.progress = progress
        self.cache: dict[str, object] = {}
        self.runs = 0  # runs made by this evaluator (not found in the store)
        if store is not None and store.exists():
            for line in store.read_text().splitlines():
                try:
                    rec = json.loads(line)
                    self.cache[rec["key"]] = rec["result"]
                except (ValueError, KeyError, TypeError):
                    continue  # a line cut short by a kill: that run is simply made again

    def key(self, values: dict, masses, variant: str, upto) -> str:
        """What decides the runs of a candidate: the variant's generated C, and per mass the parameter
        vector, the step, the recording interval, the stop time and the residual bound (exact floats).

        Two candidates, or two versions of the default scenario, that make the same runs share one entry.
        """
        from ..cycle.run_inputs import run_parameters

        try:
            base = self.base.with_changes(self.space.changes(values), "calibration candidate")
        except UserError as err:  # not a valid scenario: the key says so, the run says None
            return hashlib.sha256(f"invalid {err}".encode()).hexdigest()[:24]
        module = self.base.machine.module(variant)
        parts = [sorted(module.SOURCE_SHA256.items()), variant]
        for mass in masses:
            sc = base.with_changes({"load": {"mass_kg": float(mass)}}, "calibration candidate")
            p = run_parameters(module, sc)
            t_end = sc.t_end if upto is None else sc.windows[upto - 1][2]
            parts.append([float(x).hex() for x in p] + [float(v).hex() for v in
                         (sc.step(variant), sc.record_interval, t_end, sc.max_residual)])
        return hashlib.sha256(json.dumps(parts).encode()).hexdigest()[:24]

    def __call__(self, points: list[dict], masses, variant: str = REFERENCE, upto: int | None = None) -> list:
        """The results of ``points`` (each as :func:`run_candidate` returns), in order."""
        keys = [self.key(p, masses, variant, upto) for p in points]
        todo = {}
        for k, p in zip(keys, points):
            if k not in self.cache and k not in todo:
                todo[k] = p
        if todo:
            changes = [self.space.changes(p) for p in todo.values()]
            args = (self.base.data, self.base.source, self.base.machine)
            if self.client is None:
                fresh = []
                for c in changes:
                    fresh.append(run_candidate(*args, c, masses, variant, upto))
                    self._made(len(masses))
            else:
                n = len(changes)
                futures = self.client.map(run_candidate, *([a] * n for a in args), changes, [list(masses)] * n,
                                          [variant] * n, [upto] * n, pure=False)
                fresh = []
                for f in futures:  # in order, one at a time: the progress moves with the batch
                    fresh.append(f.result())
                    self._made(len(masses))
            lines = []
            for k, r in zip(todo, fresh):
                self.cache[k] = r
                lines.append(json.dumps({"key": k, "result": r}))
            self.runs += len(todo) * len(masses)
            self._append(lines)
        return [self.cache[k] for k in keys]

    def _made(self, runs: int) -> None:
        if self.progress is not None:
            self.progress.update(runs)

    def _append(self, lines: list[str]) -> None:
        if self.store is None:
            return
        if not self.store.exists():
            write_atomic(self.store, "")
        with self.store.open("a") as fh:  # whole lines, flushed per batch: a kill loses at most one batch
            fh.write("".join(line + "\n" for line in lines))
            fh.flush()
            os.fsync(fh.fileno())


def indicator_value(result, targets_index: dict, target) -> float:
    """The model's value (J) of ``target`` in an evaluation ``result`` (NaN if absent)."""
    if result is None:
        return math.nan
    rows = result[targets_index[target.mass]]
    for row in rows:
        if row["phase"] == target.phase:
            return float(row[target.indicator])
    return math.nan
