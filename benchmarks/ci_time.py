"""``make ci-time``: the wall time of CI on a fresh clone of the committed HEAD.

Clones the repository into a temporary folder and runs its ``.ci/run`` there
(a new ``.venv``, the install, ``make test``, ``make audit``, ``build --check``:
20 minutes and more on 2 cores), then writes ``bench/ci_time.json`` — the wall
time, whether it passed and the last lines of its output — and prints one
line.  pip's download cache of this machine is used, so a machine that
downloads every wheel takes longer.  Kept apart from ``make bench``, which
measures speed only and reports in minutes.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def fresh_clone_ci(repo: Path = ROOT) -> dict:
    """Wall time (s) of ``.ci/run`` in a fresh clone of ``repo``'s HEAD, whether it passed, its last 3 lines."""
    with tempfile.TemporaryDirectory(prefix="cranegen-fresh-") as tmp:
        clone = Path(tmp) / "clone"
        subprocess.run(["git", "clone", "--quiet", str(repo), str(clone)], check=True)
        # the clone makes its own .venv and cache: nothing of this checkout's may leak in
        env = {k: v for k, v in os.environ.items() if k not in ("CRANEGEN_CACHE", "VIRTUAL_ENV")}
        t0 = time.perf_counter()
        res = subprocess.run(["bash", ".ci/run"], cwd=clone, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    tail = (res.stdout + res.stderr).strip().splitlines()[-3:]
    return {"wall_s": wall, "passed": res.returncode == 0, "tail": tail}


def main() -> int:
    ci = fresh_clone_ci()
    print(f"fresh clone, .ci/run (install, make test, make audit, build --check): {ci['wall_s'] / 60:.1f} min, "
          f"{'passed' if ci['passed'] else 'FAILED: ' + ' | '.join(ci['tail'])}")
    out = ROOT / "bench" / "ci_time.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(ci, indent=2))
    print(f"wrote {out.relative_to(ROOT)}")
    return 0 if ci["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
