"""The README's command list is the parser's: every command is listed, and every option it shows exists.

The list once showed `robustness --timing-samples N`, which no parser had, and `report --jobs N` after
the option was renamed; this test reads the fenced block under "## Command line" and fails on either.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from cranegen.cli import COMMANDS, build_parser

README = Path(__file__).resolve().parents[1] / "README.md"


def command_lines() -> dict[str, list[str]]:
    """``{command: [options shown]}`` from the block under "## Command line" (continuation lines included)."""
    text = README.read_text()
    block = re.search(r"^## Command line\n\n```\n(.*?)^```", text, re.M | re.S).group(1)
    shown: dict[str, list[str]] = {}
    current = None
    for line in block.splitlines():
        m = re.match(r"cranegen ([\w-]+)", line)
        if m:
            current = m.group(1)
        assert current is not None, f"a line before the first command: {line!r}"
        shown.setdefault(current, []).extend(re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", line))
    return shown


def _options(command: str) -> set[str]:
    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    parser = sub.choices[command]
    # only the options --help shows: an old spelling (hidden) does not belong in the list
    return {s for a in parser._actions if a.help != argparse.SUPPRESS for s in a.option_strings}


def test_every_command_is_listed():
    assert set(command_lines()) == set(COMMANDS)


def test_every_listed_option_exists_and_is_the_current_spelling():
    for command, shown in command_lines().items():
        missing = sorted(set(shown) - _options(command))
        assert not missing, f"README lists `cranegen {command}` with {missing}, which its parser does not offer"


def test_the_check_can_fail():
    """An option the parser lacks is found (the reader above does see the options)."""
    assert "--workers" in command_lines()["report"]
    assert "--jobs" not in _options("report")  # hidden: listing it would fail the test above

