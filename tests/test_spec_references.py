"""The repository stands alone: its specification is docs/spec.md, and every citation of it names a section
that exists."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _tracked_text() -> dict[str, str]:
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
    out = {}
    for f in files:
        try:
            out[f] = (REPO / f).read_text(encoding="utf-8")
        except (UnicodeDecodeError, FileNotFoundError):
            continue
    return out


def test_no_file_points_outside_the_repository_for_the_spec():
    outside = [f for f, text in _tracked_text().items() if "shared/" + "spec" in text]
    assert outside == []


def test_every_citation_names_a_section_of_docs_spec_md():
    sections = {int(n) for n in re.findall(r"^## (\d+)\. ", (REPO / "docs" / "spec.md").read_text(), re.M)}
    assert sections == set(range(1, 11))
    cited = {}
    for f, text in _tracked_text().items():
        for m in re.finditer(r"docs/spec\.md §(\d+)(?:[–-](\d+))?", text):
            for n in filter(None, m.groups()):
                cited.setdefault(int(n), []).append(f)
    assert cited, "no citation of docs/spec.md found: the pattern is wrong"
    missing = {n: files for n, files in cited.items() if n not in sections}
    assert missing == {}
