"""The compiled generated modules: geometry of the initial pose, structure of
the block system, the two evaluation backends, and the compile cache.

docs/spec.md §1 and §5; ``cranegen.engine.compiler`` and ``cranegen.engine.variant``.
"""

import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from conftest import VARIANTS, elementary, generated, random_states, rel_err, warm_cache

REPO = Path(__file__).resolve().parents[2]
GENERATED = REPO / "generated"


@pytest.fixture(params=VARIANTS)
def mod(request):
    return generated(request.param)


def _index(mod, *names):
    return [mod.COORDINATES.index(c) for c in names]


# --- the tree is the spec's table ---------------------------------------------

def _tr(x, y, z):
    return elementary("Tx", x) @ elementary("Ty", y) @ elementary("Tz", z)


def _rot(axis, deg):
    return elementary(f"R{axis}", math.radians(deg))


# docs/spec.md §1: body -> (parent, B, joint kind, coordinate)
SPEC_TREE = {
    "column": ("base", _tr(0, 0, 1.50), "Rz", "psi1"),
    "boom1": ("column", _tr(0.35, 0, 1.56) @ _rot("x", 90), "Rz", "psi2"),
    "boom2": ("boom1", _tr(2.45, 0, 0), "Rz", "psi3"),
    "telescope": ("boom2", _tr(0.17, 0, 0) @ _rot("y", 90), "Tz", "z4"),
    "cyl1_barrel": ("column", _tr(0.30, 0, 0.20) @ _rot("x", 90), "Rz", "psi5"),
    "cyl1_rod": ("cyl1_barrel", _rot("y", 90), "Tz", "z6"),
    "cyl2_barrel": ("boom1", _tr(1.601, -0.150, 0), "Rz", "psi7"),
    "cyl2_rod": ("cyl2_barrel", _rot("y", 90), "Tz", "z8"),
}

SPEC_POINTS = {
    "hook": ("telescope", (0, 0, 2.25)),
    "cyl1_rod_end": ("cyl1_rod", (0, 0, 1.00)),
    "cyl1_bracket": ("boom1", (0.605, -0.779, 0)),
    "cyl2_rod_end": ("cyl2_rod", (0, 0, 1.00)),
    "cyl2_bracket": ("boom2", (1.720, -0.150, 0)),
}


@pytest.mark.parametrize("variant", VARIANTS)
def test_tree_matches_spec_table(variant, reference):
    desc = reference(variant).desc
    bodies = {b["name"]: b for b in desc["bodies"]}
    base = bodies["base"]
    assert base["parent"] == "world" and np.array_equal(base["B"], np.eye(4))
    assert [(j["kind"], j["coordinate"]) for j in base["joints"]] == list(
        zip(("Tx", "Ty", "Tz", "Rz", "Ry", "Rx"), ("base_x", "base_y", "base_z", "base_psi", "base_theta", "base_phi")))
    # the calibrated crane's column foot stands hang_depth − 0.115 m up, so the load starts at the paper's
    # 0.75 m whatever the hang depth: docs/spec.md §1's 1.50 m at the spec's 1.615 m
    shift = _hang_shift(variant)
    for name, (parent, B, kind, coord) in SPEC_TREE.items():
        if name == "column":
            B = _tr(0, 0, 1.50 + shift)
        b = bodies[name]
        assert b["parent"] == parent, name
        np.testing.assert_allclose(b["B"], np.array(ca.DM(B)), rtol=0, atol=1e-15, err_msg=name)
        assert [(j["kind"], j["coordinate"]) for j in b["joints"]] == [(kind, coord)], name
    points = {p["name"]: p for p in desc["points"]}
    for name, (body, pos) in SPEC_POINTS.items():
        assert points[name]["body"] == body and points[name]["position"] == list(pos), name
    assert [(c["point_a"], c["point_b"], c["frame"], c["components"]) for c in desc["cut_joints"]] == [
        ("cyl1_rod_end", "cyl1_bracket", "column", [0, 2]), ("cyl2_rod_end", "cyl2_bracket", "boom1", [0, 1])]


# --- the initial pose ------------------------------------------------------------

