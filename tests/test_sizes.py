"""Sizes a reader can hold in mind: no function of ``cranegen/`` over 80 lines, no module over 500.

A function's length is ``end_lineno - lineno + 1`` of its ``def`` in the
syntax tree (decorators left out, its docstring in); a module's is its number
of lines.  A function that grows past the limit is split into named steps,
each with one job; a module, by concept (issue 33).  The argument parser's
tables (``cli/parser.py``'s ``build_parser``) are one long list of options by
nature and exempt.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "cranegen"
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 500

#: (module, function) pairs allowed over MAX_FUNCTION_LINES
FUNCTION_EXEMPT = {
    ("cli/parser.py", "build_parser"),  # the parser's tables: a list of options, not steps
}
#: modules allowed over MAX_MODULE_LINES
MODULE_EXEMPT: set[str] = set()


def _modules() -> list[tuple[str, str]]:
    return [(p.relative_to(PACKAGE).as_posix(), p.read_text(encoding="utf-8")) for p in sorted(PACKAGE.rglob("*.py"))]


def long_functions() -> list[str]:
    """``module: function (N lines)`` of every function over the limit and not exempt."""
    out = []
    for name, text in _modules():
        for node in ast.walk(ast.parse(text, name)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES and (name, node.name) not in FUNCTION_EXEMPT:
                    out.append(f"{name}: {node.name} ({lines} lines, line {node.lineno})")
    return out


def long_modules() -> list[str]:
    """``module (N lines)`` of every module over the limit and not exempt."""
    out = []
    for name, text in _modules():
        lines = len(text.splitlines())
        if lines > MAX_MODULE_LINES and name not in MODULE_EXEMPT:
            out.append(f"{name} ({lines} lines)")
    return out


def test_no_function_is_over_80_lines():
    long = long_functions()
    assert not long, (f"functions over {MAX_FUNCTION_LINES} lines (split each into named steps, one job "
                      f"each):\n" + "\n".join(long))


def test_no_module_is_over_500_lines():
    long = long_modules()
    assert not long, f"modules over {MAX_MODULE_LINES} lines (split by concept):\n" + "\n".join(long)


def test_the_exemptions_are_still_needed():
    """An exemption that no longer applies goes (it would hide the next long function there)."""
    texts = dict(_modules())
    for module, function in sorted(FUNCTION_EXEMPT):
        assert module in texts, f"exempt module {module} does not exist"
        lengths = [n.end_lineno - n.lineno + 1 for n in ast.walk(ast.parse(texts[module]))
                   if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.name == function]
        assert lengths, f"exempt function {module}: {function} does not exist"
        assert max(lengths) > MAX_FUNCTION_LINES, (f"{module}: {function} is {max(lengths)} lines now: drop its "
                                                   f"exemption")
    for module in sorted(MODULE_EXEMPT):
        assert module in texts, f"exempt module {module} does not exist"
        assert len(texts[module].splitlines()) > MAX_MODULE_LINES, f"{module} is short enough now: drop its exemption"


def test_the_measure_sees_a_long_function(tmp_path, monkeypatch):
    """The walk finds a long function (nested too) and a long module: the checks above can fail."""
    body = "\n".join(f"    x{k} = {k}" for k in range(MAX_FUNCTION_LINES))
    (tmp_path / "long.py").write_text(f"def outer():\n    def inner():\n{body.replace('    ', '        ')}\n"
                                      + "\n" * MAX_MODULE_LINES)
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", tmp_path)
    assert long_functions() == [f"long.py: outer ({MAX_FUNCTION_LINES + 2} lines, line 1)",
                                f"long.py: inner ({MAX_FUNCTION_LINES + 1} lines, line 2)"]
    assert long_modules() == [f"long.py ({MAX_FUNCTION_LINES + 2 + MAX_MODULE_LINES} lines)"]
