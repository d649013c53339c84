"""CI's wall time is ``make ci-time`` (benchmarks/ci_time.py), a target of its own; ``make bench`` measures speed.

``fresh_clone_ci`` runs on a tiny repository made here whose ``.ci/run`` only
reports where it runs, so the test takes a second, not CI's twenty minutes.
"""

import ast
import subprocess
from pathlib import Path

from benchmarks.ci_time import fresh_clone_ci

REPO = Path(__file__).resolve().parents[2]


def _repo(tmp_path: Path, script: str) -> Path:
    repo = tmp_path / "repo"
    (repo / ".ci").mkdir(parents=True)
    (repo / ".ci" / "run").write_text(script)
    git = ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-qm", "ci"], check=True)
    return repo


def test_ci_time_runs_ci_in_a_fresh_clone_and_reports_its_outcome(tmp_path, monkeypatch):
    monkeypatch.setenv("CRANEGEN_CACHE", str(tmp_path / "not-for-the-clone"))
    repo = _repo(tmp_path, 'echo "in $PWD"; echo "cache=${CRANEGEN_CACHE:-unset}"; exit 3\n')
    ci = fresh_clone_ci(repo)
    assert ci["passed"] is False and ci["wall_s"] >= 0
    where, cache = ci["tail"]
    assert where.endswith("/clone") and str(repo) not in where  # in the clone, not in the repository
    assert cache == "cache=unset"  # the clone makes its own cache


def _called_names(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    return {n.func.id if isinstance(n.func, ast.Name) else getattr(n.func, "attr", "")
            for n in ast.walk(tree) if isinstance(n, ast.Call)}


def test_make_bench_measures_speed_only_and_ci_time_is_its_own_target():
    bench = REPO / "benchmarks" / "bench.py"
    assert "fresh_clone_ci" not in _called_names(bench) and ".ci/run" not in bench.read_text()
    dry = lambda target: subprocess.run(["make", "-n", "-C", str(REPO), target], capture_output=True, text=True,
                                        check=True).stdout
    assert "benchmarks/bench.py" in dry("bench") and "ci_time" not in dry("bench")
    assert "benchmarks/ci_time.py" in dry("ci-time")
