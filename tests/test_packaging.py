"""A non-editable install ships what the runtime needs, and works outside the source tree.

The repository is copied to a temporary folder first (so the build writes
no ``build/`` or ``*.egg-info`` into the work tree) and installed with
``pip install --no-deps`` into a virtual environment that sees the system's
site-packages (the dependencies are installed already).
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


def _can_build_offline() -> bool:
    """Whether setuptools can build a wheel here without fetching the build requirements."""
    import setuptools

    major, minor = (int(x) for x in setuptools.__version__.split(".")[:2])
    return importlib.util.find_spec("wheel") is not None or (major, minor) >= (70, 1)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(python of the venv, its site-packages/cranegen folder, a folder outside the repo)."""
    root = tmp_path_factory.mktemp("packaging")
    src = root / "src"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "results", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache"))
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True,
                   capture_output=True, timeout=300)
    python = venv / "bin" / "python"
    cmd = [str(python), "-m", "pip", "install", "--no-deps", "--quiet", str(src)]
    if _can_build_offline():
        cmd.insert(-1, "--no-build-isolation")
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    elsewhere = root / "elsewhere"
    elsewhere.mkdir()
    where = subprocess.run([str(python), "-c", "import cranegen, os; print(os.path.dirname(cranegen.__file__))"],
                           capture_output=True, text=True, cwd=elsewhere, check=True)
    package = Path(where.stdout.strip())
    assert package.is_relative_to(venv), f"imported {package}, not the installed copy in {venv}"
    return python, package, elsewhere


def test_generated_sources_are_shipped(installed):
    _python, package, _ = installed
    shipped = {p.name for p in (package / "generated").iterdir()}
    for variant in ("lumped", "sphere", "box"):
        assert {f"{variant}.c", f"{variant}.casadi", f"{variant}.py"} <= shipped, shipped
        shipped_c = (package / "generated" / f"{variant}.c").read_bytes()
        assert shipped_c == (REPO / "generated" / f"{variant}.c").read_bytes()
    assert {"module.in.py", "rk4_block.in.c"} <= {p.name for p in (package / "templates").iterdir()}


def test_generated_module_works_outside_the_repository(installed):
    python, package, elsewhere = installed
    code = ("from cranegen.generated import lumped; import os; "
            "print(lumped.mass_matrix(lumped.INITIAL_GUESS).shape); print(os.path.dirname(lumped.__file__))")
    res = subprocess.run([str(python), "-c", code], capture_output=True, text=True, cwd=elsewhere, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    shape, folder = res.stdout.split("\n")[:2]
    assert shape == "(17, 17)"
    assert Path(folder) == package / "generated"


def test_installed_script_runs(installed):
    python, _package, elsewhere = installed
    script = python.parent / "cranegen"
    res = subprocess.run([str(script), "--version"], capture_output=True, text=True, cwd=elsewhere, timeout=120)
    assert res.returncode == 0 and res.stdout.strip().startswith("cranegen "), res.stderr
    res = subprocess.run([str(script), "describe", "sphere", "--json"], capture_output=True, text=True,
                         cwd=elsewhere, timeout=120)
    assert res.returncode == 0 and json.loads(res.stdout)["variant"] == "sphere", res.stderr
    res = subprocess.run([str(script), "simulate", "lumpd"], capture_output=True, text=True, cwd=elsewhere,
                         timeout=120, env={k: v for k, v in os.environ.items() if k != "CRANEGEN_DEBUG"})
    assert res.returncode == 2 and "did you mean 'lumped'" in res.stderr and "Traceback" not in res.stderr
