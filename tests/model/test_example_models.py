"""The example model files of ``examples/models`` build, and every load they add passes the physics audits.

* ``paper-crane-extra-loads.toml`` extends the paper's crane with a steel
  ``roll`` (a solid cylinder) and a concrete ``beam`` (a box), each lying
  horizontally on two slings from the hook;
* ``luffing-crane.toml`` is another machine: a column on a rigid base, one
  luffing boom on one hydraulic cylinder (one cut joint), two drives, three
  phases, a ``lumped`` mass on one rope and a ``crate`` on four slings.

Both files are built once per session into temporary folders with
``cranegen build --model FILE -o DIR``; the full cycles and the descriptions
go through the command line in fresh processes (the study reads the machine
of the package it is given), the statics and the free swings through the
engine in this process.  For each of the four new loads:

(a) statics: the engine's equilibrium, rechecked from the generated ``Q`` and
    ``C`` and from the description's geometry; the paper crane's base sags
    by ``W/Σk_z``, the rigid machine's rope stretches by ``W·ℓ0/EA``;
(b) the work cycle: energy balance within 1e-6 of the constraint work,
    constraint residual within 1e-8, the constraint work is the drives' work;
(c) small free swings against the analytic periods (0.5 %);
(d) MuJoCo's ``mj_fullM`` from ``cranegen describe --json`` equals the
    generated mass matrix to 1e-12.

The three loads the extension inherits (lumped, sphere, box) are the paper's
and are audited by ``test_runtime_physics.py``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cranegen.model.describe import describe
from cranegen.model.file.reader import build_model, read_model_file

# physics-grade: `make audit` and CI run these, `make test` leaves them out (pyproject markers)
pytestmark = pytest.mark.audit

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples" / "models"
FILES = {"extra": EXAMPLES / "paper-crane-extra-loads.toml", "luffing": EXAMPLES / "luffing-crane.toml"}
# the loads each example adds (the extension also carries the paper's three)
NEW_LOADS = {"extra": ("roll", "beam"), "luffing": ("lumped", "crate")}
CASES = [(machine, load) for machine, loads in NEW_LOADS.items() for load in loads]
IDS = [f"{m}-{v}" for m, v in CASES]
G = 9.81


def _cli(*args, timeout=600) -> subprocess.CompletedProcess:
    """``cranegen ARGS`` in a fresh interpreter (the study reads the package it is given on first import)."""
    res = subprocess.run([sys.executable, "-m", "cranegen", *map(str, args)], capture_output=True, text=True,
                         timeout=timeout, env=dict(os.environ), cwd=REPO)
    assert res.returncode == 0, f"cranegen {' '.join(map(str, args))} failed ({res.returncode}):\n{res.stderr[-3000:]}"
    return res


# -- geometry from the description alone (no generated code) ---------------------------

def _elementary(kind: str, value: float) -> np.ndarray:
    """``Tx Ty Tz`` translate by ``value`` (m), ``Rx Ry Rz`` rotate by it (rad)."""
    T = np.eye(4)
    a = "xyz".index(kind[1].lower())
    if kind[0] == "T":
        T[a, 3] = value
        return T
    c, s = math.cos(value), math.sin(value)
    i, j = [(1, 2), (2, 0), (0, 1)][a]
    T[i, i] = T[j, j] = c
    T[j, i], T[i, j] = s, -s
    return T


def _frames(desc: dict, q) -> dict:
    """``T_i = T_parent · B_i · D(q)`` of every body (parents come first in a description)."""
    value = dict(zip(desc["coordinates"], np.asarray(q, dtype=float)))
    out = {"world": np.eye(4)}
    for b in desc["bodies"]:
        T = out[b["parent"]] @ np.asarray(b["B"], dtype=float)
        for j in b["joints"]:
            T = T @ _elementary(j["kind"], value[j["coordinate"]])
        out[b["name"]] = T
    return out


def _point(desc: dict, frames: dict, name: str) -> np.ndarray:
    p = next(p for p in desc["points"] if p["name"] == name)
    return (frames[p["body"]] @ np.array([*p["position"], 1.0]))[:3]


def _ropes(desc: dict, frames: dict) -> list[tuple[dict, float, np.ndarray]]:
    """``(rope, length ℓ, unit vector from the load up to the machine)`` of every rope."""
    out = []
    for r in desc["ropes"]:
        a, b = _point(desc, frames, r["point_a"]), _point(desc, frames, r["point_b"])  # a on the machine
        out.append((r, float(np.linalg.norm(a - b)), (a - b) / np.linalg.norm(a - b)))
    return out


def _parameter(desc: dict, name: str) -> float:
    return next(float(p["default"]) for p in desc["parameters"] if p["name"] == name)


# -- fast: the files themselves ------------------------------------------------------------

def test_example_files_read_and_declare_what_they_say():
    extra = read_model_file(FILES["extra"])
    assert extra.variants == ("lumped", "sphere", "box", "roll", "beam")  # the paper's three, then ours
    luffing = read_model_file(FILES["luffing"])
    assert luffing.variants == NEW_LOADS["luffing"]
    m = luffing.model("lumped")
    assert not m.supports and len(m.cut_joints) == 1 and len(m.drives) == 2 and len(m.phases) == 3
    assert m.crane_coordinates == ["psi1", "psi2", "psi3", "z4"]  # no base coordinates
    for machine, load in CASES:
        model = read_model_file(FILES[machine]).model(load)
        # a load hung from one point (the hook) yaws freely: no restoring force in statics
        assert model.neutral_coordinates == (() if load == "lumped" else ("load_psi",))


@pytest.mark.parametrize("machine,load", CASES, ids=IDS)
def test_loads_hang_at_their_design_depth_with_taut_ropes(machine, load):
    """At the starting guess every rope is taut by a few mm (Newton starts with tension everywhere), and
    the loads of the extension hang as deep below the hook as the paper's (1.615 m at the design point)."""
    desc = describe(build_model(load, FILES[machine]))
    frames = _frames(desc, desc["initial_guess"])
    for rope, length, _u in _ropes(desc, frames):
        assert 0.0 < length - rope["length"] < 0.01, f"{rope['name']}: stretch {length - rope['length']:.4g} m"
    depth = _point(desc, frames, "hook")[2] - frames["load"][2, 3]
    expected = 1.615 if machine == "extra" else 2.0
    assert depth == pytest.approx(expected + 0.005, abs=2e-3)  # the guess lies 5 mm below the design point