def _close_loops(mod):
    """Newton on Φ_cut(ψ2, ψ3, ψ5, ψ7) = 0, everything else at INITIAL_GUESS."""
    n = len(mod.COORDINATES)
    passive = _index(mod, "psi2", "psi3", "psi5", "psi7")
    ncut = 4
    q = np.array(mod.INITIAL_GUESS, dtype=float)
    zero = np.zeros(n)
    for _ in range(20):
        Phi, _ = mod.constraints(q, zero, 0.0)
        if np.max(np.abs(Phi[:ncut])) < 1e-13:
            break
        _, _, C, _ = mod.dynamics(q, zero, 0.0)
        q[passive] -= np.linalg.solve(C[:ncut][:, passive], Phi[:ncut])
    return q, passive


def test_cut_joint_loops_close_at_spec_initial_values(mod):
    assert mod.CONSTRAINTS[:4] == ("loop1_x", "loop1_z", "loop2_x", "loop2_y")
    q0 = np.array(mod.INITIAL_GUESS, dtype=float)
    q, passive = _close_loops(mod)
    Phi, _ = mod.constraints(q, np.zeros_like(q), 0.0)
    assert np.max(np.abs(Phi[:4])) < 1e-9
    moved = np.degrees(np.abs(q[passive] - q0[passive]))
    assert np.all(moved <= 0.1), dict(zip(("psi2", "psi3", "psi5", "psi7"), moved))
    # the driven coordinates sit on their references at t = 0
    assert np.max(np.abs(Phi[4:])) == 0.0


@pytest.mark.parametrize("drive, stroke, coordinate, change_deg", [
    ("z6", 0.68, "psi2", 20.0),  # cylinder 1 0.38 -> 0.68 m raises boom 1 by 20.0°
    ("z8", 0.42, "psi3", -50.0),  # cylinder 2 1.12 -> 0.42 m folds boom 2 down by 50.0°
])
def test_single_drive_strokes_move_the_booms_as_the_spec_says(drive, stroke, coordinate, change_deg):
    """docs/spec.md §1: moving each drive alone from the initial pose (to the spec's 0.1°)."""
    mod = generated("lumped")
    q0, passive = _close_loops(mod)
    q = q0.copy()
    q[mod.COORDINATES.index(drive)] = stroke
    zero = np.zeros_like(q)
    for _ in range(30):
        Phi, _ = mod.constraints(q, zero, 0.0)
        if np.max(np.abs(Phi[:4])) < 1e-13:
            break
        _, _, C, _ = mod.dynamics(q, zero, 0.0)
        q[passive] -= np.linalg.solve(C[:4][:, passive], Phi[:4])
    assert np.max(np.abs(Phi[:4])) < 1e-12
    k = mod.COORDINATES.index(coordinate)
    assert math.degrees(q[k] - q0[k]) == pytest.approx(change_deg, abs=0.05)
    other = {"psi2": "psi3", "psi3": "psi2"}[coordinate]
    j = mod.COORDINATES.index(other)
    assert abs(q[j] - q0[j]) < 1e-12, "the other boom does not move"


def test_cut_joint_rows_are_in_plane_point_differences(mod, reference):
    """Φ_loop1 = (x, z) of rod end − bracket in column components, Φ_loop2 =
    (x, y) in boom-1 components; the third component vanishes identically
    (parallel axes), and the four rows are independent."""
    ref = reference(mod.VARIANT)
    for q, qd, t in random_states(mod, 6, 11):
        Phi, _ = mod.constraints(q, qd, t)
        d1 = ref.point_in("cyl1_rod_end", "column", q) - ref.point_in("cyl1_bracket", "column", q)
        d2 = ref.point_in("cyl2_rod_end", "boom1", q) - ref.point_in("cyl2_bracket", "boom1", q)
        np.testing.assert_allclose(Phi[:4], [d1[0], d1[2], d2[0], d2[1]], rtol=0, atol=1e-12)
        assert abs(d1[1]) < 1e-12 and abs(d2[2]) < 1e-12
        _, _, C, _ = mod.dynamics(q, qd, t)
        s = np.linalg.svd(C[:4], compute_uv=False)
        assert s[-1] > 1e-3 * s[0], s


def test_hook_at_spec_position(mod, reference):
    """docs/spec.md §1: at the initial joint values the hook is at (0, 5.797, 2.365) m — raised by the
    calibrated hang depth's excess over the spec's 1.615 m, with the column's mount."""
    ref = reference(mod.VARIANT)
    for q in (np.array(mod.INITIAL_GUESS, dtype=float), _close_loops(mod)[0]):
        hook = ref.point("hook", q)
        np.testing.assert_allclose(hook, [0.0, 5.797, 2.365 + _hang_shift(mod.VARIANT)], rtol=0, atol=1e-3)


