"""``cranegen sweep`` under the faults of a large study (issue 24), each finding with its test.

Bad scheduler addresses and oversized grids fail at once with exit code 2 and
create nothing; SIGTERM ends a sweep as Ctrl-C does (consolidated tables, the
resume command) and the resume reruns nothing that was recorded; progress
comes on a timer and a scheduler without workers is reported; a run has a
time limit; rows say where and when they ran; a diverged run has no
indicators from the phase it diverged in on; a batched worker gives the rows
of single runs.
"""

from __future__ import annotations

import datetime
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from cranegen import cli
from cranegen.engine.integrate import RunStatus
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.cycle.simulation import simulate
from cranegen.study.sweep import cluster as sweep_cluster
from cranegen.study.sweep.run import Progress, make_batches, run_sweep, scheduler_address
from cranegen.study.sweep.plan import load_sweep
from cranegen.study.sweep.worker import run_batch
from cranegen.study.cycle.machine import builtin_machine

LUMPED = """
    variants = ["lumped"]
    [sample]
    n = {n}
    seed = 3
    load_mass = [800.0, 2200.0]
"""


def sweep_file(tmp_path, text: str) -> Path:
    path = tmp_path / "sweep.toml"
    path.write_text(textwrap.dedent(text))
    return path


def rows(out: Path) -> list[dict]:
    return pq.read_table(out / "runs.parquet").to_pylist()


# --- addresses and sizes: exit 2, nothing created --------------------------------------

BAD_ADDRESSES = {
    "nonsense": "expected a host and a port",
    "http://127.0.0.1:8786": "protocol 'http' is not a dask scheduler's",
    "127.0.0.1:notaport": "port 'notaport' is not a number in 1-65535",
    "": "empty address",
    "   ": "empty address",
    "tcp://127.0.0.1:0": "port '0' is not a number",
    "tcp://127.0.0.1:70000": "port '70000' is not a number",
    "tcp://:8786": "expected a host and a port",
    "tcp://127.0.0.1:8786/path": "expected a host and a port",
    "tcp://[::1:8786": "unbalanced brackets",
}


@pytest.mark.parametrize("address", sorted(BAD_ADDRESSES))
def test_a_bad_scheduler_address_is_exit_2_and_creates_nothing(address, tmp_path, capsys):
    spec = sweep_file(tmp_path, LUMPED.format(n=2))
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "-o", str(out), "--scheduler", address]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and BAD_ADDRESSES[address] in err[0] and "tcp://HOST:PORT" in err[0], err
    assert not out.exists()
    assert cli.main(["robustness", "-o", str(out), "--scheduler", address]) == 2
    assert not out.exists()


def test_good_addresses_are_normalised():
    assert scheduler_address("127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    assert scheduler_address("tls://node-3.cluster:9000") == "tls://node-3.cluster:9000"
    assert scheduler_address("tcp://[::1]:8786") == "tcp://[::1]:8786"


def test_an_unreachable_scheduler_is_exit_2_and_creates_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sweep_cluster, "CONNECT_TIMEOUT", "1s")  # the client is made in sweep.cluster
    spec = sweep_file(tmp_path, LUMPED.format(n=2))
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "-o", str(out), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert "cannot connect" in err and "dask worker" in err
    assert not out.exists()