# -- the builds and the runs (once per session) ---------------------------------------------

@pytest.fixture(scope="session")
def packages(tmp_path_factory) -> dict:
    """``{machine: package folder}``: ``cranegen build --model FILE -o DIR`` of both examples."""
    out = {}
    for machine, path in FILES.items():
        folder = tmp_path_factory.mktemp(f"example-{machine}") / "pkg"
        t0 = time.perf_counter()
        res = _cli("build", "--model", path, "-o", folder)
        print(f"\n{path.name}: {res.stdout.strip().splitlines()[-1]} ({time.perf_counter() - t0:.1f} s with start-up)")
        out[machine] = folder
    return out


@pytest.fixture(scope="session")
def modules(packages):
    """``modules(machine, load)`` -> the generated module (compiled on first use, cached)."""
    import cranegen

    loaded = {m: cranegen.load(folder) for m, folder in packages.items()}
    return lambda machine, load: getattr(loaded[machine], load)


@pytest.fixture(scope="session")
def descriptions(packages) -> dict:
    """``{(machine, load): description}`` as ``cranegen describe LOAD --generated DIR --json`` prints it."""
    return {(m, v): json.loads(_cli("describe", v, "--generated", packages[m], "--json").stdout) for m, v in CASES}


@pytest.fixture(scope="session")
def cycles(packages, tmp_path_factory) -> dict:
    """``{(machine, load): (summary, time series)}`` of ``cranegen simulate LOAD --generated DIR``."""
    out = {}
    for m, v in CASES:
        folder = tmp_path_factory.mktemp(f"run-{m}-{v}")
        summary = json.loads(_cli("simulate", v, "--generated", packages[m], "--json", "-o", folder).stdout)
        with np.load(folder / "timeseries.npz") as z:
            names = [str(n) for n in z["names"]]
            series = {n: z["data"][:, k] for k, n in enumerate(names)}
        out[(m, v)] = (summary, series)
    return out