def _hang_shift(variant: str) -> float:
    """How far the default machine's column mount (and so the hook) stands above the spec's: D − 1.615 m."""
    import importlib

    params = importlib.import_module(f"cranegen.generated.{variant}").PARAMETERS
    return float(params["hang_depth"][0]) - 1.615 if "hang_depth" in params else 0.0


# --- structure of the block system ------------------------------------------------

def test_mass_matrix_block_diagonal(mod):
    ncr = len(mod.CRANE_COORDINATES)
    assert mod.COORDINATES[:ncr] == mod.CRANE_COORDINATES and ncr == 14
    assert len(mod.LOAD_COORDINATES) == (3 if mod.VARIANT == "lumped" else 6)
    for q, _, _ in random_states(mod, 5, 12):
        M = mod.mass_matrix(q)
        assert np.all(M[:ncr, ncr:] == 0.0) and np.all(M[ncr:, :ncr] == 0.0)
        assert np.max(np.abs(M[ncr:, ncr:])) > 0 and np.max(np.abs(M[:ncr, :ncr])) > 0
    if mod.VARIANT == "lumped":
        m = mod.PARAMETERS["load_mass"][0]
        assert np.array_equal(M[ncr:, ncr:], m * np.eye(3))


def test_drive_rows_of_C_are_unit_rows(mod):
    n = len(mod.COORDINATES)
    ncr = len(mod.CRANE_COORDINATES)
    assert [mod.DRIVES[d][0] for d in ("d1", "d2", "d3", "d4")] == ["psi1", "z6", "z8", "z4"]
    for q, qd, t in random_states(mod, 5, 13):
        _, _, C, _ = mod.dynamics(q, qd, t)
        assert C.shape == (8, n)
        for k, name in enumerate(("d1", "d2", "d3", "d4")):
            row = np.zeros(n)
            row[mod.DRIVES[name][1]] = 1.0
            assert np.array_equal(C[4 + k], row), name
        assert np.all(C[:4, ncr:] == 0.0), "the cut joints do not involve the load"
        assert np.all(C[:4, :6] == 0.0), "nor the base: both loops close inside the crane"


def test_accelerations_solve_the_block_system(mod):
    """The structured Cholesky/Schur solve equals a dense solve of
    [M Cᵀ; C 0][q̈; λ] = [f; d]."""
    n = len(mod.COORDINATES)
    for q, qd, t in random_states(mod, 8, 14):
        M, f, C, d = mod.dynamics(q, qd, t)
        qdd, lam_j, lam_d = mod.accelerations(q, qd, t)
        K = np.block([[M, C.T], [C, np.zeros((8, 8))]])
        x = np.linalg.solve(K, np.concatenate([f, d]))
        assert rel_err(qdd, x[:n]) <= 1e-8
        assert rel_err(np.concatenate([lam_j, lam_d]), x[n:]) <= 1e-8
        # and the equations themselves, on their own scales
        assert np.max(np.abs(M @ qdd + C.T @ np.concatenate([lam_j, lam_d]) - f)) <= 1e-9 * np.max(np.abs(f))
        assert np.max(np.abs(C @ qdd - d)) <= 1e-9 * max(1.0, np.max(np.abs(d)))


# --- the two backends ---------------------------------------------------------------

