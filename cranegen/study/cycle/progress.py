"""Progress of long work, the same on every command: a tqdm bar on a terminal, else a line every N s.

One class, :class:`Progress`, is used by ``report`` (cases), ``calibrate``
(cycles evaluated), ``sweep``, ``robustness`` and ``sensitivity`` (runs of
their sweeps), and ``optimize`` (IPOPT iterations, with the objective as a
note beside the count, then the evaluation runs).  It lives in the study's floor (``cycle``) so that every room
may use it.

* stderr a terminal: a tqdm bar (counts, rate, time left) on stderr;
* stderr not a terminal (a log file, CI, a pipe): a plain line through
  ``log`` every ``every`` seconds, and one at the end — a bar's carriage
  returns would fill a log file with thousands of partial lines;
* disabled (``-q``/``--json``): nothing.

The work a command waits for (a process pool's ``map``, a dask ``gather``)
does not return between results, so ``ticking=True`` starts a daemon thread
that refreshes the bar once a second and writes the timed lines; a loop that
wakes up by itself (the sweep's) calls :meth:`Progress.tick` instead.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time

#: a progress line at least this often when stderr is not a terminal (s); CRANEGEN_PROGRESS_SECONDS overrides it
PROGRESS_SECONDS = 30.0


def progress_seconds(default: float = PROGRESS_SECONDS) -> float:
    """The interval of the plain progress lines: ``$CRANEGEN_PROGRESS_SECONDS`` if set (> 0), else ``default``."""
    text = os.environ.get("CRANEGEN_PROGRESS_SECONDS")
    try:
        value = float(text) if text else default
    except ValueError:
        return default
    return value if math.isfinite(value) and value > 0 else default


def _to_stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


class Progress:
    """Done (and failed) out of ``total`` units of ``what``, as a bar or as timed lines.

    Parameters
    ----------
    total : the number of units, or None when it is not known in advance (calibrate's cycles)
    what : label of the bar and of the lines, e.g. ``"report"``, ``"sweep"``
    unit : what one unit is (``"run"``, ``"cycle"``)
    enabled : False for ``-q``/``--json``: nothing is shown
    log : where the plain lines go (default stderr)
    every : seconds between plain lines (default :func:`progress_seconds`)
    ticking : start a thread that refreshes the bar and writes the timed lines by itself
    final : off a terminal, a line when the last unit is done (off for a simulate: its summary follows at once)
    failures : whether units can fail: False leaves the failed count out (an IPOPT iteration cannot fail)
    """

    def __init__(self, total: int | None, what: str, unit: str = "run", enabled: bool = True, log=None,
                 every: float | None = None, ticking: bool = False, final: bool = True, failures: bool = True):
        self.total, self.what, self.unit = total, what, unit
        self.done, self.failed = 0, 0
        self.final, self.failures = final, failures
        self.text = ""  # the note (note()): beside the bar's count, at the end of a plain line
        self.every = progress_seconds() if every is None else every
        self.log = log or _to_stderr
        self.enabled = enabled and (total is None or total > 0)
        self.t0 = self._last_line = time.perf_counter()
        self.bar = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None
        if self.enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit=unit, desc=what, file=sys.stderr, dynamic_ncols=True)
        if self.enabled and ticking:
            self._thread = threading.Thread(target=self._run, name=f"progress-{what}", daemon=True)
            self._thread.start()

    # -- counting ---------------------------------------------------------------------------

    def update(self, done: int = 1, failed: int = 0) -> None:
        """``done`` more units finished, ``failed`` of them without a result."""
        with self._lock:
            self.done += done
            self.failed += failed
            if not self.enabled:
                return
            if self.bar is not None:
                if self.failed:
                    self.bar.set_postfix_str(", ".join(filter(None, [f"failed={self.failed}", self.text])),
                                             refresh=False)
                self.bar.update(done)
                return
            if self.final and self.total is not None and self.done >= self.total:
                self._last_line = time.perf_counter()
                self.log(self.line())
        self.tick()

    def note(self, text: str) -> None:
        """Show ``text`` beside the count (e.g. ``objective 0.0123`` of an IPOPT iteration); drawn at the next update."""
        with self._lock:
            self.text = text
            if self.enabled and self.bar is not None:
                self.bar.set_postfix_str(text, refresh=False)

    def tick(self) -> None:
        """Refresh the bar, or write a line if ``every`` seconds have passed since the last one."""
        if not self.enabled:
            return
        with self._lock:
            if self.bar is not None:
                self.bar.refresh()  # the elapsed time and the rate move while a long unit runs
                return
            now = time.perf_counter()
            if now - self._last_line >= self.every:
                self._last_line = now
                self.log(self.line())

    def line(self) -> str:
        """``what: done/total units, failed, rate, time left`` — the plain form of the bar."""
        elapsed = time.perf_counter() - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        failed = f"{self.failed} failed, " if self.failures else ""
        note = f", {self.text}" if self.text else ""
        if self.total is None:
            return f"{self.what}: {self.done} {self.unit}s, {failed}{elapsed:.0f} s{note}"
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        eta = f"~{left:.0f} s left" if math.isfinite(left) else "time left unknown"
        return (f"{self.what}: {self.done}/{self.total} {self.unit}s, {failed}"
                f"{rate:.2f} {self.unit}s/s, {eta}{note}")

    def around(self, log):
        """``log`` wrapped so that its lines do not tear the bar: tqdm clears it, the line is printed, it is redrawn."""
        if self.bar is None:
            return log
        from tqdm import tqdm

        def wrapped(*text):
            with self._lock, tqdm.external_write_mode():
                log(*text)

        return wrapped

    # -- the ticker and the end --------------------------------------------------------------

    def _run(self) -> None:
        while not self._stop.wait(1.0 if self.bar is not None else min(1.0, self.every)):
            self.tick()

    def close(self) -> None:
        """Stop the ticker and take the bar off the terminal (idempotent)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        with self._lock:
            if self.bar is not None:
                self.bar.close()
                self.bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