# -- (a) statics ------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("machine,load", CASES, ids=IDS)
def test_statics(machine, load, modules, descriptions):
    """The engine's equilibrium balances the generated forces and the description's geometry.

    * the solver's own scaled residual, and ``Q(q) − C(q)ᵀλ = 0``, ``Φ(q) = 0``
      from the generated ``coriolis`` and ``constraints`` functions;
    * the ropes: ``N = EA/ℓ0 (ℓ − ℓ0)`` with ``ℓ`` from the description's
      kinematics, and ``Σ N u = (0, 0, m g)`` on the load;
    * the paper's crane: the supports carry the whole weight ``W`` and their
      stiffness-weighted mean sag is ``W/Σk_z`` (as ``test_runtime_physics``);
    * the rigid machine: no sag; the rope stretches by ``W_load ℓ0/EA``
      (for the four legs of the crate: ``Σ (ℓ − ℓ0) u_z = W_load ℓ0/EA``).
    """
    from cranegen.engine.statics import solve_statics

    m = modules(machine, load)
    desc = descriptions[(machine, load)]
    p = m.parameters()
    st = solve_statics(m, p)
    q = np.asarray(st.q, dtype=float)
    W = G * sum(b.get("mass", 0.0) for b in desc["bodies"])
    W_load = G * _parameter(desc, "load_mass")
    assert st.iterations <= 10 and st.residual_norm <= 1e-9

    # equilibrium from the generated functions, every row (the neutral yaw too)
    _e, Q = m.coriolis(q, np.zeros_like(q), p)
    _M, _f, C, _d = m.dynamics(q, np.zeros_like(q), 0.0, p)
    imbalance = np.asarray(Q) - np.asarray(C).T @ st.lambdas
    assert np.max(np.abs(imbalance)) <= 1e-9 * W, dict(zip(m.COORDINATES, imbalance))
    phi, _phid = m.constraints(q, np.zeros_like(q), 0.0, p)
    assert np.max(np.abs(phi)) <= 1e-12

    # the ropes, from the description's geometry
    frames = _frames(desc, q)
    on_load = np.zeros(3)
    weighted_stretch = 0.0
    tensions = []
    for rope, length, u in _ropes(desc, frames):
        N = st.tensions[rope["name"]]
        tensions.append(N)
        assert N == pytest.approx(rope["EA"] / rope["length"] * (length - rope["length"]), rel=1e-9)
        on_load += N * u
        weighted_stretch += (length - rope["length"]) * u[2]
    np.testing.assert_allclose(on_load, [0.0, 0.0, W_load], rtol=0, atol=1e-9 * W_load)
    assert np.ptp(tensions) <= 1e-6 * max(tensions)  # symmetric slings share the weight equally

    if desc["supports"]:  # the paper's crane on its outriggers and wheels
        support, kz, dz = np.zeros(3), [], []
        for s in desc["supports"]:
            where = (frames[s["body"]] @ np.array([*s["position"], 1.0]))[:3]
            support += -np.asarray(s["stiffness"]) * (where - np.asarray(s["position"]))
            kz.append(s["stiffness"][2])
            dz.append(where[2] - s["position"][2])
        np.testing.assert_allclose(support, [0.0, 0.0, W], rtol=0, atol=1e-9 * W)
        kz, dz = np.array(kz), np.array(dz)
        # Σ k_z δ_z = −W is the vertical balance itself, so the weighted mean sag is W/Σk_z to round-off
        # (test_runtime_physics allows 5 %)
        assert float(kz @ dz / kz.sum()) == pytest.approx(-W / kz.sum(), rel=1e-9)
        assert st.base_sag < 0
    else:  # a column on a rigid base: the rope alone gives
        assert st.base_sag == 0.0
        rope = desc["ropes"][0]
        assert weighted_stretch == pytest.approx(W_load * rope["length"] / rope["EA"], rel=1e-6)


# -- (b) the work cycle -----------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("machine,load", CASES, ids=IDS)
def test_full_cycle_audits(machine, load, cycles, modules):
    """The whole cycle through the command line: energy balance and constraints as the paper's loads.

    ``E(t) − E(0) = W_c(t) − W_d(t)`` within 1e-6 of the largest constraint
    work (both works integrated by RK4 with the state), ``|Φ| ≤ 1e-8``, and
    the constraint work is the drives' work (the cut joints do none) to 1e-3.
    """
    summary, ts = cycles[(machine, load)]
    mod = modules(machine, load)
    assert summary["complete"], summary["failure"]
    assert summary["simulated_s"] == pytest.approx(mod.PHASES[-1][2], abs=1e-3)
    assert [ph["name"] for ph in summary["phases"]] == [name for name, _a, _b in mod.PHASES]
    audit = summary["audit"]
    assert audit["energy_balance_relative"] <= 1e-6, audit
    assert audit["max_constraint_residual"] <= 1e-8, audit
    t, P = ts["t"], ts["P_drive"]
    drive_work = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(t))])
    scale = np.max(np.abs(drive_work))
    assert scale > 1e4  # lifting 1 t by 2 m is 20 kJ
    assert np.max(np.abs(ts["W_constraint"] - drive_work)) <= 1e-3 * scale
    energy = ts["E_mechanical"] - ts["E_mechanical"][0] - (ts["W_constraint"] - ts["W_dissipated"])
    assert np.max(np.abs(energy)) <= 1e-6 * scale


