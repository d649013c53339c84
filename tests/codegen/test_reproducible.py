"""Two builds give identical bytes, equal to the committed ``generated/`` tree,
and the generated files carry no absolute path and no timestamp.

Builds run in fresh interpreters with different hash seeds and working
directories, so any dependence on set/dict order, on the output location or
on the clock shows up as a byte difference.
"""

import json
import os
import re
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import GENERATED, generated_tree

REPO = Path(__file__).resolve().parents[2]
VARIANTS = ("lumped", "sphere", "box")
EXPECTED_FILES = sorted(["__init__.py"] + [f"{v}.py" for v in VARIANTS]
                        + [f"{v}{unit}.c" for v in VARIANTS for unit in ("", "_statics", "_driven", "_adjoint", "_inspect",
                                                                          "_batch")])

# two fresh builds in fresh interpreters: `make audit` and CI run these (CI's build --check is the quick form)
pytestmark = [pytest.mark.slow, pytest.mark.audit]


@pytest.fixture(scope="module")
def two_builds(fresh_build, tmp_path_factory):
    """The session's build (PYTHONHASHSEED 0) and a second one with PYTHONHASHSEED 1, elsewhere."""
    out = tmp_path_factory.mktemp("build-seed1") / "gen"
    cwd = tmp_path_factory.mktemp("cwd-seed1")
    cmd = [sys.executable, "-c", f"from cranegen.codegen.build import build; build({str(out)!r})"]
    res = subprocess.run(cmd, env=dict(os.environ, PYTHONHASHSEED="1"), cwd=cwd, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    return [fresh_build.folder, out]


def test_builds_with_different_hash_seeds_are_byte_identical(two_builds):
    a, b = (generated_tree(d) for d in two_builds)
    assert sorted(a) == EXPECTED_FILES
    assert sorted(a) == sorted(b)
    differ = [name for name in a if a[name] != b[name]]
    assert not differ, f"PYTHONHASHSEED 0 and 1 give different {differ}"


def test_fresh_build_equals_committed_generated_tree(fresh_build):
    assert sorted(generated_tree(GENERATED)) == EXPECTED_FILES
    assert not fresh_build.differ, \
        f"generated/ is stale: {fresh_build.differ} differ from a fresh build (run `cranegen build`)"


@pytest.fixture()
def check_against_the_session_build(fresh_build, monkeypatch):
    """``cranegen build --check`` compares with the session's fresh build instead of building again.

    Only the build step is replaced (by a copy of :func:`fresh_build`'s folder,
    which the test above proves equals the committed tree); the comparison,
    the JSON, the message and the exit code are the command's own.
    """
    from cranegen.codegen import build as b

    def copy_of_fresh_build(out_dir, *args, **kwargs):
        shutil.copytree(fresh_build.folder, out_dir, dirs_exist_ok=True)
        return {}

    monkeypatch.setattr(b, "build", copy_of_fresh_build)


def _build_check(capsys, *argv):
    from cranegen import cli

    code = cli.main(["build", "--check", "--json", *map(str, argv)])
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err, cap.err
    return code, json.loads(cap.out), cap.err


def test_cli_build_check_on_the_committed_tree_is_up_to_date(capsys, check_against_the_session_build):
    """The documented CI gate (generated/__init__.py, build.py): ``cranegen build --check`` exits 0."""
    import time

    t0 = time.perf_counter()
    code, result, err = _build_check(capsys)
    elapsed = time.perf_counter() - t0
    assert (code, result["up_to_date"], result["differ"]) == (0, True, []), err
    # the reported time is the build's: positive (a fresh build in a temporary folder) and within the call
    assert 0 < result["seconds"] <= elapsed


@pytest.mark.parametrize("damage", ["edited", "missing", "extra"])
def test_cli_build_check_names_what_differs(capsys, tmp_path, check_against_the_session_build, damage):
    """On a deliberately damaged copy of generated/, ``build --check -o COPY`` exits 1 naming the file."""
    copy = tmp_path / "generated"
    shutil.copytree(GENERATED, copy, ignore=shutil.ignore_patterns("__pycache__", ".*"))
    if damage == "edited":  # one byte of one function's C source
        name = "sphere.c"
        data = bytearray((copy / name).read_bytes())
        i = data.index(b"return 0;")
        data[i + len("return ")] = ord("1")
        (copy / name).write_bytes(bytes(data))
    elif damage == "missing":
        name = "box.py"
        (copy / name).unlink()
    else:
        name = "stray.py"
        (copy / name).write_text("# not generated\n")
    code, result, err = _build_check(capsys, "-o", copy)
    assert code == 1, err
    assert (result["up_to_date"], result["differ"]) == (False, [name])
    assert "out of date" in err and name in err, err


# --- no paths, no clocks -----------------------------------------------------------------

def _forbidden(build_dirs) -> list:
    words = {"/work", "/tmp", "/home", "/root", os.path.expanduser("~"), str(REPO)}
    words |= {str(d) for d in build_dirs}
    host = socket.gethostname()
    if len(host) >= 6:
        words.add(host)
    return sorted(w.encode() for w in words if w and w != "/")


TIMESTAMP = re.compile(
    rb"(?<![0-9])(19|20)[0-9]{2}-[01][0-9]-[0-3][0-9](?![0-9])"  # ISO date
    rb"|(?<![0-9])[0-2][0-9]:[0-5][0-9]:[0-5][0-9](?![0-9])"  # clock time
    rb"|\b(Mon|Tue|Wed|Thu|Fri|Sat|Sun)\b"
    rb"|\b(Jan|Feb|Mar|Apr|May|Jun|Jul|Aug|Sep|Oct|Nov|Dec) +[0-9]{1,2}\b"
    rb"|(?i:timestamp|generated on|generated at|build date)"
)


@pytest.mark.parametrize("where", ["committed", "fresh"])
def test_generated_files_have_no_paths_or_timestamps(where, two_builds):
    directory = GENERATED if where == "committed" else two_builds[1]
    forbidden = _forbidden(two_builds)
    problems = []
    for name, data in generated_tree(directory).items():
        for word in forbidden:
            if word in data:
                i = data.index(word)
                problems.append(f"{name}: path {word.decode()!r} in ...{data[max(0, i - 40):i + 60]!r}")
        for m in TIMESTAMP.finditer(data):
            problems.append(f"{name}: timestamp-like {m.group(0)!r} in ...{data[max(0, m.start() - 40):m.end() + 40]!r}")
    assert not problems, "\n".join(problems[:20])


def test_banner_names_tool_versions_only():
    import casadi
    import sympy

    from cranegen import __version__

    banner = (f"Generated by cranegen {__version__} with SymPy {sympy.__version__} and CasADi "
              f"{casadi.__version__}; model and generator are the only inputs.")
    for v in VARIANTS:
        assert banner in (GENERATED / f"{v}.c").read_text()[:400]
        assert banner in (GENERATED / f"{v}.py").read_text()[:400]
