"""``make bench``: speed of cranegen, side by side with MuJoCo, in one run.

Measures, on this machine and in this process tree:

* µs per RK4 step for each variant (median of repeats of a block of steps
  from the static equilibrium, at the variant's default step);
* wall time per simulated second;
* the box's RK4 step on the crane with flexible booms
  (``examples/models/paper-crane-flexible.toml``: booms in 4 parts as shipped,
  and in 8 parts) beside the rigid crane's, each with RK4's stability limit
  at its equilibrium (at the paper's 1e-4 s where it is stable, else at the
  largest stable step that divides the recording interval);
* MuJoCo's RK4 step on the same box model (built from ``cranegen describe
  --json``), its mass matrix checked against cranegen's;
* driven runs against the law: ``cranegen simulate box`` (the built-in drive
  law) beside ``cranegen simulate box --drives FILE`` with FILE the law's own
  motions (``parameter_profiles``: the same run, whose indicators are checked
  to agree) and with the committed spline design
  ``docs/antisway/drives_optimized.json`` (all four drives on B-splines), in
  alternating rounds: medians of the command's wall time and of the run's own
  (``wall_time_s`` of summary.json), and the median ratio of each round's
  neighbours (issue 23: at most 1.5); ``--driven`` measures only these:
  ``bench/driven.json``;
* the FMU's step beside the engine's (issue 32): the box FMU (``cranegen fmu``, portable and
  ``--native``) stepped through its FMI functions by ``benchmarks/fmu_harness.c`` back to back
  (``free``: µs per 1 ms ``fmi2DoStep``, divided by its internal RK4 steps) and the engine's compiled
  block (``step_us``), in alternating rounds: medians and the median of each round's ratio
  FMU/engine; then one run of each FMU on the wall clock (real-time factor, median and worst step
  latency); ``--fmu`` measures only these: ``bench/fmu.json``;
* the wall time of ``cranegen build`` (clean, into a temporary folder), of the
  first compile (empty cache) and of ``cranegen report``;

Speed only: the wall time of CI on a fresh clone is ``make ci-time``
(``benchmarks/ci_time.py``), a target of its own.

Writes ``bench/results.json`` and prints a table.  Ratios are of medians
measured in this same run.  ``--box-steps`` measures only the three box steps
(rigid, booms in 4 and in 8 parts) side by side: ``bench/box_steps.json``;
``--parts=4`` (or ``=8``, ``=4,8``) chooses the flexible models.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cranegen.engine.variant import load_variant  # noqa: E402
from cranegen.study.cycle.machine import builtin_machine  # noqa: E402
from cranegen.study.cycle.scenario import default_scenario  # noqa: E402
from cranegen.engine.statics import solve_statics  # noqa: E402


def step_us(variant: str, steps_per_repeat: int = 5000, repeats: int = 7) -> dict:
    """Median µs per RK4 step of the compiled block, from the static equilibrium."""
    return module_step_us(load_variant(variant), None, steps_per_repeat, repeats)


def module_step_us(m, h: float | None = None, steps_per_repeat: int = 5000, repeats: int = 7,
                   p: np.ndarray | None = None) -> dict:
    """Median µs per RK4 step of generated module ``m`` at step ``h`` (default: its own), from its equilibrium
    under parameters ``p`` (default: the built-in crane's default scenario)."""
    sc = default_scenario(builtin_machine())
    p = m.parameters(**sc.parameter_overrides()) if p is None else p
    st = solve_statics(m, p)
    n = len(m.COORDINATES)
    h = m.DEFAULT_STEP if h is None else h
    substeps = round(sc.record_interval / h)
    n_out = max(1, steps_per_repeat // substeps)
    samples = []
    for _ in range(repeats):
        x = np.concatenate([st.q, np.zeros(n), [0.0, 0.0]])
        t0 = time.perf_counter()
        got, _X, _Y = m.rk4_block(x, 0.0, 0, h, substeps, n_out, p)
        samples.append((time.perf_counter() - t0) / (got * substeps) * 1e6)
    med = statistics.median(samples)
    return {"step_s": h, "median_us": med, "min_us": min(samples), "samples_us": samples,
            "wall_per_simulated_s": med * 1e-6 / h}


FLEXIBLE = ROOT / "examples" / "models" / "paper-crane-flexible.toml"


def flexible_box_steps(parts: tuple[int, ...] = (4, 8)) -> dict:
    """µs per RK4 step of the box on the crane with flexible booms: as shipped (4 parts) and in 8 parts.

    Each model steps at the paper's 1e-4 s if RK4 is stable there at its
    static equilibrium (:mod:`benchmarks.rk4_stability`: every eigenvalue λ
    of the linearised motion with |R(hλ)| ≤ 1); otherwise at the largest step
    within the limit that divides the 1 ms recording interval, and the record
    says so (``paper_step_stable``).  The cost of one step does not depend on
    its length.  A model not yet in the cache is built first (``load_s``: the
    8-part build takes about 4 min on the shared 2-core machine and its box's first compile 1 min,
    docs/flexible-booms.md; at 8 parts 1e-4 s is unstable, so it steps at 1e-3/11 s).  ``parts``
    chooses the models (4, 8 or both).
    """
    import cranegen

    from benchmarks.rk4_stability import analyse, largest_dividing_step

    sc = default_scenario(builtin_machine())
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        text = FLEXIBLE.read_text()
        assert text.count("\nsegments = 4\n") == 2
        path8 = Path(tmp) / "paper-crane-flexible-8.toml"
        path8.write_text(text.replace("\nsegments = 4\n", "\nsegments = 8\n"))
        for n_parts, path in ((4, FLEXIBLE), (8, path8)):
            if n_parts not in parts:
                continue
            label = f"booms in {n_parts} parts"
            t0 = time.perf_counter()
            m = cranegen.load(path).box
            m.compiled.load()
            load_s = time.perf_counter() - t0
            # the model's own defaults: its default scenario's parameters (the generated defaults are those bit
            # for bit), not the built-in crane's, whose drives' parameters it need not share
            p = m.parameters()
            stab = analyse(m, p, solve_statics(m, p).q)
            paper_stable = stab["h_max_s"] >= PAPER_STEP
            h = PAPER_STEP if paper_stable else largest_dividing_step(stab["h_max_s"], sc.record_interval)
            out[label] = module_step_us(m, h, p=p) | stab | {"paper_step_stable": paper_stable, "load_s": load_s,
                                                        "coordinates": len(m.COORDINATES)}
    return out


PAPER_STEP = 1e-4  # s, the paper's step


def timed(cmd: list[str], env=None) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, cwd=ROOT)
    return time.perf_counter() - t0


def box_steps_only() -> int:
    """``--box-steps``: the rigid box step and the flexible ones (4 and 8 parts) side by side, one process, bench/box_steps.json."""
    parts = next((tuple(int(x) for x in a.split("=", 1)[1].split(",")) for a in sys.argv[1:]
                  if a.startswith("--parts=")), (4, 8))
    rigid = step_us("box")
    flexible = flexible_box_steps(parts)
    rows = [("rigid crane", len(load_variant("box").COORDINATES), rigid)] + [
        (label, s["coordinates"], s) for label, s in flexible.items()]
    for label, n, s in rows:
        note = "" if "paper_step_stable" not in s else (
            f"; RK4 stable up to {s['h_max_s']:.3g} s (fastest |lambda| {s['fastest_abs_lambda']:.3g} 1/s, damping "
            f"ratio {s['fastest_damping_ratio']:.2f}), " + ("stable at 1e-4 s" if s["paper_step_stable"] else
                                                           "UNSTABLE at 1e-4 s") + f"; loaded in {s['load_s']:.1f} s")
        print(f"box, {label:<17} {n:>3} coordinates  h={s['step_s']:.6g} s  median {s['median_us']:8.2f} us/step "
              f"(min {s['min_us']:.2f}, {len(s['samples_us'])} blocks){note}")
    out = ROOT / "bench" / "box_steps.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"machine": {"cores": os.cpu_count(), "load_average": os.getloadavg()},
                               "rigid": rigid, "flexible": flexible}, indent=2))
    print(f"wrote {out.relative_to(ROOT)}")
    return 0


