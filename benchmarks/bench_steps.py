"""RK4 steps per second per core for the box model: cranegen single, cranegen batched, ``mujoco.rollout``.

The three are measured side by side in alternating rounds, and each
figure is the median over the rounds (the machine may be shared: a round
slowed by another process then shifts one sample, not the result):

* **single** — the compiled RK4 block of ``box.c`` advancing one run from its
  static equilibrium (``h`` = the box's default step, 1e-4 s), one process:
  steps/s on one core;
* **batched** — the block of ``box_batch.c`` advancing
  ``BATCH_LANES`` runs (different load masses) at once, one process:
  run-steps/s (lanes × steps / time) on one core;
* **rollout** — MuJoCo's multi-threaded ``mujoco.rollout`` on the peer's MJCF of
  the same crane (``benchmarks/mujoco_peer.py``, RK4 at the same ``h``), one
  trajectory per thread and one thread per core, with the drive references
  frozen at their t = 0 values (rollout has no hook to move them; this
  spares MuJoCo work, so the ratio is, if anything, in its favour):
  run-steps/s over all threads, divided by the threads for per core.

``batched_vs_single`` and ``batched_vs_rollout_per_core`` are the ratios of
the per-core rates.  Used by ``benchmarks/bench_sweep.py`` (``make bench-sweep``).
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

MASSES = (800.0, 1200.0, 1600.0, 2000.0, 2400.0, 2800.0, 3200.0, 3600.0)


def _box():
    from cranegen.engine.statics import solve_statics
    from cranegen.generated import box

    h = box.DEFAULT_STEP
    ps = [box.parameters(load_mass=m) for m in MASSES]
    n = len(box.COORDINATES)
    x0s = [np.concatenate([solve_statics(box, p).q, np.zeros(n), [0.0, 0.0]]) for p in ps]
    return box, h, ps, x0s


def cranegen_single(steps: int) -> float:
    """Steps/s of the single block, one run (one core)."""
    box, h, ps, x0s = _box()
    x = x0s[0].copy()
    box.rk4_block(x.copy(), 0.0, 0, h, 1, 1, ps[0])  # loaded outside the timing
    t0 = time.perf_counter()
    got, _, _ = box.rk4_block(x, 0.0, 0, h, steps, 1, ps[0])
    assert got == 1
    return steps / (time.perf_counter() - t0)


def cranegen_batched(steps: int) -> float:
    """Run-steps/s of the batched block, ``BATCH_LANES`` runs at once (one core)."""
    box, h, ps, x0s = _box()
    backend = box.compiled.load()
    lanes = backend.batch_lanes
    x = np.ascontiguousarray(np.stack(x0s[:lanes], axis=1))
    P = np.ascontiguousarray(np.stack(ps[:lanes], axis=1))
    X = np.empty((1, x.shape[0], lanes))
    Y = np.empty((1, len(box.OUTPUTS), lanes))
    got = np.empty(lanes, dtype=np.int64)
    backend.rk4_batch(x.copy(), 0.0, 0, h, 1, 1, P, np.inf, X, Y, got)  # compiled and loaded outside the timing
    t0 = time.perf_counter()
    backend.rk4_batch(x, 0.0, 0, h, steps, 1, P, np.inf, X, Y, got)
    wall = time.perf_counter() - t0
    assert np.all(got == 1) and np.all(np.isfinite(X))
    return lanes * steps / wall


class Rollout:
    """``mujoco.rollout`` of the peer's box model: one trajectory per thread."""

    def __init__(self, threads: int):
        import mujoco
        from mujoco import rollout

        from benchmarks import mujoco_peer

        self.mujoco, self.rollout, self.threads = mujoco, rollout, threads
        box, h, _, _ = _box()
        desc, self.model, data = mujoco_peer.load_model("box", h)
        mujoco_peer.set_drive_targets(self.model, desc, 0.5 * h)
        mujoco.mj_resetDataKeyframe(self.model, data, 0)
        mujoco.mj_forward(self.model, data)
        self.datas = [mujoco.MjData(self.model) for _ in range(threads)]
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, data, state, spec)
        self.initial = np.tile(state, (threads, 1))

    def rate(self, steps: int) -> float:
        """Run-steps/s over all threads."""
        self.rollout.rollout(self.model, self.datas, self.initial, nstep=10)  # pool and buffers warm
        t0 = time.perf_counter()
        state, _ = self.rollout.rollout(self.model, self.datas, self.initial, nstep=steps)
        wall = time.perf_counter() - t0
        assert np.all(np.isfinite(state))
        return self.threads * steps / wall


def measure(rounds: int = 5, steps: int = 20000) -> dict:
    """Alternating rounds of the three; medians of the per-core rates and their ratios."""
    cores = len(os.sched_getaffinity(0))
    roll = Rollout(cores)
    samples = {"single": [], "batched": [], "rollout": []}
    for _ in range(rounds):
        samples["single"].append(cranegen_single(steps))
        samples["batched"].append(cranegen_batched(steps // 2))
        samples["rollout"].append(roll.rate(steps // 4) / cores)
    med = {k: statistics.median(v) for k, v in samples.items()}
    import mujoco

    return {
        "model": "box", "step_s": _box()[1], "rounds": rounds, "cores": cores, "rollout_threads": cores,
        "lanes": int(_box()[0].BATCH_LANES), "mujoco_version": mujoco.__version__,
        "steps_per_s_per_core": med, "samples_steps_per_s_per_core": samples,
        "batched_vs_single": med["batched"] / med["single"],
        "batched_vs_rollout_per_core": med["batched"] / med["rollout"],
        "load_average": os.getloadavg(),
    }


if __name__ == "__main__":
    import json
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    print(json.dumps(measure(), indent=2))
