"""The layers point one way: model ← codegen ← generated ← engine ← study ← cli; the study's rooms too.

Every ``.py`` file under ``cranegen/`` and ``generated/`` (the package
``cranegen.generated``) is read with :mod:`ast`; every import in it — at
module level and inside functions, relative ones resolved to absolute names,
and ``importlib.import_module`` with a literal (prefix of a) name — is an
edge from the importing module's layer to the imported module's.  An edge
that points up, from a lower layer to a higher one, fails the test, as does
an engine or study module that imports SymPy, the model (``cranegen.model``)
or the code generator (``cranegen.codegen``): the generated module is the one
contract between them.  The few deliberate exceptions are listed, with their
reason, in :data:`ALLOWED`.  Inside the study, every module sits in a room
(``cranegen.study.<room>``) and a room imports only the rooms of :data:`ROOMS`
it builds on.

The checker is a handful of plain functions below; the ``test_checker_*``
tests run it on small synthetic trees, so a checker that sees nothing cannot
pass the direction tests by accident.
"""

from __future__ import annotations

import ast
import fnmatch
import json
import os
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

#: source folder → the package it is imported as
PACKAGE_DIRS = {"cranegen": "cranegen", "generated": "cranegen.generated"}

#: bottom to top; a module may import its own layer and the layers below it
LAYERS = ("shared", "model", "codegen", "generated", "engine", "study", "cli")

#: ``cranegen.<first component>`` → layer.  ``cranegen`` itself (the package
#: ``__init__``: the version), ``cranegen.errors`` and ``cranegen.files`` are the
#: shared bottom modules anyone may import; they import only each other.
LAYER_OF = {
    "errors": "shared",
    "files": "shared",
    "model": "model",
    "codegen": "codegen",
    "generated": "generated",
    "engine": "engine",
    "study": "study",
    "cli": "cli",
    "packages": "cli",
    "__main__": "cli",
}

#: the study's rooms (``cranegen.study.<room>``) → the rooms each may import besides itself.
#: ``cycle`` (one run: machine, scenario, simulation, indicators, results, drive profiles, the step
#: study) is the floor; ``sweep`` runs many cycles; ``calibration`` fits the cycle to the paper's
#: lumped numbers on sweeps; ``paper`` (report, tables, figures) prints that fit beside its tables;
#: ``robustness`` re-runs the calibration's equally good fits; ``antisway`` only cycles;
#: ``view`` (animations, scenes and figures of run folders) reads what ``cycle`` writes.
#: ``sensitivity`` (Sobol indices) samples the robustness study's assumed parameters.
ROOMS = {
    "cycle": (),
    "sweep": ("cycle",),
    "calibration": ("cycle", "sweep"),
    "paper": ("cycle", "calibration"),
    "robustness": ("cycle", "sweep", "calibration"),
    "modelform": ("cycle", "sweep", "calibration"),
    "antisway": ("cycle",),
    "view": ("cycle",),
    "sensitivity": ("cycle", "sweep", "calibration", "robustness"),
    "fmu": (),  # reads the generated module and the engine only
    "stability": ("cycle",),
}

#: layers that run the generated code and must not reach back past it
READS_ONLY_GENERATED = ("engine", "study")
#: what those layers may not import: SymPy (directly), the model, the generator
FORBIDDEN_BELOW_GENERATED = ("sympy", "cranegen.model", "cranegen.codegen")


@dataclass(frozen=True)
class Allowance:
    """One deliberate exception: ``importer`` (a module name or glob) may import
    ``target`` (a module name or glob), only inside a function if ``lazy_only``,
    in at most ``max_uses`` import statements if given."""

    importer: str
    target: str
    reason: str
    lazy_only: bool = False
    max_uses: int | None = None


ALLOWED = (
    # (a) The last line of every generated module, `_bind_module(globals())`, binds
    #     its functions (compiled library or CasADi fallback) through the engine's
    #     loader: the one upward edge of the generated contract.
    Allowance("cranegen.generated.*", "cranegen.engine.variant",
              "a generated module binds its functions through cranegen.engine.variant"),
    # (b) Without a C compiler the engine evaluates with CasADi and regenerates
    #     CasADi's serialized functions from the model.  One lazy import, inside a
    #     function, so that a normal run never loads the generator (nor SymPy).
    Allowance("cranegen.engine.backends", "cranegen.codegen*",
              "the no-C-compiler fallback regenerates CasADi's serialized functions",
              lazy_only=True, max_uses=1),
    # (c) `cranegen.load(path)` is the package's front door for scripts: it may build a
    #     model file and import the result, so it delegates, lazily, to cranegen.packages
    #     (which sits with the command line, above every layer).
    Allowance("cranegen", "cranegen.packages",
              "cranegen.load() delegates to cranegen.packages", lazy_only=True, max_uses=1),
)


