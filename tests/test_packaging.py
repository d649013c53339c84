"""A non-editable install ships what the runtime needs, and works outside the source tree.

The repository is copied to a temporary folder first (so the build writes
no ``build/`` or ``*.egg-info`` into the work tree) and installed with
``pip install --no-deps`` into a fresh virtual environment.  That venv does
*not* see the system's site-packages: a venv made from ``.venv/bin/python``
with ``--system-site-packages`` sees the base interpreter's packages, not
``.venv``'s, so it passes only where the dependencies were once installed
into the system Python by hand.  Instead a ``.pth`` file puts the running
environment's site-packages (where ``make test`` installed the
dependencies) behind the venv's own, so the dependencies come from the
project's ``.venv`` and cranegen itself from the venv under test.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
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
    # no pip of its own (ensurepip is 4.5 of the fixture's 12 s): the running environment's pip
    # reaches it through the .pth below, with the rest of the running environment
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, capture_output=True,
                   timeout=300)
    python = venv / "bin" / "python"
    _see_running_environment(python)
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


def _running_site_packages() -> list[str]:
    """The site-packages folders of the interpreter running the tests (``.venv``'s under ``make test``)."""
    return [p for p in dict.fromkeys([*site.getsitepackages(), sysconfig.get_paths()["purelib"]])
            if Path(p).is_dir()]


def _see_running_environment(python: Path) -> None:
    """Append the running environment's site-packages to the venv's ``sys.path`` with a ``.pth`` file.

    Lines of a ``.pth`` file are appended after the venv's own site-packages,
    so the installed cranegen wins; ``.pth`` files *inside* the appended
    folders are not processed, so ``.venv``'s editable hook of cranegen stays
    inactive.
    """
    purelib = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, check=True, timeout=120).stdout.strip()
    (Path(purelib) / "_cranegen_test_dependencies.pth").write_text("\n".join(_running_site_packages()) + "\n")


def test_venv_sees_no_system_packages(installed):
    """The dependencies reach the test venv only from the running environment, never the system's."""
    python, _package, elsewhere = installed
    base = sysconfig.get_paths(vars={"base": sys.base_prefix, "platbase": sys.base_prefix})["purelib"]
    res = subprocess.run([str(python), "-c", "import sys, casadi, sympy; print('\\n'.join(sys.path)); "
                          "print('@' + casadi.__file__); print('@' + sympy.__file__)"],
                         capture_output=True, text=True, cwd=elsewhere, timeout=120)
    assert res.returncode == 0, res.stderr[-3000:]
    lines = res.stdout.splitlines()
    running = [str(Path(p).resolve()) for p in _running_site_packages()]
    if str(Path(base).resolve()) not in running:  # tests run in a venv (as `make test` does)
        assert base not in lines, f"the system's site-packages {base} is on the test venv's path"
    for found in (ln[1:] for ln in lines if ln.startswith("@")):
        assert any(str(Path(found).resolve()).startswith(r) for r in running), found


def test_generated_sources_are_shipped(installed):
    _python, package, _ = installed
    shipped = {p.name for p in (package / "generated").iterdir()}
    for variant in ("lumped", "sphere", "box"):
        assert {f"{variant}.c", f"{variant}.py"} <= shipped, shipped
        assert f"{variant}.casadi" not in shipped  # regenerated into the cache when needed, never shipped
        shipped_c = (package / "generated" / f"{variant}.c").read_bytes()
        assert shipped_c == (REPO / "generated" / f"{variant}.c").read_bytes()
    assert {"module.in.py", "rk4_block.in.c"} <= {p.name for p in (package / "templates").iterdir()}
    assert (package / "engine" / "driven_block.c").read_bytes() == (REPO / "cranegen/engine/driven_block.c").read_bytes()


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