DESIGN = ROOT / "docs" / "antisway" / "drives_optimized.json"


def driven_vs_law(variant: str = "box", rounds: int = 5) -> dict:
    """``simulate VARIANT`` with its law and with ``--drives`` files, alternating, ``rounds`` times.

    Returns the medians (s) of the command's wall time and of the run's (summary.json ``wall_time_s``)
    per case, the median over rounds of each round's ratio to the law run, and the largest relative
    difference of the phase indicators between the law run and the run of the law's own file.
    """
    from cranegen.study.cycle import profiles as dp
    from cranegen.study.cycle.run_inputs import run_parameters

    m = load_variant(variant)
    with tempfile.TemporaryDirectory(prefix="cranegen-driven-") as tmp:
        own = dp.write_profiles(Path(tmp) / "law.json", dp.parameter_profiles(m, run_parameters(m, default_scenario(builtin_machine()))))
        cases = {"law": [], "drives_law_file": ["--drives", str(own)], "drives_spline_design": ["--drives", str(DESIGN)]}
        samples = {k: {"command_s": [], "run_s": []} for k in cases}
        summaries = {}
        for _ in range(rounds):
            for case, extra in cases.items():
                out = Path(tmp) / case
                cmd = [sys.executable, "-m", "cranegen", "simulate", variant, *extra, "-o", str(out), "-q"]
                samples[case]["command_s"].append(timed(cmd))
                summaries[case] = json.loads((out / "summary.json").read_text())
                samples[case]["run_s"].append(summaries[case]["wall_time_s"])
    law, own_run = summaries["law"]["phases"], summaries["drives_law_file"]["phases"]
    agree = max(abs(b[k] - a[k]) / abs(a[k]) for a, b in zip(law, own_run, strict=True)
                for k in ("E_max", "E_mean", "E_dev"))
    res = {"variant": variant, "rounds": rounds, "design_file": str(DESIGN.relative_to(ROOT)),
           "indicators_max_rel_diff_law_file": agree, "cases": {}}
    for case, smp in samples.items():
        res["cases"][case] = {
            "command_median_s": statistics.median(smp["command_s"]), "run_median_s": statistics.median(smp["run_s"]),
            "ratio_command": statistics.median(c / l for c, l in zip(smp["command_s"], samples["law"]["command_s"])),
            "ratio_run": statistics.median(c / l for c, l in zip(smp["run_s"], samples["law"]["run_s"])),
            **smp}
    return res


