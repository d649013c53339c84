"""The one progress helper of every long command: a bar on a terminal, timed lines elsewhere, nothing when off."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cranegen.study.cycle import progress as pg


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_off_a_terminal_the_lines_come_on_a_timer_while_nothing_finishes():
    """A pool's map returns nothing for a whole case: the ticker thread writes the line all the same."""
    lines: list[str] = []
    with pg.Progress(6, "report", "run", log=lines.append, every=0.05, ticking=True) as bar:
        time.sleep(0.4)
        assert bar.bar is None  # pytest's stderr is no terminal
    assert len(lines) >= 2, lines
    assert all(line.startswith("report: 0/6 runs, 0 failed") for line in lines)


def test_the_last_unit_writes_a_line_at_once():
    lines: list[str] = []
    bar = pg.Progress(2, "report", "run", log=lines.append, every=1e6)
    bar.update(1)
    assert lines == []
    bar.update(1, failed=1)
    bar.close()
    assert lines == ["report: 2/2 runs, 1 failed, " + lines[0].split("failed, ")[1]]
    assert "runs/s" in lines[0]


def test_an_unknown_total_counts_up():
    """calibrate does not know how many runs its least-squares passes take."""
    lines: list[str] = []
    bar = pg.Progress(None, "calibrate", "run", log=lines.append, every=0.0)
    bar.update(4)
    bar.close()
    assert lines and lines[-1].startswith("calibrate: 4 runs, 0 failed")


def test_a_note_goes_beside_the_count_and_iterations_do_not_fail(monkeypatch):
    """optimize's IPOPT iterations: the objective beside the count, no "0 failed" (an iteration cannot fail)."""
    lines: list[str] = []
    bar = pg.Progress(None, "lowering optimized", "iteration", log=lines.append, every=0.0, failures=False)
    bar.note("objective 0.5")
    bar.update()
    bar.close()
    assert lines == [lines[0]] and re.fullmatch(r"lowering optimized: 1 iterations, \d+ s, objective 0\.5", lines[0])
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    with pg.Progress(None, "lowering optimized", "iteration", failures=False) as bar:
        bar.note("objective 0.25")
        bar.update()
    assert "objective 0.25" in term.getvalue() and "1iteration" in term.getvalue()


def test_disabled_shows_nothing(monkeypatch):
    """-q and --json: no bar even on a terminal, and no line."""
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    lines: list[str] = []
    with pg.Progress(3, "x", log=lines.append, enabled=False, every=0.0, ticking=True) as bar:
        bar.update(3)
        bar.tick()
    assert lines == [] and term.getvalue() == ""


def test_on_a_terminal_it_is_a_tqdm_bar_and_log_lines_go_above_it(monkeypatch):
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    lines: list[str] = []
    with pg.Progress(3, "robustness", "run", log=lines.append, every=0.0) as bar:
        assert bar.bar is not None
        say = bar.around(lines.append)
        bar.update(3)
        say("stage 2")
    assert lines == ["stage 2"]  # the timed lines are not written beside a bar
    assert "robustness" in term.getvalue() and "3/3" in term.getvalue()


@pytest.mark.parametrize("value, expected", [("2.5", 2.5), ("0", pg.PROGRESS_SECONDS), ("x", pg.PROGRESS_SECONDS),
                                             ("", pg.PROGRESS_SECONDS)])
def test_the_line_interval_can_be_set_from_the_environment(monkeypatch, value, expected):
    monkeypatch.setenv("CRANEGEN_PROGRESS_SECONDS", value)
    assert pg.progress_seconds() == expected


def test_the_report_module_does_not_import_matplotlib():
    """`make report` says what it runs within 2 s: its first line comes before matplotlib's 2-4 s import."""
    code = "import sys, cranegen.study.paper.report; print('matplotlib' in sys.modules)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip() == "False"


def test_the_engine_takes_the_study_s_progress():
    """A long simulate off a terminal gets timed lines: the engine builds its bar with the study's factory."""
    from cranegen.engine.integrate import _progress_bar

    made = []
    assert _progress_bar(10, "lumped", False) is None
    bar = _progress_bar(10, "lumped", lambda total, label: made.append((total, label)) or "bar")
    assert bar == "bar" and made == [(10, "lumped")]


def test_report_says_it_started_before_it_reads_the_model(monkeypatch, capsys):
    """The first line of `cranegen report` comes before the model is loaded (numpy, the package: 1-3 s)."""
    from cranegen import cli
    from cranegen.cli import run_commands

    seen = {}

    class Stop(Exception):
        pass

    def machine_loaded(args):
        seen["out"] = capsys.readouterr().out
        raise Stop

    monkeypatch.setattr(run_commands, "_machine", machine_loaded)
    with pytest.raises(Stop):
        run_commands.cmd_report(cli.build_parser().parse_args(["report"]))
    assert seen["out"] == "report: loading the built-in crane\n"
    with pytest.raises(Stop):
        run_commands.cmd_report(cli.build_parser().parse_args(["report", "-q"]))
    assert seen["out"] == ""  # -q: nothing


def _slow_case(args) -> float:
    """A report case stand-in for the pool test below: says it started (a file), then sleeps, unless the
    report was stopped."""
    from cranegen.study.paper import report

    seconds, started = args
    if report._STOP is not None and report._STOP.is_set():
        raise KeyboardInterrupt()
    (Path(started) / str(os.getpid())).touch()
    time.sleep(seconds)
    return seconds


def test_an_interrupted_report_pool_stops_at_once(tmp_path):
    """Ctrl-C or SIGTERM in a report: the queued cases are not run, the running ones are interrupted.

    Six 10 s cases on two workers: leaving the pool without stopping it waits for every submitted case
    (a Ctrl-C of `make report` took 15-22 s); stopped, it ends within a second or two of the interrupt.
    The interrupt comes once both workers are inside a case (each says so with a file), however loaded
    the machine.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from cranegen.study.paper import report

    stop = multiprocessing.Event()
    with pytest.raises(KeyboardInterrupt):
        with ProcessPoolExecutor(2, initializer=report._init_worker, initargs=(stop,)) as pool, \
                report._stopped_on_interrupt(pool, stop):
            results = pool.map(_slow_case, [(10.0, str(tmp_path))] * 6)
            deadline = time.monotonic() + 60
            while len(list(tmp_path.iterdir())) < 2 and time.monotonic() < deadline:
                time.sleep(0.05)
            assert len(list(tmp_path.iterdir())) == 2, "the two workers did not start their cases"
            t0 = time.monotonic()
            raise KeyboardInterrupt  # as Ctrl-C in the main process would
    assert stop.is_set()
    assert time.monotonic() - t0 < 5.0, "the pool ran its cases before it let the interrupt through"
    del results


@pytest.mark.parametrize("quiet", [False, True], ids=["lines", "quiet"])
def test_a_simulate_off_a_terminal_writes_timed_lines_and_none_with_q(tmp_path, quiet):
    import os

    env = {**os.environ, "CRANEGEN_PROGRESS_SECONDS": "0.05"}
    argv = [sys.executable, "-m", "cranegen", "simulate", "box", "-o", str(tmp_path / "run"), "--no-timeseries",
            *(["-q"] if quiet else [])]
    res = subprocess.run(argv, capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 0, res.stderr[-2000:]
    lines = [x for x in res.stderr.splitlines() if x.startswith("box h=")]
    if quiet:
        assert res.stderr == "" and res.stdout == ""
    else:
        assert lines, res.stderr  # a box run takes a few seconds: several lines at 0.05 s
        assert all(" samples, 0 failed, " in x and "/" in x for x in lines)
