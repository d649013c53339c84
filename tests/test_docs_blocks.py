"""Blocks of README.md and docs/*.md marked runnable are run, so the documentation cannot go stale.

A fenced block preceded by the line ``<!-- runnable -->`` (a ``sh`` block) is
run line by line with bash in a scratch folder, ``cranegen`` on the PATH;
every line must exit 0.  A ``toml`` block preceded by ``<!-- runnable:
scenario -->`` must pass ``cranegen scenario --check``.  Blocks that take
minutes (``make report``) are left unmarked.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from cranegen.cli import main

REPO = Path(__file__).resolve().parents[1]
MARK = re.compile(r"^<!-- runnable(?::\s*(\w+))? -->\n```(\w+)\n(.*?)^```", re.M | re.S)


def runnable_blocks() -> list[tuple[str, str, str, str]]:
    """``(file, kind, language, text)`` of every marked block."""
    out = []
    for f in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        for m in MARK.finditer(f.read_text()):
            out.append((f.relative_to(REPO).as_posix(), m.group(1) or "", m.group(2), m.group(3)))
    return out


def test_the_marker_finds_blocks():
    kinds = {(kind, lang) for _f, kind, lang, _t in runnable_blocks()}
    assert ("scenario", "toml") in kinds and ("", "sh") in kinds


@pytest.mark.slow  # the sh blocks run a cycle and draw it (about 30 s)
@pytest.mark.parametrize("where, kind, language, text",
                         [pytest.param(*b, id=f"{b[0]}-{k}") for k, b in enumerate(runnable_blocks())])
def test_runnable_block(where, kind, language, text, tmp_path, capsys):
    if kind == "scenario":
        path = tmp_path / "scenario.toml"
        path.write_text(text)
        assert main(["scenario", "--check", str(path)]) == 0, capsys.readouterr().err
        return
    assert language == "sh", f"{where}: a runnable block is sh, or toml marked 'runnable: scenario'"
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    for line in text.splitlines():
        command = line.split("#")[0].strip()
        if not command:
            continue
        done = subprocess.run(["bash", "-c", command], cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, f"{where}: `{command}` exited {done.returncode}: {done.stderr[-500:]}"