def print_driven(res: dict) -> None:
    for case, c in res["cases"].items():
        print(f"simulate {res['variant']} {case:<21} command {c['command_median_s']:6.2f} s, run "
              f"{c['run_median_s']:6.2f} s (medians of {res['rounds']}); ratio to the law run: command "
              f"{c['ratio_command']:.2f}, run {c['ratio_run']:.2f}")
    print(f"  the law's own file vs the law: indicators agree to {res['indicators_max_rel_diff_law_file']:.1e} relative")


def driven_only() -> int:
    """``--driven``: the law run and the ``--drives`` runs side by side, bench/driven.json."""
    res = driven_vs_law()
    print_driven(res)
    out = ROOT / "bench" / "driven.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"machine": {"cores": os.cpu_count(), "load_average": os.getloadavg()}, **res},
                              indent=2))
    print(f"wrote {out.relative_to(ROOT)}")
    return 0


HARNESS = ROOT / "benchmarks" / "fmu_harness.c"


def _harness(exe: Path, folder: Path, seconds: float, step: float, free: bool) -> dict:
    res = subprocess.run([str(exe), str(folder), f"{seconds:g}", f"{step:g}", *(["free"] if free else [])],
                         capture_output=True, text=True, check=True)
    return json.loads(res.stdout)


