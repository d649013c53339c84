"""`cranegen optimize` says what it does at once and shows IPOPT's progress (issue 22).

Before, its first line came when the first solve ended (6 s for lowering on lumped, minutes for a robust
design) and nothing moved in between; a Ctrl-C during a solve was lost (CasADi caught the
KeyboardInterrupt raised in its iteration callback and IPOPT went on to the end).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest

from cranegen.cli import main
from cranegen.study.cycle.machine import builtin_machine
from cranegen.study.cycle.scenario import default_scenario

pytestmark = pytest.mark.slow

#: a short design: lowering on lumped, the table on lumped only, no sensitivity curves
SMALL = ["optimize", "lowering", "--evaluate", "lumped", "--sensitivity", "0"]


def _timed_lines(argv, env=None, until=None, timeout=300):
    """Run ``cranegen argv`` with stdout and stderr in one pipe (no terminal): ``([(seconds, line)], proc)``.

    ``until(line)``: called on every line as it comes; True stops reading (the process is left running).
    """
    env = {**os.environ, "CRANEGEN_PROGRESS_SECONDS": "1e-9", **(env or {})}
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "cranegen", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env)
    lines = []
    for line in proc.stdout:
        lines.append((time.perf_counter() - t0, line.rstrip("\n")))
        if until is not None and until(line):
            break
    return lines, proc


def test_optimize_says_what_it_does_before_the_first_solve_ends(tmp_path):
    out = tmp_path / "opt"
    lines, proc = _timed_lines([*SMALL, "--max-iter", "4", "-o", str(out)])
    assert proc.wait(timeout=300) == 0, lines
    text = [line for _t, line in lines]
    first = text[0]
    assert first.startswith("optimize: lowering: design on lumped;"), text[:3]
    assert f"results to {out}/" in first and "profiles run on lumped" in first
    solved = next(i for i, line in enumerate(text) if line.startswith("lowering optimized on lumped ("))
    iterations = [i for i, line in enumerate(text) if re.match(r"lowering optimized: \d+ iterations", line)]
    # the first line, then the step, then the iterations as they come, then the solve's result
    assert 0 < text.index("lowering optimized: building the design problem on lumped (1 member)") < iterations[0]
    assert iterations and iterations[-1] < solved
    assert lines[0][0] < lines[iterations[0]][0] <= lines[solved][0]
    assert re.match(r"lowering optimized: 4 iterations, \d+ s, objective [0-9.e+-]+$", text[iterations[-1]])
    assert "in 4 IPOPT iterations" in text[solved]
    assert any(line.startswith("lowering evaluation: 5/5 runs") for line in text)  # the next step's progress
    assert text.index("optimize: writing the tables and figures to " + f"{out}/") < len(text) - 1


def test_the_progress_counts_ipopt_s_iterations(monkeypatch, capsys):
    """One update per IPOPT iteration: the bar's count is the iteration count IPOPT reports (its callback
    also sees the start point, iteration 0, which is not one)."""
    from cranegen.study.antisway import optimize as antisway
    from cranegen.study.cycle import progress

    counts = []

    class Counting(progress.Progress):
        def close(self):
            counts.append((self.what, self.done))
            super().close()

    monkeypatch.setattr(antisway, "Progress", Counting)
    monkeypatch.setenv("CRANEGEN_PROGRESS_SECONDS", "1e-9")
    _setup, _problem, r = antisway.optimize_phase("lowering", ("lumped",), default_scenario(builtin_machine()),
                                                  progress=True)
    assert r["converged"] and r["iterations"] > 5
    assert counts == [("lowering optimized", r["iterations"])]
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("lowering optimized: ")]
    assert len(lines) == r["iterations"]  # a line per iteration at this interval, counting 1, 2, ...
    assert [int(line.split()[2]) for line in lines] == list(range(1, r["iterations"] + 1))


def test_quiet_optimize_prints_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CRANEGEN_PROGRESS_SECONDS", "1e-9")
    assert main([*SMALL, "--max-iter", "2", "-o", str(tmp_path / "q"), "-q"]) == 0
    out, err = capsys.readouterr()
    assert (out, err) == ("", "")
    assert (tmp_path / "q" / "antisway.csv").is_file()


@pytest.mark.parametrize("sig, code, what", [(signal.SIGINT, 130, "interrupted (Ctrl-C)"),
                                             (signal.SIGTERM, 143, "terminated (SIGTERM)")])
def test_an_interrupt_during_a_solve_stops_it_with_the_resume_line(tmp_path, sig, code, what):
    """Ctrl-C or SIGTERM while IPOPT runs: IPOPT stops at its next iteration and the command ends with the
    one interrupt line (before: the solve and the whole study ran on, exit 0)."""
    out = tmp_path / "i"
    argv = [*SMALL, "-o", str(out)]
    lines, proc = _timed_lines(argv, until=lambda line: re.match(r"lowering optimized: \d+ iterations", line))
    sent = time.perf_counter()
    proc.send_signal(sig)
    rest, _ = proc.communicate(timeout=60)
    assert proc.returncode == code, rest
    assert time.perf_counter() - sent < 20
    last = rest.strip().splitlines()[-1]
    assert last.startswith(f"cranegen: {what}; nothing new: optimize writes {out}/"), last
    assert last.endswith("resume with: cranegen " + " ".join(argv))
    assert "lowering optimized on lumped (" not in rest  # the solve did not run to its end
