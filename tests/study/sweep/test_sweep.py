"""``cranegen sweep``: the sweep file, the results folder, and the promise that nothing is lost.

* the sweep file: bad files end in one line and exit code 2 naming the file,
  the field and what is allowed; a good one expands into the runs it says
  (grid product, Latin hypercube, listed runs, durations, variant-only
  parameters), each with a stable ``run_id``;
* the folder: part files dedupe by ``run_id`` when consolidated;
* the engine (a real dask ``LocalCluster``): a sweep gives the same indicators
  as a direct :func:`simulate` of each case; a worker process killed in the
  middle of a sweep costs a retry, and every run is still there exactly once;
  an interrupted sweep, started again, runs only what was missing.
"""

from __future__ import annotations

import json
import math
import os
import signal
import textwrap
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from cranegen import cli
from cranegen.errors import UserError
from cranegen.study.cycle.machine import builtin_machine
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.sweep.run import estimated_seconds, make_batches, run_sweep
from cranegen.study.sweep import plan as sweep_plan
from cranegen.study.sweep.plan import latin_hypercube
from cranegen.study.sweep.store import ResultStore
from cranegen.study.sweep.worker import run_batch, simulate_case


def load_sweep(path):
    """A sweep file of the built-in crane, as the command line reads it."""
    return sweep_plan.load_sweep(path, builtin_machine())


