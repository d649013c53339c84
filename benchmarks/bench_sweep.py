"""Speed of ``cranegen sweep`` on this machine: runs/s, scaling, overhead, client memory.

Measures, in one run:

* an in-process loop over 200 lumped runs (``load_mass`` from 500 to 2500 kg),
  each run simulated and condensed into its row exactly as a worker does
  (:func:`cranegen.study.sweep.worker.run_one`): the baseline;
* the same 200 runs through :func:`cranegen.study.sweep.run.run_sweep` on a local
  dask cluster with 1 and with 2 workers: runs/s from the first submission to
  the last result (``compute``), and over the whole command (with the
  cluster's start and stop, the planning and the consolidation);
* scaling efficiency ``rate₂ / (2 · rate₁)`` and the per-run overhead of the
  1-worker sweep against the loop, ``(t_sweep − t_loop) / t_loop``;
* RK4 steps/s per core of the box model — cranegen single, cranegen batched
  and ``mujoco.rollout`` — side by side (:mod:`benchmarks.bench_steps`):
  ``batched_vs_single`` and ``batched_vs_rollout_per_core``;
* with ``--large``: the client's peak RSS over a 2,000-run lumped sweep on
  2 workers (about 10 minutes on 2 cores), with ``ru_maxrss`` of this process
  before and after.

Writes ``bench/sweep.json`` and prints a table.  On a machine shared with
other work the rates move by tens of percent from run to run; the load
average at the start and the end is recorded with them.

    .venv/bin/python benchmarks/bench_sweep.py [--runs 200] [--large] [--steps-only]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cranegen.study.cycle.machine import builtin_machine  # noqa: E402
from cranegen.study.sweep.run import run_sweep  # noqa: E402
from cranegen.study.sweep.plan import load_sweep  # noqa: E402
from cranegen.study.sweep.worker import run_one, warm  # noqa: E402


def sweep_text(n: int) -> str:
    masses = [round(500.0 + 2000.0 * i / max(1, n - 1), 6) for i in range(n)]
    return 'variants = ["lumped"]\n[grid]\nload_mass = [' + ", ".join(repr(m) for m in masses) + "]\n"


def in_process(spec: Path) -> float:
    """Wall time (s) of the plain loop over the sweep's runs in this process."""
    machine = builtin_machine()
    plan = load_sweep(spec, machine)
    warm("lumped", machine)
    t0 = time.perf_counter()
    for r in plan.runs:
        run_one(r.task(), None, machine)
    return time.perf_counter() - t0


def swept(spec: Path, workers: int) -> dict:
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        s = run_sweep(spec, Path(out) / "sweep", workers=workers, progress=False, machine=builtin_machine())
        total = time.perf_counter() - t0
    assert s["ok"] == s["runs"], s
    return {"workers": workers, "runs": s["runs"], "batches": s["batches"], "compute_s": s["compute_wall_s"],
            "total_s": total, "rate_compute": s["runs"] / s["compute_wall_s"], "rate_total": s["runs"] / total}


def max_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=200, help="lumped runs of the scaling measurement (default 200)")
    ap.add_argument("--large", action="store_true", help="also the client's peak RSS over a 2,000-run sweep")
    ap.add_argument("--steps-only", action="store_true", help="only the steps/s of single, batched and rollout")
    args = ap.parse_args()
    results: dict = {"machine": {"cores": os.cpu_count(), "python": sys.version.split()[0],
                                 "load_average_start": os.getloadavg()}}
    from benchmarks.bench_steps import measure

    steps = measure()
    results.update(steps_per_core=steps, batched_vs_single=steps["batched_vs_single"],
                   batched_vs_rollout_per_core=steps["batched_vs_rollout_per_core"])
    rate = steps["steps_per_s_per_core"]
    print(f"box RK4 steps/s per core (median of {steps['rounds']} alternating rounds): cranegen single "
          f"{rate['single']:.0f}, batched ({steps['lanes']} lanes) {rate['batched']:.0f}, mujoco.rollout "
          f"({steps['rollout_threads']} threads) {rate['rollout']:.0f}; batched/single "
          f"{steps['batched_vs_single']:.2f}, batched/rollout {steps['batched_vs_rollout_per_core']:.1f}")
    if args.steps_only:
        return _write(results)
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "sweep.toml"
        spec.write_text(sweep_text(args.runs))
        loop = in_process(spec)
        one = swept(spec, 1)
        two = swept(spec, 2)
        if args.large:
            big = Path(tmp) / "large.toml"
            big.write_text(sweep_text(2000))
            before = max_rss_mib()
            large = swept(big, 2)
            results["large"] = {**large, "client_max_rss_mib_before": before, "client_max_rss_mib": max_rss_mib()}
    n = args.runs
    results.update({
        "runs": n,
        "in_process_s": loop, "in_process_rate": n / loop,
        "one_worker": one, "two_workers": two,
        "scaling_efficiency": two["rate_compute"] / (2 * one["rate_compute"]),
        "overhead_per_run_percent": (one["compute_s"] - loop) / loop * 100.0,
        "overhead_per_run_percent_with_startup": (one["total_s"] - loop) / loop * 100.0,
        "overhead_per_run_ms": (one["compute_s"] - loop) / n * 1e3,
    })
    results["machine"]["load_average_end"] = os.getloadavg()

    print(f"{n} lumped runs (load_mass 500-2500 kg), load average {results['machine']['load_average_start'][0]:.2f}"
          f" -> {results['machine']['load_average_end'][0]:.2f}")
    print(f"  in-process loop        {loop:7.1f} s  {n / loop:6.2f} runs/s")
    for r in (one, two):
        print(f"  sweep, {r['workers']} worker{'s' if r['workers'] > 1 else ' '}       {r['compute_s']:7.1f} s  "
              f"{r['rate_compute']:6.2f} runs/s  ({r['total_s']:.1f} s, {r['rate_total']:.2f} runs/s with the "
              f"cluster's start and stop; {r['batches']} tasks)")
    print(f"  scaling efficiency rate2/(2 rate1): {results['scaling_efficiency']:.2f}")
    print(f"  overhead of the 1-worker sweep against the loop: {results['overhead_per_run_percent']:+.1f} % "
          f"({results['overhead_per_run_ms']:+.1f} ms per run; {results['overhead_per_run_percent_with_startup']:+.1f} %"
          f" with the cluster's start and stop)")
    if "large" in results:
        lg = results["large"]
        print(f"  2,000 runs on 2 workers: {lg['compute_s']:.0f} s, {lg['rate_compute']:.2f} runs/s; client peak RSS "
              f"{lg['client_max_rss_mib']:.0f} MiB (before it: {lg['client_max_rss_mib_before']:.0f} MiB)")
    return _write(results)


def _write(results: dict) -> int:
    results["machine"]["load_average_end"] = os.getloadavg()
    out = ROOT / "bench" / "sweep.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