@dataclass(frozen=True)
class Import:
    """One imported module name, where it is imported and from where."""

    path: str  # file, relative to the scanned root, with / separators
    line: int
    statement: str  # the import as written
    importer: str  # absolute module name of the file
    target: str  # absolute module name imported
    in_function: bool


# --- the checker -----------------------------------------------------------------------------

def module_name(root: Path, path: Path) -> str:
    """Absolute module name of the file ``path`` under ``root`` (see :data:`PACKAGE_DIRS`)."""
    rel = path.relative_to(root)
    parts = list(rel.with_suffix("").parts)
    parts[0] = PACKAGE_DIRS[parts[0]]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def source_files(root: Path) -> list[Path]:
    """Every ``.py`` file of the scanned folders under ``root``, in a fixed order."""
    files = []
    for folder in PACKAGE_DIRS:
        if (root / folder).is_dir():
            files += [p for p in (root / folder).rglob("*.py") if "__pycache__" not in p.parts]
    return sorted(files)


def _resolve_relative(importer: str, is_package: bool, module: str | None, level: int) -> str:
    """``from <level dots><module> import ...`` in ``importer`` → absolute package name."""
    if level == 0:
        return module or ""
    package = importer.split(".") if is_package else importer.split(".")[:-1]
    if level - 1 > len(package) - 1:
        raise ValueError(f"relative import beyond the top-level package in {importer}")
    base = package[: len(package) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def _literal_prefix(node: ast.expr) -> str | None:
    """The module name, or the known leading part of it, of an ``import_module`` argument."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr):  # f"cranegen.generated.{variant}" → cranegen.generated
        head = ""
        for part in node.values:
            if not (isinstance(part, ast.Constant) and isinstance(part.value, str)):
                break
            head += part.value
        head = head.rpartition(".")[0] if "." in head else ""
        return head or None
    return None


def read_imports(root: Path, path: Path, known: set[str]) -> list[Import]:
    """Every import of one file; ``from P import n`` counts as ``P.n`` when that is a module."""
    importer = module_name(root, path)
    is_package = path.name == "__init__.py"
    text = path.read_text(encoding="utf-8")
    tree = ast.parse(text, filename=str(path))
    rel = path.relative_to(root).as_posix()
    found: list[Import] = []

    def add(node, target, in_function):
        statement = ast.get_source_segment(text, node) or ast.unparse(node)
        imp = Import(rel, node.lineno, " ".join(statement.split()), importer, target, in_function)
        if imp not in found:  # `from .m import a, b` is one edge
            found.append(imp)

    def visit(node, in_function):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(node, alias.name, in_function)
        elif isinstance(node, ast.ImportFrom):
            base = _resolve_relative(importer, is_package, node.module, node.level)
            for alias in node.names:
                sub = f"{base}.{alias.name}" if base else alias.name
                add(node, sub if sub in known else base, in_function)
        elif (isinstance(node, ast.Call) and node.args
              and (isinstance(node.func, ast.Attribute) and node.func.attr == "import_module"
                   or isinstance(node.func, ast.Name) and node.func.id in ("import_module", "__import__"))):
            name = _literal_prefix(node.args[0])
            if name and not name.startswith("."):
                add(node, name, in_function)
        inner = in_function or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        for child in ast.iter_child_nodes(node):
            visit(child, inner)

    visit(tree, False)
    return found


def layer_of(module: str) -> str | None:
    """The layer of a ``cranegen`` module; ``None`` for third-party ones, ``"?"`` if unassigned."""
    parts = module.split(".")
    if parts[0] != "cranegen":
        return None
    if len(parts) == 1:
        return "shared"  # the package __init__: the version
    return LAYER_OF.get(parts[1], "?")


def _matches(module: str, pattern: str) -> bool:
    return fnmatch.fnmatchcase(module, pattern)


def _is_under(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def room_of(module: str) -> str | None:
    """The room of a ``cranegen.study`` module (``"?"`` if it is in none); ``None`` outside the study."""
    parts = module.split(".")
    if parts[:2] != ["cranegen", "study"]:
        return None
    if len(parts) == 2:
        return ""  # the study package itself: it holds no code
    return parts[2] if parts[2] in ROOMS else "?"


def scan(root: Path) -> list[Import]:
    """All imports of every scanned file under ``root``."""
    files = source_files(root)
    known = {module_name(root, p) for p in files}
    return [imp for p in files for imp in read_imports(root, p, known)]


def violations(root: Path, allowed=ALLOWED) -> list[tuple[str, str]]:
    """``(kind, message)`` for every import that breaks the layering.

    ``kind`` is ``"unassigned"`` (a module in no layer, or a study module in
    no room), ``"upward"`` (a lower layer imports a higher one), ``"reach-back"``
    (the engine or the study imports SymPy, the model or the generator) or
    ``"room"`` (a study room imports a room it does not build on, see :data:`ROOMS`).
    """
    out: list[tuple[str, str]] = []
    for path in source_files(root):
        module = module_name(root, path)
        rel = path.relative_to(root).as_posix()
        if layer_of(module) == "?":
            out.append(("unassigned", f"{rel}: module {module} is in no layer "
                                      f"(add cranegen.{module.split('.')[1]} to LAYER_OF in tests/test_layers.py)"))
        elif room_of(module) == "?":
            out.append(("unassigned", f"{rel}: study module {module} is in no room "
                                      f"(put it in one of {', '.join(ROOMS)}, or add a room to ROOMS in "
                                      f"tests/test_layers.py)"))
    uses = {a: 0 for a in allowed}
    for imp in scan(root):
        src, dst = layer_of(imp.importer), layer_of(imp.target)
        where = f"{imp.path}:{imp.line}: `{imp.statement}`"
        src_room, dst_room = room_of(imp.importer), room_of(imp.target)
        if src_room and dst_room and src_room != "?" and dst_room != "?" and dst_room != src_room \
                and dst_room not in ROOMS[src_room]:
            out.append(("room", f"{where} — study room '{src_room}' ({imp.importer}) imports room '{dst_room}' "
                                f"({imp.target}); '{src_room}' builds on {', '.join(ROOMS[src_room]) or 'no other room'}"))
            continue
        if dst == "?":
            out.append(("unassigned", f"{where} imports {imp.target}, which is in no layer"))
            continue
        if src in (None, "?"):
            continue
        upward = dst is not None and LAYERS.index(dst) > LAYERS.index(src)
        reach_back = src in READS_ONLY_GENERATED and any(_is_under(imp.target, f) for f in FORBIDDEN_BELOW_GENERATED)
        if not (upward or reach_back):
            continue
        allowance = next((a for a in allowed if _matches(imp.importer, a.importer) and _matches(imp.target, a.target)
                          and (imp.in_function or not a.lazy_only)), None)
        if allowance is not None:
            uses[allowance] += 1
            if allowance.max_uses is None or uses[allowance] <= allowance.max_uses:
                continue
            why = f" (the allowance for {allowance.importer} → {allowance.target} covers {allowance.max_uses} import)"
        else:
            why = ""
        if upward:
            out.append(("upward", f"{where} — layer '{src}' ({imp.importer}) imports the higher layer "
                                  f"'{dst}' ({imp.target}){why}"))
        else:
            what = "sympy" if _is_under(imp.target, "sympy") else f"layer '{dst}' ({imp.target})"
            out.append(("reach-back", f"{where} — layer '{src}' ({imp.importer}) imports {what}; the engine "
                                      f"and the study read only the generated module{why}"))
    return out


def _report(found, kinds) -> str:
    lines = [message for kind, message in found if kind in kinds]
    return f"{len(lines)} import(s) against the layering model ← codegen ← generated ← engine ← study ← cli:\n  " \
           + "\n  ".join(lines)


# --- the real tree ---------------------------------------------------------------------------

def test_scan_reads_the_real_tree():
    """The checker sees the tree it guards (else the tests below would pass on nothing)."""
    imports = scan(REPO)
    importers = {imp.importer for imp in imports}
    for module in ("cranegen.cli", "cranegen.engine.variant", "cranegen.generated.lumped", "cranegen.codegen.build"):
        assert module in importers, f"no import read from {module}"
    assert any(imp.importer == "cranegen.generated.lumped" and imp.target == "cranegen.engine.variant"
               for imp in imports), "the generated module's binding import was not seen"


def test_every_module_is_in_a_layer():
    found = violations(REPO)
    assert not [m for k, m in found if k == "unassigned"], _report(found, {"unassigned"})


def test_imports_point_down_the_layers():
    found = violations(REPO)
    assert not [m for k, m in found if k == "upward"], _report(found, {"upward"})


def test_engine_and_study_read_only_the_generated_module():
    found = violations(REPO)
    assert not [m for k, m in found if k == "reach-back"], _report(found, {"reach-back"})


def test_study_rooms_import_only_the_rooms_they_build_on():
    found = violations(REPO)
    assert not [m for k, m in found if k == "room"], _report(found, {"room"})


def test_every_study_room_exists():
    """Each room of :data:`ROOMS` is a package of the real tree (a renamed room fails here, not silently)."""
    for room in ROOMS:
        assert (REPO / "cranegen" / "study" / room / "__init__.py").is_file(), room


@pytest.mark.slow
def test_simulate_imports_no_sympy(tmp_path):
    """A whole ``cranegen simulate`` loads neither SymPy nor the model nor the generator."""
    code = textwrap.dedent(f"""
        import json, sys
        from cranegen.cli import main
        rc = main(["simulate", "lumped", "-q", "-o", {str(tmp_path / "run")!r}])
        loaded = sorted(m for m in sys.modules if m.split(".")[0] == "sympy"
                        or m.startswith(("cranegen.model", "cranegen.codegen")))
        print(json.dumps({{"rc": rc, "loaded": loaded}}))
    """)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path, env=dict(os.environ))
    assert res.returncode == 0, res.stderr[-3000:]
    result = json.loads(res.stdout.strip().splitlines()[-1])
    assert result["rc"] == 0, res.stderr[-3000:]
    assert result["loaded"] == [], f"`cranegen simulate` loaded {result['loaded']}"


# --- the checker itself, on synthetic trees ---------------------------------------------------

def _tree(root: Path, files: dict[str, str]) -> Path:
    """A fake source tree: the packages' ``__init__.py`` files plus ``files``."""
    base = {f"cranegen/{p}/__init__.py": "" for p in ("model", "codegen", "engine", "study", *(f"study/{r}" for r in ROOMS))}
    base |= {"cranegen/__init__.py": "__version__ = '0'\n", "cranegen/errors.py": "", "generated/__init__.py": "",
             "cranegen/engine/variant.py": "", "cranegen/engine/integrate.py": "", "cranegen/model/elements.py": "",
             "cranegen/codegen/build.py": "", "cranegen/cli.py": ""}
    for name, text in (base | files).items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return root


def test_checker_reports_a_back_edge(tmp_path):
    root = _tree(tmp_path, {"cranegen/model/x.py": "import math\n\nfrom ..engine import variant\n"})
    found = violations(root)
    assert [k for k, _ in found] == ["upward"], found
    message = found[0][1]
    for fragment in ("cranegen/model/x.py:3", "`from ..engine import variant`", "layer 'model' (cranegen.model.x)",
                     "higher layer 'engine' (cranegen.engine.variant)"):
        assert fragment in message, message
    assert "cranegen/model/x.py:3" in _report(found, {"upward"})


def test_checker_accepts_a_clean_tree(tmp_path):
    root = _tree(tmp_path, {
        "cranegen/model/x.py": "from . import model\nfrom ..errors import UserError\nimport cranegen\n",
        "cranegen/codegen/emit.py": "import sympy\nfrom ..model.elements import x\nfrom .. import __version__\n",
        "generated/lumped.py": "import casadi\nfrom cranegen.engine.variant import bind_module\n",
        "cranegen/engine/integrate.py": "import importlib\nfrom .variant import y\n"
                                        "def load(v):\n    return importlib.import_module(f'cranegen.generated.{v}')\n",
        "cranegen/engine/backends.py": "def fallback():\n    from ..codegen import build\n",
        "cranegen/study/paper/report.py": "from ...engine.integrate import simulate\nfrom ...errors import E\n"
                                          "from ..cycle.simulation import s\nfrom ..calibration import targets\n",
        "cranegen/study/cycle/simulation.py": "from . import indicators\n",
        "cranegen/cli.py": "def f():\n    from .model.elements import m\n    from .codegen import build\n",
        "cranegen/__main__.py": "from .cli import main\n",
    })
    assert violations(root) == []


@pytest.mark.parametrize("files, kind, fragments", [
    pytest.param({"cranegen/errors.py": "from .model import elements\n"}, "upward",
                 ["cranegen/errors.py:1", "layer 'shared' (cranegen.errors)", "'model' (cranegen.model.elements)"],
                 id="shared module imports a layer"),
    pytest.param({"cranegen/model/x.py": "from cranegen import engine\n"}, "upward",
                 ["cranegen/model/x.py:1", "'engine' (cranegen.engine)"], id="from package import subpackage"),
    pytest.param({"cranegen/engine/integrate.py": "import numpy\n\n\ndef run():\n    from ..study.cycle.scenario import s\n"},
                 "upward", ["cranegen/engine/integrate.py:5", "layer 'engine'", "'study' (cranegen.study.cycle.scenario)"],
                 id="lazy import inside a function"),
    pytest.param({"cranegen/codegen/build.py": "import importlib\n"
                                               "m = importlib.import_module(f'cranegen.engine.{1}')\n"},
                 "upward", ["cranegen/codegen/build.py:2", "'engine' (cranegen.engine)"], id="import_module"),
    pytest.param({"generated/lumped.py": "from cranegen.engine.integrate import simulate\n"}, "upward",
                 ["generated/lumped.py:1", "layer 'generated' (cranegen.generated.lumped)", "'engine'"],
                 id="generated imports more than the binder"),
    pytest.param({"cranegen/study/paper/figures.py": "import sympy.printing\n"}, "reach-back",
                 ["cranegen/study/paper/figures.py:1", "imports sympy"], id="study imports sympy"),
    pytest.param({"cranegen/study/cycle/simulation.py": "def f():\n    from ..paper.figures import p\n"}, "room",
                 ["cranegen/study/cycle/simulation.py:2", "room 'cycle'", "imports room 'paper'",
                  "builds on no other room"], id="cycle imports a room above it"),
    pytest.param({"cranegen/study/antisway/optimize.py": "from ..sweep.run import r\n"}, "room",
                 ["cranegen/study/antisway/optimize.py:1", "room 'antisway'", "room 'sweep'"],
                 id="room imports a room it does not build on"),
    pytest.param({"cranegen/study/loose.py": "from .cycle import machine\n"}, "unassigned",
                 ["cranegen/study/loose.py: study module cranegen.study.loose is in no room"],
                 id="study module outside the rooms"),
    pytest.param({"cranegen/engine/statics.py": "def f():\n    from cranegen.model.elements import VARIANTS\n"},
                 "reach-back", ["cranegen/engine/statics.py:2", "layer 'model' (cranegen.model.elements)"],
                 id="engine imports the model"),
    pytest.param({"cranegen/engine/backends.py": "from ..codegen import build\n"}, "reach-back",
                 ["cranegen/engine/backends.py:1", "layer 'codegen' (cranegen.codegen.build)"],
                 id="fallback import at module level"),
    pytest.param({"cranegen/engine/backends.py": "def f():\n    from ..codegen import build\n"
                                                 "def g():\n    from ..codegen import emit\n"},
                 "reach-back", ["cranegen/engine/backends.py:4", "covers 1 import"], id="second lazy fallback import"),
    pytest.param({"cranegen/study/cycle/x.py": "from ...cli import main\n"}, "upward",
                 ["'study'", "'cli' (cranegen.cli)"], id="study imports the command line"),
    pytest.param({"cranegen/runtime.py": "from .errors import E\n"}, "unassigned",
                 ["cranegen/runtime.py: module cranegen.runtime is in no layer"], id="module in no layer"),
])
def test_checker_flags(tmp_path, files, kind, fragments):
    found = violations(_tree(tmp_path, files))
    assert [k for k, _ in found] == [kind], found
    for fragment in fragments:
        assert fragment in found[0][1], found[0][1]