# a minutes-long cross-check under load: `make audit` (CI runs it too), so `make test` stays within 3 min
@pytest.mark.audit
@pytest.mark.slow
def test_c_backend_equals_serialized_casadi_functions(mod, tmp_path, monkeypatch):
    """The no-compiler fallback regenerates CasADi's serialized functions into the cache; they equal the C."""
    from cranegen.engine.backends import CasadiBackend, serialized_cache_path

    v = mod.VARIANT
    mod.mass_matrix(np.array(mod.INITIAL_GUESS))
    assert mod.compiled.backend.name == "c"
    # The adjoint unit (one per variant, the same emitter) is compared on the optimiser's
    # default design model only: compiling the two others costs 30 s and checks the same code path.
    adjoint = mod.compiled.load().differentiable if v == "lumped" else None
    if adjoint is not None:
        adjoint("rhs_driven")  # compiled into the suite's cache, before it is redirected
    monkeypatch.setenv("CRANEGEN_CACHE", str(tmp_path))
    fallback = CasadiBackend.for_module(vars(mod))
    assert serialized_cache_path(vars(mod)).is_file(), "regenerated into the cache"
    vm = {f.name(): f for f in fallback.functions.values()}
    assert sorted(vm) == sorted(f"{v}_{r}" for r in mod.FUNCTIONS)
    rng = np.random.default_rng(15)
    p = mod.parameters()
    for q, qd, t in random_states(mod, 3, 15):
        x = np.concatenate([q, qd, [0.0, 0.0]])
        z = np.concatenate([q, rng.normal(0, 1e4, 8)])
        u = rng.normal(0, 1, 3 * len(mod.DRIVES))
        args = {
            "mass_matrix": (q, p), "dynamics": (q, qd, t, p), "coriolis": (q, qd, p),
            "constraints": (q, qd, t, p), "accelerations": (q, qd, t, p), "rhs": (x, t, p),
            "outputs": (x, t, p), "energy": (q, qd, p), "statics": (z, p), "drive_reference": (t, p),
            "rhs_driven": (x, u, p), "outputs_driven": (x, u, p), "mechanical_energy": (x, p),
        }
        assert set(args) == set(mod.FUNCTIONS)
        # the adjoint unit's copies are the same functions
        for role in ("rhs_driven", "mechanical_energy") if adjoint is not None else ():
            a, b = adjoint(role)(*args[role]), mod.function(role)(*args[role])
            for c, w in zip(a if isinstance(a, (list, tuple)) else [a], b if isinstance(b, (list, tuple)) else [b]):
                assert np.array_equal(np.asarray(c), np.asarray(w))
        for role, a in args.items():
            c_out = mod.function(role)(*a)
            vm_out = vm[f"{v}_{role}"](*a)
            c_out = c_out if isinstance(c_out, (list, tuple)) else [c_out]
            vm_out = vm_out if isinstance(vm_out, (list, tuple)) else [vm_out]
            for k, (c, w) in enumerate(zip(c_out, vm_out)):
                c, w = np.array(c.full()), np.array(w.full())
                assert np.all(np.isfinite(c)), (role, k)
                assert rel_err(c, w) <= 1e-12, (role, k, rel_err(c, w))


# --- the compile cache (subprocesses, fresh caches) ------------------------------------

PROBE = textwrap.dedent("""
    import numpy as np
    from cranegen.generated import lumped
    x = np.concatenate([lumped.INITIAL_GUESS, np.zeros(len(lumped.COORDINATES) + 2)])
    y = lumped.outputs(x, 0.0)  # the hot unit: what a run compiles (the inspection unit is not needed)
    assert lumped.compiled.backend.name == "c", lumped.compiled.backend.name
    print(repr(float(y.sum())))
""")


def _counting_compiler(tmp_path):
    """A $CC that logs each compile (not the --version probe), then runs the
    compiler cranegen would use anyway."""
    from cranegen.engine.compiler import find_compiler

    log = tmp_path / "compiles.log"
    cc = tmp_path / "cc-counting"
    real = find_compiler()[0]
    cc.write_text(f'#!/bin/sh\ncase "$*" in *-shared*) echo "$*" >> "{log}";; esac\nexec {real} "$@"\n')
    cc.chmod(0o755)
    return cc, log


def _env(cache, cc):
    env = dict(os.environ)
    env.update(CRANEGEN_CACHE=str(cache), CC=str(cc))
    return env


def _probe(env, timeout=300):
    return subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


def _units() -> int:
    """The C units a run of the lumped variant compiles (those holding a role a run needs)."""
    from cranegen.engine.backends import RUN_ROLES
    from cranegen.generated import lumped

    return sum(1 for roles in lumped.C_UNITS.values() if set(roles) & set(RUN_ROLES))


