"""docs/architecture.md is the tree it describes: the module table, the rooms, the docstrings' module names.

The module table is made from the files (``tests/architecture_tree.py``);
when a module is added, moved or its docstring's first line changes, the
test says the one command that rewrites it.  Each study room's docstring
names the rooms it builds on, the same as ``ROOMS`` of ``test_layers.py``;
every ``:mod:`.name``` a docstring points to exists.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import architecture_tree as tree
from test_layers import ROOMS

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "cranegen"


def test_the_module_table_is_the_tree():
    page = tree.PAGE.read_text()
    assert tree.page_block(page) == tree.table(), (
        f"docs/architecture.md's module table differs from the files: run `{tree.COMMAND}` "
        f"(python tests/architecture_tree.py --write) and commit the page")


def test_the_table_is_made_from_the_files(tmp_path):
    """A module added to a package gets its row, with its docstring's first line; one without a docstring
    is refused (a newcomer would see a row that says nothing)."""
    root = tmp_path / "cranegen"
    (root / "room").mkdir(parents=True)
    (root / "__init__.py").write_text('"""The package."""\n')
    (root / "room" / "__init__.py").write_text('"""A room.\n\nMore."""\n')
    (root / "room" / "job.py").write_text('"""Does the job | well.\n\nDetails."""\n')
    original = tree.REPO
    try:
        tree.REPO = tmp_path
        assert tree.rows(root)[:3] == ["| `cranegen/` | The package. |", "| `cranegen/room/` | A room. |",
                                       "| `cranegen/room/job.py` | Does the job \\| well. |"]
        (root / "room" / "wraps.py").write_text('"""A summary that wraps\nonto a second line, eq. (7). More."""\n')
        assert "| `cranegen/room/wraps.py` | A summary that wraps onto a second line, eq. (7). |" in tree.rows(root)
        (root / "room" / "bare.py").write_text("x = 1\n")
        with pytest.raises(ValueError, match="bare.py has no docstring"):
            tree.rows(root)
    finally:
        tree.REPO = original


def _docstring(path: Path) -> str:
    return ast.get_docstring(ast.parse(path.read_text())) or ""


def test_rooms_are_the_study_packages_and_say_what_they_build_on():
    rooms = sorted(p.name for p in (PACKAGE / "study").iterdir() if (p / "__init__.py").is_file())
    assert rooms == sorted(ROOMS)
    page = (REPO / "docs" / "architecture.md").read_text()
    for room, below in ROOMS.items():
        doc = _docstring(PACKAGE / "study" / room / "__init__.py")
        said = re.search(r"Builds on ([^.]*)\.", doc)
        assert said, f"cranegen/study/{room}/__init__.py: its docstring says which rooms it builds on ('Builds on …')"
        named = set(re.findall(r"``(\w+)``", said.group(1)))
        assert named == set(below), (room, named, below)
        row = next((line for line in page.splitlines() if line.startswith(f"| `{room}` |")), None)
        assert row, f"docs/architecture.md: no row for the room {room}"
        assert set(re.findall(r"`(\w+)`", row.rsplit("|", 2)[1])) == set(below), row


@pytest.mark.parametrize("layer", ["model", "codegen", "engine", "study"])
def test_every_layer_says_what_it_is_for_and_may_import(layer):
    doc = _docstring(PACKAGE / layer / "__init__.py")
    assert len(doc.split("\n\n")[0]) > 40 and "import" in doc, layer


def _module_exists(package: str, name: str) -> bool:
    folder = REPO / Path(*package.split(".")) if not package.startswith("cranegen.generated") else REPO / "generated"
    return (folder / f"{name}.py").is_file() or (folder / name / "__init__.py").is_file()


def test_docstrings_name_modules_that_exist():
    """``:mod:`.name``` in a docstring is a sibling module (or package) of the file's package."""
    stale = []
    for path in sorted(PACKAGE.rglob("*.py")):
        package = ".".join(path.relative_to(REPO).parent.parts)
        for name in re.findall(r":mod:`\.(\w+)", path.read_text()):
            if not _module_exists(package, name):
                stale.append(f"{path.relative_to(REPO)}: :mod:`.{name}`")
    assert not stale, stale


def test_readme_shows_the_two_commands_before_the_numbers():
    """On its first screen (40 lines), before what cranegen measures; and it points to this page."""
    lines = (REPO / "README.md").read_text().splitlines()
    numbers = next(k for k, line in enumerate(lines) if line.startswith("## What you get"))
    for command in ("make report", "make test"):
        at = next(k for k, line in enumerate(lines) if line.startswith(command))
        assert at < min(numbers, 40), (command, at, numbers)
    assert any("(docs/architecture.md)" in line for line in lines)