# -- (c) small free swings --------------------------------------------------------------------

def _period(t, signal) -> tuple[float, int]:
    """Mean period from the upward zero crossings (linear interpolation), and their number."""
    s = signal - np.mean(signal)
    idx = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    tc = t[idx] - s[idx] * (t[idx + 1] - t[idx]) / (s[idx + 1] - s[idx])
    return float(np.mean(np.diff(tc))), len(tc)


def _analytic_period(load: str, direction: str, desc: dict, d: float) -> float:
    """The small-swing period (s) of the load about the hook, at hook-to-centre distance ``d`` (m).

    * lumped mass: ``2π √(d/g)``, ``d`` the stretched rope at rest;
    * a rigid body hung from the hook by slings that stay taut and straight
      (a rigid pyramid or triangle about the hook), swinging in a plane that
      contains the slings: a compound pendulum about the hook,
      ``2π √((I_c/m + d²)/(g d))``, ``I_c`` about the horizontal axis normal
      to the plane.  That is the crate (four legs) either way and the roll
      and the beam along their length (in the plane of their two slings);
    * the roll and the beam *across* the plane of their two slings: the body
      also turns about the line through its two anchors (``z_a`` above its
      centre), a second degree of freedom; with ``θ1`` the slings' plane
      about the hook (anchor line at depth ``h = d − z_a``) and ``θ2`` the
      body, the linear equations per unit mass are
      ``[[h², h z_a], [h z_a, z_a² + I_x/m]] θ̈ + g diag(h, z_a) θ = 0``;
      the slower of its two modes is the one a push excites.
    """
    if load == "lumped":
        return 2 * math.pi * math.sqrt(d / G)
    size = {"roll": None, "beam": "beam_size", "crate": "crate_size"}[load]
    if size is None:
        R, length = _parameter(desc, "roll_radius"), _parameter(desc, "roll_length")
        I_axial, I_transverse, z_a = R**2 / 2, (3 * R**2 + length**2) / 12, R
        I = {"x": I_axial, "y": I_transverse, "z": I_transverse}
    else:
        sx, sy, sz = (_parameter(desc, f"{size}_{a}") for a in "xyz")
        I = {"x": (sy**2 + sz**2) / 12, "y": (sx**2 + sz**2) / 12, "z": (sx**2 + sy**2) / 12}
        z_a = sz / 2
    # the loads start at yaw 0: their local axes are the inertial ones
    turn_axis = "y" if direction == "x" else "x"  # a swing along x turns about y, and vice versa
    if load in ("roll", "beam") and direction == "y":  # across the slings' plane (the x-z plane)
        h = d - z_a
        Mm = np.array([[h**2, h * z_a], [h * z_a, z_a**2 + I["x"]]])
        K = G * np.diag([h, z_a])
        omega2 = np.linalg.eigvals(np.linalg.solve(Mm, K)).real
        return 2 * math.pi / math.sqrt(min(omega2))
    return 2 * math.pi * math.sqrt((I[turn_axis] + d**2) / (G * d))


SWINGS = [("extra", "roll", "x"), ("extra", "beam", "x"), ("extra", "roll", "y"), ("extra", "beam", "y"),
          ("luffing", "lumped", "y"), ("luffing", "crate", "y")]


