"""A load chart's bisections on the sweep engine: each round one batch of runs, one per unfinished grid point.

Every grid point's search (:func:`~cranegen.study.stability.chart.point_search`,
a generator) asks for one mass at a time.  A round collects the next mass of
every unfinished point, evaluates them together on the sweep engine's dask
cluster (:func:`cranegen.study.sweep.run.dask_client`: a local cluster of
``workers`` processes, or ``--scheduler``; the workers load the generated
code once, :class:`~cranegen.study.sweep.worker.WarmUp`), in batches of about
:data:`BATCHES_PER_WORKER` per worker, and sends each point its margin.  Each
evaluation is appended to ``evaluations.jsonl`` as its batch arrives and each
finished point to ``points.jsonl``: an interrupted chart, run again into the
same folder, replays what it has (no run repeated) and goes on.
"""

from __future__ import annotations

import functools
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

from .chart import Point, static_margin

#: batches per worker and round, so that the round's last batches finish together
BATCHES_PER_WORKER = 3


@functools.lru_cache(maxsize=4)
def _module(package: str | None, variant: str):
    from ..cycle.machine import Machine

    return Machine.load(package).module(variant)


def evaluate(module, base_p, point: Point, mass: float, motion) -> tuple[float, float]:
    """``(μ, r)`` of ``mass`` at ``point``: static (``motion`` None) or the smallest through ``motion``."""
    if motion is None:
        return static_margin(module, base_p, point, mass)[:2]
    from .motion import dynamic_margin

    return dynamic_margin(module, base_p, point, mass, motion)


def evaluate_batch(package: str | None, variant: str, base_p: list, motion, tasks: list) -> list:
    """What a dask task runs: ``[(μ, r), ...]`` of ``tasks = [(slew_deg, telescope_m, mass), ...]``."""
    module = _module(package, variant)
    p = np.asarray(base_p, dtype=float)
    return [evaluate(module, p, Point(a, z), m, motion) for a, z, m in tasks]


def mode_of(motion) -> str:
    """``"static"`` or ``"dynamic:<phase>"``: what a row of ``points.jsonl`` and ``evaluations.jsonl`` was."""
    return "static" if motion is None else f"dynamic:{motion.phase}"


def fingerprint(module, base_p, motion) -> str:
    """A short hash of what a margin depends on besides the point and the mass (model, parameters, motion)."""
    text = json.dumps([module.MODEL_NAME, module.VARIANT, [float(v) for v in base_p],
                       None if motion is None else vars(motion)], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _read_jsonl(path: Path) -> list[dict]:
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:  # a line cut by a kill: its evaluation is made again
            continue
    return rows


def _append(path: Path, rows: list[dict]) -> None:
    with path.open("a") as fh:
        fh.write("".join(json.dumps(r) + "\n" for r in rows))
        fh.flush()


def run_rounds(searches: dict, evaluated: Path, tag: dict, evaluate_many, log=None) -> dict:
    """Drive every search of ``searches = {Point: generator}`` to its end, one round at a time.

    ``evaluate_many(tasks) -> [(μ, r), ...]`` evaluates a round's
    ``[(slew_deg, telescope_m, mass), ...]``; ``evaluated`` (``evaluations.jsonl``)
    holds earlier evaluations with the same ``tag`` (mode and fingerprint),
    which are replayed instead of run.  Returns ``{Point: result}``.
    """
    cache = {(r["slew_deg"], r["telescope_m"], r["mass_kg"]): (r["margin"], r["radius_m"])
             for r in _read_jsonl(evaluated) if all(r.get(k) == v for k, v in tag.items())}
    asked = {pt: next(gen) for pt, gen in searches.items()}
    done, rounds, runs, t0 = {}, 0, 0, time.perf_counter()
    while asked:
        todo = sorted({(pt.slew_deg, pt.telescope_m, m) for pt, m in asked.items()} - set(cache))
        if todo:
            rounds += 1
            fresh = evaluate_many(todo)
            runs += len(todo)
            rows = []
            for (a, z, m), (mu, r) in zip(todo, fresh):
                cache[(a, z, m)] = (float(mu), float(r))
                rows.append(tag | {"slew_deg": a, "telescope_m": z, "mass_kg": m, "margin": float(mu),
                                   "radius_m": float(r)})
            _append(evaluated, rows)
            if log:
                log(f"loadchart: round {rounds}: {len(todo)} runs, {len(done)}/{len(searches)} points done, "
                    f"{time.perf_counter() - t0:.0f} s")
        for pt in list(asked):
            gen = searches[pt]
            try:
                asked[pt] = gen.send(cache[(pt.slew_deg, pt.telescope_m, asked[pt])])
            except StopIteration as stop:
                done[pt] = stop.value
                del asked[pt]
    return {"results": done, "rounds": rounds, "runs": runs}


def dask_evaluator(client, package: str | None, variant: str, base_p, motion):
    """``evaluate_many`` on a dask client: a round's tasks in ``BATCHES_PER_WORKER`` batches per worker."""
    workers = max(1, sum(client.nthreads().values()))
    p = [float(v) for v in base_p]

    def evaluate_many(tasks):
        n = min(len(tasks), BATCHES_PER_WORKER * workers)
        chunks = [tasks[k::n] for k in range(n)]  # interleaved: the points' costs mix
        futures = [client.submit(evaluate_batch, package, variant, p, motion, c, pure=False) for c in chunks]
        results = [f.result() for f in futures]
        out = {}
        for c, res in zip(chunks, results):
            out.update(zip(c, res))
        return [out[t] for t in tasks]

    return evaluate_many


def local_evaluator(module, base_p, motion):
    """``evaluate_many`` in this process (``--workers 1``)."""
    return lambda tasks: [evaluate(module, base_p, Point(a, z), m, motion) for a, z, m in tasks]


def say(text: str) -> None:
    print(text, file=sys.stderr)