def test_a_huge_grid_fails_on_its_size_before_it_is_built(tmp_path, capsys):
    values = ", ".join(str(1000.0 + i) for i in range(100))
    laws = '"cycloidal", "harmonic", "polynomial5"'
    spec = sweep_file(tmp_path, f"""
        variants = ["lumped"]
        [grid]
        load_mass = [{values}]
        rope_EA = [{values}]
        outrigger_kz = [{values}]
        law = [{laws}]
        step = [1e-3, 5e-4, 2.5e-4, 2e-4]
    """)  # 1.2e7 runs
    t0 = time.perf_counter()
    assert cli.main(["sweep", str(spec), "-o", str(tmp_path / "out")]) == 2
    assert time.perf_counter() - t0 < 5.0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "expands to 12000000 runs" in err[0] and "at most 1000000" in err[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", ["0", "-1", "nan", "soon"])
def test_a_bad_run_timeout_is_exit_2(value, tmp_path, capsys):
    spec = sweep_file(tmp_path, LUMPED.format(n=2))
    assert cli.main(["sweep", str(spec), "-o", str(tmp_path / "out"), "--run-timeout", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "argument --run-timeout:" in err[0] and ("> 0 (s)" in err[0] or "a number in s" in err[0])
    assert not (tmp_path / "out").exists()


# --- progress on a timer, and a warning while no worker is connected -----------------------

def test_progress_lines_come_on_a_timer_not_on_results():
    lines = []
    bar = Progress(10, True, lines.append, every=0.05)
    bar.tick()
    assert lines == []  # not yet due
    time.sleep(0.06)
    bar.tick()
    assert len(lines) == 1 and lines[0].startswith("sweep: 0/10 runs, 0 failed")


@pytest.mark.slow
def test_a_scheduler_without_workers_is_reported_until_one_connects(tmp_path):
    from distributed import Client, LocalCluster

    lines: list[str] = []
    result = {}
    with LocalCluster(n_workers=0, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        spec = sweep_file(tmp_path, LUMPED.format(n=2))

        def sweep():
            result["summary"] = run_sweep(spec, tmp_path / "out", client=client, log=lines.append,
                                          no_worker_seconds=0.5, progress_seconds=0.5, machine=builtin_machine())

        thread = threading.Thread(target=sweep)
        thread.start()
        deadline = time.time() + 60
        while time.time() < deadline and not any("no dask worker connected" in x for x in lines):
            time.sleep(0.1)
        assert any("no dask worker connected" in x and "dask worker tcp://" in x for x in lines), lines
        assert any(x.startswith("sweep: 0/2 runs") for x in lines), lines  # the timer's line, before any result
        cluster.scale(1)
        thread.join(120)
    assert result["summary"]["ok"] == 2


# --- SIGTERM: consolidated, told how to resume, and the resume reruns nothing ------------------

@pytest.mark.slow
# the longest end-to-end runs of `make test` (minutes under load): `make audit` (CI runs it too)
@pytest.mark.audit
def test_sigterm_consolidates_and_the_resume_reruns_nothing_recorded(tmp_path):
    n = 96  # enough that batched lumped runs (four at once, ~0.25 s) are still going when the first part lands
    spec = sweep_file(tmp_path, LUMPED.format(n=n))
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "cranegen", "sweep", str(spec), "-o", str(out), "--workers", "1"],
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not list((out / "parts").glob("part-*.parquet")):
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGTERM)  # the client only, as `kill PID` does
        err = proc.communicate(timeout=120)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert "terminated (SIGTERM)" in err and f"resume with: cranegen sweep {spec} -o {out} --workers 1" in err
    first = {r["run_id"]: r for r in rows(out)}  # the consolidated table
    assert 1 <= len(first) < n
    assert (out / "runs.csv").read_text().count("\n") == len(first) + 1
    summary = run_sweep(spec, out, workers=1, progress=False, machine=builtin_machine())
    assert summary["skipped"] == len(first) and summary["executed"] == n - len(first)
    final = rows(out)
    assert len(final) == n and all(r["status"] == "ok" for r in final)
    for r in final:  # a recorded run was not run again: same row, same start time
        if r["run_id"] in first:
            assert r == first[r["run_id"]]


# --- the rows: time limit, place and time, divergence, batching --------------------------------

def _tasks(tmp_path, n):
    plan = load_sweep(sweep_file(tmp_path, LUMPED.format(n=n)), builtin_machine())
    return plan, [r.task() for r in plan.runs]


def test_rows_say_where_and_when_they_ran(tmp_path):
    _, tasks = _tasks(tmp_path, 1)
    before = datetime.datetime.now(datetime.timezone.utc)
    row = run_batch(tasks, None, builtin_machine())["rows"][0]
    after = datetime.datetime.now(datetime.timezone.utc)
    assert row["host"] == os.uname().nodename and row["worker"] == f"pid:{os.getpid()}"
    assert before <= row["started_at"] <= row["ended_at"] <= after


def test_a_run_over_its_time_limit_is_a_timeout_row_and_runs_again(tmp_path):
    plan, tasks = _tasks(tmp_path, 2)
    for batched in (tasks, tasks[:1]):  # stepped together, and alone
        result = run_batch(batched, None, builtin_machine(), timeout=1e-9)
        assert [r["status"] for r in result["rows"]] == ["timeout"] * len(batched)
        assert all("per-run time limit at t = 0.250 s" in r["message"] for r in result["rows"])
    from cranegen.study.sweep.store import ResultStore

    with ResultStore(tmp_path / "out", plan) as store:
        store.append(run_batch(tasks, None, builtin_machine(), timeout=1e-9)["rows"])
        assert store.done_ids() == set()  # a timeout is not a result: a resume runs it again
        store.append(run_batch(tasks, None, builtin_machine())["rows"])
        table = store.consolidate().to_pylist()
    assert [r["status"] for r in table] == ["ok", "ok"]


def test_batched_rows_equal_single_rows(tmp_path):
    _, tasks = _tasks(tmp_path, 5)
    together = run_batch(tasks, None, builtin_machine())["rows"]
    alone = [run_batch([t], None, builtin_machine())["rows"][0] for t in tasks]
    skip = {"wall_time_s", "started_at", "ended_at"}
    for a, b in zip(together, alone):
        assert {k: v for k, v in a.items() if k not in skip} == {k: v for k, v in b.items() if k not in skip}


def test_batches_fill_the_lanes(tmp_path):
    plan, _ = _tasks(tmp_path, 16)
    batches = make_batches(plan.runs, workers=1, batch_seconds=100.0, lanes=4)
    assert [len(b.runs) for b in batches] == [4, 4, 4, 4]  # four per worker, each a full group of lanes


def test_a_diverged_run_has_no_indicators_from_the_phase_it_diverged_in():
    sc = default_scenario(builtin_machine())
    lifting_end = dict((n, b) for n, _, b in sc.windows)["lifting"]
    run = simulate("lumped", sc, t_end=lifting_end)
    assert [ph["name"] for ph in run.indicators()] == ["lifting"]
    run.status = RunStatus.DIVERGED  # as if its last row, at the end of lifting, were the offending one
    assert run.indicators() == []