@pytest.mark.slow
@pytest.mark.parametrize("machine,load,direction", SWINGS, ids=[f"{m}-{v}-along-{d}" for m, v, d in SWINGS])
def test_small_swing_period(machine, load, direction, modules, descriptions):
    """A push of 0.02 m/s along ``direction`` (the 8 mm swing that follows is linear to 1e-5).

    The machine is held still: drives held (their windows after the run),
    the paper crane's supports stiff (1e9 N/m) and undamped; slings stiffened
    to EA = 1e9 N so that they stay straight and taut as the analytic
    pendulum assumes (their stretch shifts the crate's period by 3e-4 at its
    own EA), rope and sling damping off.  The lumped mass keeps its own rope:
    the linear elastic pendulum swings exactly at ``√(g/d)`` with ``d`` its
    stretched length at rest.  The hook-to-centre distance ``d`` comes from
    the description's kinematics at the computed equilibrium.

    The paper crane's booms point along +y, the luffing crane's along +x; the
    roll and the beam lie along x, so "along x" swings them in the plane of
    their slings, "along y" across it.
    """
    from cranegen.engine.statics import solve_statics

    m = modules(machine, load)
    desc = descriptions[(machine, load)]
    held = {f"{d}_{k}": 100.0 + (k == "t_end") for d in m.DRIVE_RECORDS for k in ("t_start", "t_end")}
    units = {name: unit for name, (_v, unit, _d) in m.PARAMETERS.items()}
    still = {n: 1e9 for n, u in units.items() if u == "N/m"} | {n: 0.0 for n, u in units.items() if u == "N*s/m"}
    if "sling_EA" in units:
        still["sling_EA"] = 1e9
    p = m.parameters({**held, **still})
    st = solve_statics(m, p)
    n = len(m.COORDINATES)
    x = np.concatenate([st.q, np.zeros(n), [0.0, 0.0]])
    i = list(m.COORDINATES).index(f"load_{direction}")
    x[n + i] = 0.02
    got, X, _Y = m.rk4_block(x, 0.0, 0, 1e-4, 10, 10000, p)  # 10 s recorded every 1 ms
    assert got == 10000
    period, crossings = _period(np.arange(1, got + 1) * 1e-3, X[:, i])
    assert crossings >= 3

    frames = _frames(desc, st.q)
    hook = _point(desc, frames, "hook")
    d = float(np.linalg.norm(hook - frames["load"][:3, 3]))
    expected = _analytic_period(load, direction, desc, d)
    print(f"\n{machine} {load} along {direction}: period {period:.5f} s, analytic {expected:.5f} s "
          f"({period / expected - 1:+.2e})")
    assert period == pytest.approx(expected, rel=5e-3)


# -- (d) the MuJoCo peer ------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("machine,load", CASES, ids=IDS)
def test_mujoco_mass_matrix(machine, load, packages, modules, descriptions):
    """``benchmarks/mujoco_peer.py`` rebuilds the machine from ``cranegen describe --json``; MuJoCo's
    ``mj_fullM`` equals the generated ``M(q)`` at random states (its joint order mapped back)."""
    mujoco = pytest.importorskip("mujoco")
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    from benchmarks import mujoco_peer as mp

    desc = descriptions[(machine, load)]
    gen = modules(machine, load)
    assert list(gen.COORDINATES) == desc["coordinates"]
    model = mujoco.MjModel.from_xml_string(mp.build_mjcf(desc, 1e-4))
    data = mujoco.MjData(model)
    perm = mp.permutation(desc)
    inv = np.argsort(perm)
    full = np.zeros((model.nv, model.nv))
    for q in mp.random_configurations(desc, n=5, seed=3):
        data.qpos[:] = q[perm]
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, full)
        ours = np.asarray(gen.mass_matrix(q))
        assert np.max(np.abs(full[np.ix_(inv, inv)] - ours)) <= 1e-12 * np.max(np.abs(ours))
    # the peer's own check, which reads the model file the package carries, agrees
    err = mp.mass_matrix_errors(load, n=3, seed=4, package=packages[machine])
    assert err["full"] <= 1e-12 and err["coupling_abs"] == 0.0, err


# -- (e) the picture of every example (cranegen view) -----------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("machine", list(FILES))
def test_view_draws_every_load_of_each_example_at_rest(machine, packages, tmp_path, view_figures):
    from conftest import check_view_figure

    from cranegen import cli

    out = tmp_path / "view.html"
    # in this process, so that the picture it draws can be read back (the view reads its package when asked)
    assert cli.main(["view", "--generated", str(packages[machine]), "-o", str(out), "-q"]) == 0
    assert out.with_suffix(".png").is_file()
    ((tracks, fig),) = view_figures
    assert [t.drawing["variant"] for t in tracks] == list(read_model_file(FILES[machine]).variants)
    check_view_figure(tracks, fig)
    html = out.read_text()
    for load in read_model_file(FILES[machine]).variants:
        label = build_model(load, FILES[machine]).variant_label
        assert f"{label}: load" in html, (machine, load)