def sweep_file(tmp_path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def rows(out: Path) -> list[dict]:
    return pq.read_table(out / "runs.parquet").to_pylist()


# --- the sweep file -------------------------------------------------------------------

BAD_FILES = {
    "missing variants": ("[grid]\nload_mass = [1000.0]\n", ["variants is missing", "lumped, sphere, box"]),
    "unknown variant": ('variants = ["lumpd"]\n', ["variants: unknown variant 'lumpd'", "did you mean 'lumped'?"]),
    "unknown top key": ('variants = ["lumped"]\nload_mass = [1.0]\n',
                        ["unknown key 'load_mass'", "write it under [grid]", "variants, scenario, grid"]),
    "unknown name": ('variants = ["lumped"]\n[grid]\nload_mas = [1000.0]\n',
                     ["grid.load_mas: unknown name", "did you mean 'load_mass'?", "allowed:"]),
    "variant in the grid": ('variants = ["lumped"]\n[grid]\nvariant = ["sphere"]\n',
                            ["grid.variant: the variants are not varied here", "variants = ['lumped']"]),
    "not a list": ('variants = ["lumped"]\n[grid]\nload_mass = 1000.0\n',
                   ["grid.load_mass: expected a non-empty list", "load_mass = [1000.0, 2000.0]"]),
    "one window, not a list of windows": ('variants = ["lumped"]\n[grid]\nlifting = [0.0, 2.0]\n',
                                          ["grid.lifting: expected a non-empty list", "[[0.0, 2.0], [0.0, 2.5]]"]),
    "string for a number": ('variants = ["lumped"]\n[grid]\nrope_EA = ["5 N"]\n',
                            ["grid.rope_EA[0]: expected a number (SI)", "'5 N'"]),
    "parameter of no sweep variant": ('variants = ["lumped"]\n[grid]\nsphere_radius = [0.3]\n',
                                      ["parameter 'sphere_radius' belongs to sphere,",
                                       "none of the sweep's variants (lumped)"]),
    "managed parameter": ('variants = ["lumped"]\n[grid]\nd2_start = [0.4]\n',
                          ["'d2_start' is set by the scenario's own fields", "d2_cylinder1_m"]),
    "sampled law": ('variants = ["lumped"]\n[sample]\nn = 3\nlaw = ["cycloidal", "harmonic"]\n',
                    ["sample.law: a law cannot be sampled", "list its values in [grid]"]),
    "sample without n": ('variants = ["lumped"]\n[sample]\nload_mass = [1000.0, 2000.0]\n',
                         ["sample.n: expected the number of points"]),
    "empty range": ('variants = ["lumped"]\n[sample]\nn = 2\nload_mass = [2000.0, 1000.0]\n',
                    ["sample.load_mass: expected a range [low, high] with low < high"]),
    "name in two blocks": ('variants = ["lumped"]\n[grid]\nload_mass = [1000.0]\n[[runs]]\nload_mass = 2000.0\n',
                           ["'load_mass' is already varied in [grid]"]),
    "windows and durations": ('variants = ["lumped"]\n[grid]\nlifting = [[0.0, 1.9]]\nlowering_duration = [4.0]\n',
                              ["lifting (a window) and lowering_duration (a duration) are both varied"]),
    "runs of unequal length": ('variants = ["lumped"]\n[runs]\nload_mass = [1000.0, 2000.0]\nrope_EA = [5.0]\n',
                               ["[runs]: the lists must have one length", "load_mass: 2, rope_EA: 1"]),
    "run of another variant": ('variants = ["lumped"]\n[[runs]]\nvariant = "box"\n',
                               ["runs[0].variant: expected one of the sweep's variants (lumped)"]),
    "missing base scenario": ('variants = ["lumped"]\nscenario = "nowhere.toml"\n',
                              ["scenario = 'nowhere.toml'", "does not exist"]),
    "not TOML": ('variants = ["lumped"\n', ["is not valid TOML"]),
    "every run rejected": ('variants = ["lumped"]\n[grid]\nload_mass = [-1.0]\n',
                           ["every run of the sweep is rejected", "load.mass_kg (kg): must be > 0"]),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_sweep_file_is_one_line_and_exit_code_2(case, tmp_path, capsys):
    text, fragments = BAD_FILES[case]
    path = sweep_file(tmp_path, text)
    code = cli.main(["sweep", str(path), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert str(path) in err or "sweep is rejected" in err, err
    for fragment in fragments:
        assert fragment in err, f"{fragment!r} not in {err!r}"
    assert not (tmp_path / "out").exists()


def test_options_are_checked(tmp_path, capsys):
    path = sweep_file(tmp_path, 'variants = ["lumped"]\n')
    assert cli.main(["sweep", str(path)]) == 2
    assert "-o/--out" in capsys.readouterr().err
    assert cli.main(["sweep", str(path), "-o", str(tmp_path), "--workers", "2", "--scheduler", "tcp://x:1"]) == 2
    assert "not allowed with argument" in capsys.readouterr().err
    assert cli.main(["sweep", str(path), "-o", str(tmp_path), "--workers", "0"]) == 2
    assert "at least 1" in capsys.readouterr().err


def test_grid_expands_into_the_product_with_the_variants(tmp_path):
    plan = load_sweep(sweep_file(tmp_path, """
        variants = ["lumped", "sphere"]
        [grid]
        load_mass = [1000.0, 2000.0]
        law = ["cycloidal", "harmonic"]
        d2_cylinder1_m = [[0.38, 0.68], [0.40, 0.60]]
    """))
    assert len(plan.runs) == 2 * 2 * 2 * 2 and plan.expanded == 16
    assert len({r.run_id for r in plan.runs}) == 16
    run = next(r for r in plan.runs if r.variant == "sphere" and r.values["law"] == "harmonic")
    assert run.scenario_data["cycle"]["law"] == "harmonic" and run.step == default_scenario(builtin_machine()).step("sphere")
    # the same specification read again has the same ids; a changed value, another id
    again = load_sweep(sweep_file(tmp_path, """
        variants = ["sphere", "lumped"]
        [grid]
        law = ["harmonic", "cycloidal"]
        load_mass = [2000.0, 1000.0]
        d2_cylinder1_m = [[0.40, 0.60], [0.38, 0.68]]
    """, "again.toml"))
    assert {r.run_id for r in again.runs} == {r.run_id for r in plan.runs}


def test_variant_only_parameter_applies_to_its_variants_only(tmp_path):
    plan = load_sweep(sweep_file(tmp_path, """
        variants = ["lumped", "sphere"]
        [grid]
        sphere_radius = [0.3, 0.4, 0.5]
    """))
    lumped = [r for r in plan.runs if r.variant == "lumped"]
    sphere = [r for r in plan.runs if r.variant == "sphere"]
    assert len(lumped) == 1 and lumped[0].values == {}  # three identical lumped runs are one
    assert sorted(r.values["sphere_radius"] for r in sphere) == [0.3, 0.4, 0.5]
    assert plan.expanded == 6 and any("sphere_radius is a parameter of sphere" in n for n in plan.notes)


def test_durations_shift_the_later_phases(tmp_path):
    plan = load_sweep(sweep_file(tmp_path, """
        variants = ["lumped"]
        [[runs]]
        telescoping_duration = 3.0
    """))
    base = default_scenario(builtin_machine()).data["cycle"]
    cycle = plan.runs[0].scenario_data["cycle"]
    assert cycle["lifting"] == base["lifting"]
    assert cycle["telescoping"] == [base["telescoping"][0], round(base["telescoping"][0] + 3.0, 9)]
    shift = cycle["telescoping"][1] - base["telescoping"][1]
    for name in builtin_machine().phase_names[2:]:
        assert cycle[name] == pytest.approx([base[name][0] + shift, base[name][1] + shift], abs=1e-9)


def test_latin_hypercube_puts_one_point_in_every_stratum():
    pts = latin_hypercube({"a": (0.0, 10.0), "b": (1e6, 2e6)}, 8, seed=3)
    assert pts == latin_hypercube({"b": (1e6, 2e6), "a": (0.0, 10.0)}, 8, seed=3)  # file order does not matter
    for name, (lo, hi) in {"a": (0.0, 10.0), "b": (1e6, 2e6)}.items():
        strata = sorted(int((p[name] - lo) / (hi - lo) * 8) for p in pts)
        assert strata == list(range(8))


def test_blocks_multiply_and_listed_runs_may_name_a_variant(tmp_path):
    plan = load_sweep(sweep_file(tmp_path, """
        variants = ["lumped", "sphere"]
        [grid]
        load_mass = [1000.0, 2000.0]
        [sample]
        n = 3
        seed = 7
        rope_damping = [100.0, 200.0]
        [[runs]]
        variant = "sphere"
        sphere_radius = 0.35
        [[runs]]
        law = "harmonic"
    """))
    # 2 masses x 3 samples x (1 sphere run + 2 variants) = 18
    assert len(plan.runs) == 18
    assert sum(r.variant == "sphere" for r in plan.runs) == 12


def test_bad_value_is_a_bad_input_run_and_the_others_go_on(tmp_path):
    plan = load_sweep(sweep_file(tmp_path, """
        variants = ["lumped"]
        [grid]
        load_mass = [1000.0, -5.0]
        step = [1e-3, 3e-4]
    """))
    bad = [r for r in plan.runs if r.status == "bad_input"]
    assert len(plan.runs) == 4 and len(bad) == 3
    assert any("load.mass_kg (kg): must be > 0" in r.message for r in bad)
    assert any("must divide the recording interval" in r.message for r in bad)
    assert all(str(plan.path) in r.message for r in bad)


def test_the_example_sweep_files_are_valid():
    examples = Path(__file__).resolve().parents[3] / "examples" / "sweeps"
    sweeps = [p for p in sorted(examples.glob("*.toml")) if "variants" in p.read_text()]
    assert len(sweeps) >= 3
    for path in sweeps:
        plan = load_sweep(path)
        assert plan.runs and not [r.message for r in plan.runs if r.status], path


# --- the worker and the folder ---------------------------------------------------------------

def test_a_diverged_run_is_a_row_and_the_batch_goes_on(tmp_path):
    plan = load_sweep(sweep_file(tmp_path, """
        variants = ["lumped"]
        [[runs]]
        baumgarte_alpha = 1e5      # the constraints blow up in the first steps
        [[runs]]
        outrigger_kz = 1.0         # no static equilibrium: the statics raise NumericalFailure
        wheel_kz = 1.0
        [[runs]]
        load_mass = 1000.0
    """))
    state, message, _run = simulate_case("lumped", default_scenario(builtin_machine()).with_changes(
        {"parameters": {"baumgarte_alpha": 1e5}}), None)
    assert state == "diverged" and "exceeded max_constraint_residual" in message
    result = run_batch([r.task() for r in plan.runs], None, builtin_machine())
    blown, no_statics, fine = result["rows"]
    assert not result["errors"]
    assert blown["status"] == "diverged" and blown["message"] == message
    assert no_statics["status"] == "diverged" and "static equilibrium" in no_statics["message"]
    assert no_statics.get("E_max_lifting") is None  # no indicators: the parquet column holds null
    assert fine["status"] == "ok" and fine["E_max_swinging"] > 0


def test_consolidation_keeps_each_run_once(tmp_path):
    plan = load_sweep(sweep_file(tmp_path, 'variants = ["lumped"]\n[grid]\nload_mass = [1000.0, 2000.0]\n'))
    a, b = plan.runs
    row = {"status": "ok", "message": "", "variant": "lumped"}
    with ResultStore(tmp_path / "out", plan) as store:
        store.append([{**row, "run_id": a.run_id, "load_mass": 1000.0, "E_max_lifting": 1.0}])
        store.append([{**row, "run_id": b.run_id, "load_mass": 2000.0}, {**row, "run_id": a.run_id,
                                                                        "load_mass": 1000.0, "E_max_lifting": 1.0}])
        store.consolidate()
        assert [r["run_id"] for r in rows(tmp_path / "out")] == [a.run_id, b.run_id]
        assert len(list((tmp_path / "out" / "parts").glob("*.parquet"))) == 1  # merged
        assert store.done_ids() == {a.run_id, b.run_id}
    csv = (tmp_path / "out" / "runs.csv").read_text().splitlines()
    assert len(csv) == 3 and csv[0].startswith('"run_id","status","message","variant","load_mass"')


def test_a_second_sweep_into_a_busy_folder_is_refused(tmp_path):
    plan = load_sweep(sweep_file(tmp_path, 'variants = ["lumped"]\n'))
    with ResultStore(tmp_path / "out", plan):
        with pytest.raises(UserError, match="in use by another sweep"):
            with ResultStore(tmp_path / "out", plan):
                pass


def test_batches_hold_one_variant_and_about_the_target_work(tmp_path):
    plan = load_sweep(sweep_file(tmp_path, """
        variants = ["lumped", "sphere"]
        [sample]
        n = 40
        load_mass = [500.0, 2500.0]
    """))
    batches = make_batches(plan.runs, workers=2, batch_seconds=1.5)
    assert sorted(r.run_id for b in batches for r in b.runs) == sorted(r.run_id for r in plan.runs)
    assert all(len({r.variant for r in b.runs}) == 1 for b in batches)
    assert batches[0].runs[0].variant == "sphere"  # the longest first
    lumped = [b for b in batches if b.runs[0].variant == "lumped"]
    per_batch = math.floor(1.5 / estimated_seconds(lumped[0].runs[0]))  # runs of ~1.5 s of estimated work
    assert all(len(b.runs) <= per_batch for b in lumped) and max(len(b.runs) for b in lumped) > 1


# --- the engine ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def cluster_client():
    """A two-worker local cluster shared by the engine tests (starting one costs seconds)."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        yield client


LUMPED_12 = """
    variants = ["lumped"]
    [sample]
    n = 12
    seed = 5
    load_mass = [800.0, 2200.0]
"""


def test_a_killed_worker_costs_a_retry_and_every_run_is_there_once(tmp_path, cluster_client):
    """A worker killed while it runs a batch: the batch is run again elsewhere and every run is there once."""
    import threading

    client = cluster_client
    killed, stop = [], threading.Event()  # the pid of the worker killed

    def kill_the_first_busy_worker():
        # watched from the start, not when a result comes back: batches of a warm cluster can all end before
        # the first result is collected; pids are asked at the kill, since the sweep's warm-up plugin may
        # restart the workers (new addresses)
        while not killed and not stop.is_set():
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:
                pids = client.run(os.getpid)
                if busy[0] in pids:
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    killed.append(pids[busy[0]])
            time.sleep(0.02)

    watcher = threading.Thread(target=kill_the_first_busy_worker, daemon=True)
    watcher.start()
    try:
        summary = run_sweep(sweep_file(tmp_path, LUMPED_12), tmp_path / "out", client=client, progress=False,
                            batch_seconds=0.01, machine=builtin_machine())
    finally:
        stop.set()
        watcher.join(10)
    assert killed, "no worker was seen busy during the sweep"
    assert summary["lost_batches"] == 0  # dask ran the killed batch again: nothing lost
    table = rows(tmp_path / "out")
    ids = [r["run_id"] for r in table]
    assert len(ids) == len(set(ids)) == 12 and summary["missing"] == 0 and summary["ok"] == 12
    assert {r["run_id"] for r in table} == {r.run_id for r in load_sweep(tmp_path / "sweep.toml").runs}
    deadline = time.time() + 60
    while time.time() < deadline and len(client.nthreads()) < 2:  # the nanny restarts the killed worker
        time.sleep(0.2)
    assert killed[0] not in set(client.run(os.getpid).values())


# the longest end-to-end runs of `make test` (minutes under load): `make audit` (CI runs it too)
@pytest.mark.audit
def test_an_interrupted_sweep_resumes_without_rerunning_finished_runs(tmp_path):
    spec = sweep_file(tmp_path, LUMPED_12.replace("n = 12", "n = 6"))
    out = tmp_path / "out"

    def stop_after_two(summary):
        if summary["recorded_now"] >= 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, workers=1, progress=False, batch_seconds=0.01, keep_timeseries=True,
                  on_result=stop_after_two, machine=builtin_machine())
    first = {r["run_id"]: r for r in rows(out)}  # consolidated on the way out
    assert 2 <= len(first) < 6
    summary = run_sweep(spec, out, workers=1, progress=False, batch_seconds=0.01, keep_timeseries=True,
                        machine=builtin_machine())
    assert summary["skipped"] == len(first) and summary["executed"] == 6 - len(first)
    final = rows(out)
    assert len(final) == len({r["run_id"] for r in final}) == 6 and all(r["status"] == "ok" for r in final)
    for r in final:  # a re-run would have measured another wall time
        if r["run_id"] in first:
            assert r == first[r["run_id"]]
    for r in final:
        with np.load(out / "timeseries" / f"{r['run_id']}.npz") as ts:
            assert "E_load" in list(ts["names"])
    manifest = json.loads((out / "sweep.json").read_text())
    assert set(manifest["models"]) == {"lumped"}


@pytest.mark.audit  # eight whole cycles (four swept, four direct): a minute of CPU
def test_sweep_gives_the_indicators_of_a_direct_simulate(tmp_path, capsys):
    """The acceptance check of the issue: 2 variants x 2 masses through the command line."""
    from cranegen.study.cycle.simulation import simulate

    spec = sweep_file(tmp_path, """
        variants = ["lumped", "sphere"]
        [grid]
        load_mass = [1000.0, 2000.0]
    """)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "-o", str(out), "--workers", "2", "-q"]) == 0, capsys.readouterr().err
    table = rows(out)
    assert len(table) == 4 and all(r["status"] == "ok" for r in table)
    for r in table:
        run = simulate(r["variant"], default_scenario(builtin_machine()).with_changes({"load": {"mass_kg": r["load_mass"]}}))
        for ph in run.indicators():
            for k in ("E_max", "E_mean", "E_dev"):
                got = r[f"{k}_{ph['name']}"]
                assert abs(got - ph[k]) <= 1e-12 * abs(ph[k]), (r["variant"], r["load_mass"], k, ph["name"])
        audit = run.audit()
        assert r["max_constraint_residual"] == pytest.approx(audit["max_constraint_residual"], rel=1e-12)
        assert r["energy_balance_relative"] == pytest.approx(audit["energy_balance_relative"], rel=1e-12)
    # a second run into the folder computes nothing
    assert cli.main(["sweep", str(spec), "-o", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["skipped"] == 4 and summary["executed"] == 0