def fmu_vs_native(variant: str = "box", rounds: int = 5, seconds: float = 2.0, paced_seconds: float = 5.0) -> dict:
    """The FMU's RK4 step beside the engine's compiled block, alternating, ``rounds`` times.

    Each round: the engine's ``step_us(variant)`` (µs per RK4 step, a block of 5000 from the equilibrium,
    timed whole), then each FMU (portable, native) stepped by the harness back to back for ``seconds`` of
    the work cycle at 1 ms communication steps, timed whole too (the harness's wall time over its RK4
    steps, the FMI calls and outputs included): like for like, as a loaded machine's preemptions fall
    into both.  The median ``fmi2DoStep`` per RK4 step is kept beside it (``median_call_us``), which
    leaves the preempted calls out.  Then one paced run of each FMU for
    ``paced_seconds`` (:file:`benchmarks/fmu_harness.c` on the wall clock).  Returns the medians, the median
    over rounds of each round's ratio FMU/engine, the paced runs and the load average before and after.
    """
    import shutil
    import zipfile

    from cranegen.study.fmu import build_fmu

    m = load_variant(variant)
    step = 1e-3
    substeps = round(step / m.DEFAULT_STEP)
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="cranegen-fmu-bench-") as tmp:
        exe = Path(tmp) / "fmu_harness"
        cc = shutil.which("cc") or shutil.which("gcc")
        subprocess.run([cc, "-O2", "-o", str(exe), str(HARNESS), "-ldl"], check=True)
        folders = {}
        for kind in ("portable", "native"):
            fmu = Path(tmp) / f"{variant}-{kind}.fmu"
            build_fmu(m, fmu, portable=kind == "portable")
            folders[kind] = Path(tmp) / kind
            zipfile.ZipFile(fmu).extractall(folders[kind])
        samples = {"engine": [], **{f"fmu_{k}": [] for k in folders}}
        calls = {f"fmu_{k}": [] for k in folders}
        for _ in range(rounds):
            samples["engine"].append(step_us(variant)["median_us"])
            for kind, folder in folders.items():
                run = _harness(exe, folder, seconds, step, free=True)
                samples[f"fmu_{kind}"].append(run["wall_s"] / (run["steps"] * substeps) * 1e6)
                calls[f"fmu_{kind}"].append(run["step_median_us"] / substeps)
        paced = {kind: _harness(exe, folder, paced_seconds, step, free=False) for kind, folder in folders.items()}
    res = {"variant": variant, "rounds": rounds, "communication_step_s": step, "internal_steps": substeps,
           "load_average_before": load_before, "load_average_after": os.getloadavg(), "cases": {}, "paced": paced}
    for case, smp in samples.items():
        res["cases"][case] = {"median_us_per_rk4_step": statistics.median(smp), "samples_us": smp,
                              "ratio_to_engine": statistics.median(a / b for a, b in zip(smp, samples["engine"])),
                              **({"median_call_us": statistics.median(calls[case])} if case in calls else {})}
    return res


def print_fmu(res: dict) -> None:
    for case, c in res["cases"].items():
        call = f"; median fmi2DoStep {c['median_call_us']:.2f} us per RK4 step" if "median_call_us" in c else ""
        print(f"{res['variant']} RK4 step, {case:<13} {c['median_us_per_rk4_step']:6.2f} us/step (median of "
              f"{res['rounds']} alternating rounds); ratio to the engine's block {c['ratio_to_engine']:.2f}{call}")
    for kind, r in res["paced"].items():
        print(f"  FMU {kind:<8} on the wall clock at {r['communication_step_s'] * 1e3:g} ms: real-time factor "
              f"{r['real_time_factor']:.1f}, step median {r['step_median_us']:.0f} us, p99 {r['step_p99_us']:.0f} us, "
              f"worst {r['step_worst_us']:.0f} us, {r['deadlines_missed']} deadlines missed")
    print(f"  load average before {res['load_average_before'][0]:.2f}, after {res['load_average_after'][0]:.2f}")


def fmu_only() -> int:
    """``--fmu``: the FMU's step beside the engine's, bench/fmu.json."""
    res = fmu_vs_native()
    print_fmu(res)
    out = ROOT / "bench" / "fmu.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"machine": {"cores": os.cpu_count()}, **res}, indent=2))
    print(f"wrote {out.relative_to(ROOT)}")
    return 0


