"""Light commands stay light: describing the model and printing the default scenario load neither SymPy
nor CasADi (nor the code generator), checked in fresh interpreters."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

HEAVY = ("sympy", "casadi", "cranegen.codegen")


def _loaded_after(argv: list[str]) -> dict:
    code = textwrap.dedent(f"""
        import contextlib, io, json, sys
        import cranegen.cli
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            rc = cranegen.cli.main({argv!r})
        heavy = sorted({{m.split(".")[0] if not m.startswith("cranegen.") else "cranegen.codegen"
                         for m in sys.modules if m.split(".")[0] in ("sympy", "casadi")
                         or m.startswith("cranegen.codegen")}})
        print(json.dumps({{"rc": rc, "heavy": heavy, "chars": len(out.getvalue())}}))
    """)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env=dict(os.environ))
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("argv", [
    ["describe", "lumped"],
    ["describe", "box", "--json"],
    ["describe", "sphere", "--json"],
    ["scenario", "--print-default"],
], ids=" ".join)
def test_light_command_imports_neither_sympy_nor_casadi(argv):
    result = _loaded_after(argv)
    assert result["rc"] == 0 and result["chars"] > 100, result
    assert result["heavy"] == [], f"`cranegen {' '.join(argv)}` loaded {result['heavy']}"


def test_the_checker_sees_a_heavy_import():
    """The check above can fail: ``build`` loads the code generator, SymPy and CasADi before it looks at
    its options (here a model file without ``-o``, refused at once: a user error, exit 2)."""
    result = _loaded_after(["build", "--model", "never-read.toml"])
    assert result["rc"] == 2
    assert {"sympy", "casadi", "cranegen.codegen"} <= set(result["heavy"])
