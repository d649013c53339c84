"""``cranegen sweep --cluster slurm``: its options are checked like every other; against a Slurm that answers
(``benchmarks/slurm_sweep.sh`` brings up a one-node one), a sweep's table equals a LocalCluster's.

``make test`` has no Slurm running: the end-to-end test is skipped there.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import textwrap
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from cranegen import cli

SPEC = """
    variants = ["lumped", "sphere"]
    [grid]
    load_mass = [900.0, 1400.0, 2100.0]
    [[runs]]
    rope_EA = 2.0e7
    [[runs]]
    rope_EA = 3.0e7
"""


def _slurm_answers() -> bool:
    if shutil.which("sinfo") is None or shutil.which("sbatch") is None:
        return False
    try:
        res = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return False
    return res.returncode == 0 and any(s in res.stdout for s in ("idle", "mix", "alloc"))


@pytest.mark.parametrize("argv, needle", [
    (["--cluster", "pbs"], "argument --cluster: invalid choice: 'pbs'"),
    (["--cluster", "slurm", "--cluster-option", "cores"], "--cluster-option 'cores': expected NAME=VALUE"),
    (["--cluster", "slurm", "--cluster-option", "=2"], "--cluster-option '=2': expected NAME=VALUE"),
    (["--cluster-option", "cores=2"], "--cluster-option is for --cluster slurm"),
    (["--cluster-jobs", "2"], "--cluster-jobs is for --cluster slurm"),
    (["--cluster", "slurm", "--workers", "2"], "not allowed with argument"),
])
def test_bad_cluster_options_are_exit_2_and_create_nothing(argv, needle, tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(textwrap.dedent(SPEC))
    assert cli.main(["sweep", str(spec), "-o", str(tmp_path / "out"), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "out").exists()


def test_slurm_without_sbatch_is_exit_2(tmp_path, capsys, monkeypatch):
    spec = tmp_path / "s.toml"
    spec.write_text(textwrap.dedent(SPEC))
    monkeypatch.setenv("PATH", str(tmp_path))  # no sbatch on it
    assert cli.main(["sweep", str(spec), "-o", str(tmp_path / "out"), "--cluster", "slurm"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sbatch" in err[0] and "not found" in err[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(not _slurm_answers(), reason="no Slurm answers (benchmarks/slurm_sweep.sh brings one up)")
def test_a_sweep_through_slurm_equals_one_on_a_local_cluster(tmp_path, capsys):
    root = Path(os.environ.get("CRANEGEN_SLURM_OUT") or tmp_path)
    spec = root / "spec.toml"
    root.mkdir(parents=True, exist_ok=True)
    spec.write_text(textwrap.dedent(SPEC))
    slurm, local = root / "slurm", root / "local"
    assert cli.main(["sweep", str(spec), "-o", str(slurm), "--cluster", "slurm", "--cluster-jobs", "2",
                     "--cluster-option", "cores=1", "--cluster-option", "memory=2GB",
                     "--cluster-option", "walltime=00:30:00"]) == 0, capsys.readouterr().err
    assert cli.main(["sweep", str(spec), "-o", str(local), "--workers", "2", "-q"]) == 0
    place = {"wall_time_s", "host", "worker", "started_at", "ended_at"}
    a = sorted(pq.read_table(slurm / "runs.parquet").to_pylist(), key=lambda r: r["run_id"])
    b = sorted(pq.read_table(local / "runs.parquet").to_pylist(), key=lambda r: r["run_id"])
    assert len(a) == len(b) == 12 and all(r["status"] == "ok" for r in a)
    assert list((slurm / "slurm-logs").glob("*.out"))  # the jobs' output, in the results folder
    for x, y in zip(a, b):
        assert {k: v for k, v in x.items() if k not in place} == {k: v for k, v in y.items() if k not in place}
    slurm_workers = {r["worker"] for r in a}
    assert slurm_workers.isdisjoint({r["worker"] for r in b})  # the Slurm rows came from the job's workers
    print(f"slurm: {len(a)} runs on workers {sorted(slurm_workers)}; equal to the LocalCluster's table")