def main() -> int:
    if "--box-steps" in sys.argv[1:]:
        return box_steps_only()
    if "--driven" in sys.argv[1:]:
        return driven_only()
    if "--fmu" in sys.argv[1:]:
        return fmu_only()
    results: dict = {"machine": {"cores": os.cpu_count(), "python": sys.version.split()[0]}}
    with tempfile.TemporaryDirectory() as tmp:
        results["build_s"] = timed([sys.executable, "-m", "cranegen", "build", "--quiet", "--out", tmp])
        env = {**os.environ, "CRANEGEN_CACHE": str(Path(tmp) / "cache")}
        first = {}
        for v in ("lumped", "sphere", "box"):
            first[v] = timed([sys.executable, "-c", f"from cranegen.generated import {v} as m; m.compiled.load()"],
                             env=env)
        results["first_compile_s"] = first
    print(f"build (clean, 3 variants): {results['build_s']:.1f} s; first compile: "
          + ", ".join(f"{k} {v:.1f} s" for k, v in first.items()))

    steps = {v: step_us(v) for v in ("lumped", "sphere", "box")}
    results["step_us"] = {v: s["median_us"] for v, s in steps.items()}
    results["step_detail"] = steps
    for v, s in steps.items():
        print(f"cranegen RK4 {v:<7} h={s['step_s']:g}: {s['median_us']:.2f} us/step (median of "
              f"{len(s['samples_us'])}), {s['wall_per_simulated_s']:.3f} s wall per simulated s")

    results["flexible_box"] = flexible_box_steps()
    # the three box steps side by side, medians of this one run
    print(f"cranegen RK4 box, rigid crane ({len(load_variant('box').COORDINATES)} coordinates) "
          f"h={steps['box']['step_s']:g}: {steps['box']['median_us']:.2f} us/step")
    for label, s in results["flexible_box"].items():
        stable = ("stable at the paper's 1e-4 s" if s["paper_step_stable"] else
                  f"UNSTABLE at the paper's 1e-4 s, stepped at the largest stable dividing step")
        print(f"cranegen RK4 box, {label} ({s['coordinates']} coordinates) h={s['step_s']:.6g}: "
              f"{s['median_us']:.2f} us/step, {s['wall_per_simulated_s']:.3f} s wall per simulated s; RK4 stable "
              f"up to {s['h_max_s']:.3g} s (fastest |lambda| {s['fastest_abs_lambda']:.3g} 1/s), {stable}; "
              f"loaded in {s['load_s']:.1f} s")

    try:
        from benchmarks import mujoco_peer
    except ImportError as err:  # the optional `bench` extra is missing
        print(f"MuJoCo peer unavailable ({err}); install with `pip install -e .[bench]`")
        mujoco_peer = None
    if mujoco_peer is not None:
        # rounds of MuJoCo then cranegen, each a median of 7 repeats: the ratio of each round compares
        # neighbours in time, and the median over rounds drops a round the shared machine slowed
        rounds = []
        for _ in range(5):
            mj = mujoco_peer.mujoco_step_us("box", timestep=1e-4, n_steps=5000, repeats=7)
            cg = step_us("box")["median_us"]
            rounds.append({"mujoco_us": mj["median_us"], "cranegen_us": cg, "ratio": cg / mj["median_us"]})
        results["mujoco_rk4_step_us"] = {"box": statistics.median(r["mujoco_us"] for r in rounds)}
        results["mujoco_detail"] = mj
        results["ratio_rounds"] = rounds
        results["step_us_box_side_by_side"] = statistics.median(r["cranegen_us"] for r in rounds)
        results["ratio_box"] = statistics.median(r["ratio"] for r in rounds)
        results["mass_matrix_max_rel_error"] = {v: mujoco_peer.mass_matrix_check(v, n=20, seed=0)
                                                for v in ("lumped", "sphere", "box")}
        print(f"MuJoCo RK4 box h=1e-4: {results['mujoco_rk4_step_us']['box']:.2f} us/step, cranegen "
              f"{results['step_us_box_side_by_side']:.2f} us/step (medians of 5 alternating rounds); ratio "
              f"cranegen/MuJoCo = {results['ratio_box']:.3f} (rounds: "
              + ", ".join(f"{r['ratio']:.3f}" for r in rounds) + ")")
        print("mass matrix vs mj_fullM, max relative error: "
              + ", ".join(f"{k} {v:.1e}" for k, v in results["mass_matrix_max_rel_error"].items()))

    results["driven"] = driven_vs_law()
    print_driven(results["driven"])

    results["fmu"] = fmu_vs_native()
    print_fmu(results["fmu"])

    with tempfile.TemporaryDirectory() as tmp:
        results["report_s"] = timed([sys.executable, "-m", "cranegen", "report", "--quiet", "-o", tmp])
    print(f"cranegen report (six cases, {os.cpu_count()} cores): {results['report_s']:.1f} s")

    out = ROOT / "bench" / "results.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    print(f"wrote {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