def _compiles(log):
    return log.read_text().count("\n") if log.exists() else 0


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["emptied", "truncated_to_half"])
def test_corrupted_cache_entry_is_rebuilt(tmp_path, damage):
    """A damaged cached library is rebuilt once, not a crash (compiled.py docstring:
    'A cached library that fails to load (truncated, corrupt) is rebuilt once')."""
    from cranegen.generated import lumped

    cache = tmp_path / "cache"
    cc, log = _counting_compiler(tmp_path)
    env = _env(cache, cc)
    # a cache that a first run has filled (what a first run compiles: test_two_processes_compile_...)
    units = len(warm_cache(cache, lumped, cc))
    assert units == _units()
    first = _probe(env)  # a warm cache compiles nothing
    assert first.returncode == 0, first.stderr
    assert _compiles(log) == 0
    # the statics unit: every run loads it, and it is the quickest to rebuild (1.4 s, the hot unit 3 s)
    (so,) = cache.glob("lumped_statics-*.so")
    size = so.stat().st_size
    with open(so, "r+b") as fh:
        fh.truncate(0 if damage == "emptied" else size // 2)
    res = _probe(env)
    assert res.returncode == 0, (f"cache entry {damage}: the import died with return code {res.returncode} "
                                 f"(negative = killed by that signal):\n{res.stderr[-3000:]}")
    assert res.stdout == first.stdout
    assert so.stat().st_size == size
    assert _compiles(log) == 1, "the damaged entry is rebuilt exactly once"
    libraries = sorted(p.name for p in cache.iterdir() if p.suffix == ".so")
    assert len(libraries) == units and so.name in libraries, list(cache.iterdir())


# a minutes-long cross-check under load: `make audit` (CI runs it too), so `make test` stays within 3 min
@pytest.mark.audit
@pytest.mark.slow
def test_two_processes_compile_into_one_empty_cache(tmp_path):
    cache = tmp_path / "cache"
    cc, log = _counting_compiler(tmp_path)
    env = _env(cache, cc)
    procs = [subprocess.Popen([sys.executable, "-c", PROBE], env=env, cwd=REPO, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(2)]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=300)
        results.append((p.returncode, out, err))
    for rc, out, err in results:
        assert rc == 0, err[-3000:]
    assert results[0][1] == results[1][1]
    assert _compiles(log) == _units(), "the second process waits for the first one's libraries"
    names = sorted(p.name for p in cache.iterdir())
    assert len([n for n in names if n.endswith(".so")]) == _units(), names
    assert not [n for n in names if n.startswith(".")], f"temporary files left behind: {names}"


# --- flags and optimisation levels ---------------------------------------------------------

def test_cache_key_holds_the_target_and_the_level(monkeypatch):
    """The optimisation level and the target CPU are part of a library's name; -O0 only for cold units."""
    from cranegen.engine import compiler as cc
    from cranegen.engine.backends import optimization_of
    from cranegen.generated import lumped

    c_file = Path(lumped.__file__).parent / "lumped_statics.c"
    flags, _target = cc.compile_flags()
    assert "-ffp-contract=off" in flags and "-O2" in flags
    assert cc.unit_flags("-O0") == tuple("-O0" if f == "-O2" else f for f in flags)
    assert cc.library_path(c_file, "-O0") != cc.library_path(c_file, "-O2")
    with pytest.raises(ValueError, match="allowed -O2, -O0"):
        cc.unit_flags("-O3")
    native = cc.library_path(c_file)
    monkeypatch.setenv("CRANEGEN_PORTABLE", "1")
    cc.compile_flags.cache_clear()
    try:
        assert cc.NATIVE not in cc.compile_flags()[0]
        if cc.NATIVE in flags:  # the compiler takes -march=native: a portable build is another library
            assert cc.library_path(c_file) != native
    finally:
        monkeypatch.delenv("CRANEGEN_PORTABLE")
        cc.compile_flags.cache_clear()
    assert optimization_of(("statics",)) == "-O0"
    assert optimization_of(("mass_matrix", "dynamics", "coriolis", "constraints", "accelerations", "energy")) == "-O0"
    for hot in (("rhs", "outputs"), ("rhs_driven", "mechanical_energy"), ("drive_reference", "rhs_driven")):
        assert optimization_of(hot) == "-O2"


@pytest.mark.slow
def test_unoptimised_unit_gives_the_same_bits(tmp_path):
    """The inspection unit at -O0 (what runs use) and at -O2 return bit-identical numbers."""
    from cranegen.engine import compiler as cc
    from cranegen.generated import lumped

    c_file = Path(lumped.__file__).parent / "lumped_inspect.c"
    libs = {level: str(cc.compile_library(c_file, optimization=level)) for level in ("-O0", "-O2")}
    p = lumped.parameters()
    for q, qd, t in random_states(lumped, 5, 77):
        got = {level: [np.asarray(v) for v in ca.external("lumped_dynamics", lib)(q, qd, t, p)]
               for level, lib in libs.items()}
        for a, b in zip(got["-O0"], got["-O2"]):
            assert np.array_equal(a, b)
