"""Two builds give identical bytes, equal to the committed ``generated/`` tree,
and the generated files carry no absolute path and no timestamp.

Builds run in fresh interpreters with different hash seeds and working
directories, so any dependence on set/dict order, on the output location or
on the clock shows up as a byte difference.
"""

import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
GENERATED = REPO / "generated"
VARIANTS = ("lumped", "sphere", "box")
EXPECTED_FILES = sorted(["__init__.py"] + [f"{v}.{ext}" for v in VARIANTS for ext in ("c", "casadi", "py")])

pytestmark = pytest.mark.slow


def _files(directory: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def two_builds(tmp_path_factory):
    """Build into two fresh directories at once, PYTHONHASHSEED 0 and 1."""
    procs = []
    for seed in ("0", "1"):
        out = tmp_path_factory.mktemp(f"build-seed{seed}")
        cwd = tmp_path_factory.mktemp(f"cwd-seed{seed}")
        env = dict(os.environ, PYTHONHASHSEED=seed)
        cmd = [sys.executable, "-c", f"from cranegen.codegen.build import build; build({str(out / 'gen')!r})"]
        procs.append((out / "gen", subprocess.Popen(cmd, env=env, cwd=cwd, text=True,
                                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE)))
    dirs = []
    for out, proc in procs:
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err[-3000:]
        dirs.append(out)
    return dirs


def test_builds_with_different_hash_seeds_are_byte_identical(two_builds):
    a, b = (_files(d) for d in two_builds)
    assert sorted(a) == EXPECTED_FILES
    assert sorted(a) == sorted(b)
    differ = [name for name in a if a[name] != b[name]]
    assert not differ, f"PYTHONHASHSEED 0 and 1 give different {differ}"


def test_fresh_build_equals_committed_generated_tree(two_builds):
    fresh = _files(two_builds[0])
    committed = {k: v for k, v in _files(GENERATED).items() if not k.startswith(".")}
    assert sorted(committed) == sorted(fresh)
    stale = [name for name in fresh if fresh[name] != committed[name]]
    assert not stale, f"generated/ is stale: {stale} differ from a fresh build (run `cranegen build`)"


def test_build_check_reports_nothing():
    from cranegen.codegen.build import check

    assert check() == []


def test_cli_build_check_exits_zero():
    """The documented CI gate (generated/__init__.py, build.py): ``cranegen build --check``."""
    res = subprocess.run([sys.executable, "-m", "cranegen", "build", "--check"], capture_output=True, text=True,
                         cwd=REPO, timeout=600)
    assert res.returncode == 0, (res.stdout[-2000:], res.stderr[-2000:])


# --- no paths, no clocks -----------------------------------------------------------------

def _decoded_casadi(text: str) -> bytes:
    """CasADi's text serialization writes each byte as two letters 'a'+nibble,
    low nibble first; decode it so embedded strings can be searched."""
    s = text.strip()
    assert re.fullmatch(r"[a-p]*", s) and len(s) % 2 == 0
    return bytes((ord(s[i + 1]) - 97) * 16 + (ord(s[i]) - 97) for i in range(0, len(s), 2))


def _searchable(directory: Path) -> dict:
    out = {}
    for name, data in _files(directory).items():
        if name.endswith(".casadi"):
            decoded = _decoded_casadi(data.decode("ascii"))
            variant = name[: -len(".casadi")]
            assert b"SXFunction" in decoded and f"{variant}_mass_matrix".encode() in decoded, "decoding failed"
            out[name] = decoded
        else:
            out[name] = data
    return out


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
    for name, data in _searchable(directory).items():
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
