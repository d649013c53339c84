"""Shared fixtures of the generator's acceptance tests.

The reference kinematics here is deliberately *independent* of
:mod:`cranegen.codegen.derive`: it is rebuilt in CasADi from the JSON-ready
description of the tree (``cranegen.model.describe.describe``), with its own
elementary transforms, ``T_i = T_parent · B_i · D(q)``, and its own kinetic
energy ``E_k = ½ Σ_i tr(Ṫ_i H_i Ṫ_iᵀ)`` with ``Ṫ_i`` by forward-mode AD
(``jtimes``).  The mass matrix and the Coriolis vector then follow from
CasADi's AD of ``E_k`` alone, so they share no code with the generator's
tree recursion (``∂T/∂q = T Ω``) or its ``tr(T_,j H Ä ᵀ)`` form of ``e``.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import casadi as ca
import numpy as np
import pytest

from cranegen.model.describe import describe
from cranegen.model.file.reader import build_model
from cranegen.study.cycle.machine import builtin_machine

VARIANTS = ("lumped", "sphere", "box")
REPO = Path(__file__).resolve().parents[1]
GENERATED = REPO / "generated"


def elementary(kind: str, value) -> ca.SX:
    """``Tx Ty Tz`` translate by ``value`` (m), ``Rx Ry Rz`` rotate by it (rad)."""
    T = ca.SX.eye(4)
    a = "xyz".index(kind[1].lower())
    if kind[0] == "T":
        T[a, 3] = value
        return T
    c, s = ca.cos(value), ca.sin(value)
    i, j = [(1, 2), (2, 0), (0, 1)][a]  # right-handed: e_i -> e_j under a positive turn
    T[i, i], T[j, j] = c, c
    T[j, i], T[i, j] = s, -s
    return T


class ReferenceModel:
    """Forward kinematics and kinetic energy of one variant from ``describe()``.

    All numbers are at the parameter defaults (``describe`` evaluates them).
    ``q`` and ``qd`` follow ``description["coordinates"]``.
    """

    def __init__(self, variant: str):
        self.variant = variant
        self.desc = describe(build_model(variant))
        coords = self.desc["coordinates"]
        self.n = n = len(coords)
        index = {c: i for i, c in enumerate(coords)}
        q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
        self.q_sx, self.qd_sx = q, qd

        frames = {"world": ca.SX.eye(4)}
        pending = list(self.desc["bodies"])
        while pending:  # parents first, whatever the listing order
            ready = [b for b in pending if b["parent"] in frames]
            assert ready, "the body tree has a cycle or a missing parent"
            for b in ready:
                T = ca.mtimes(frames[b["parent"]], ca.DM(b["B"]))
                for j in b["joints"]:
                    T = ca.mtimes(T, elementary(j["kind"], q[index[j["coordinate"]]]))
                frames[b["name"]] = T
                pending.remove(b)
        self.frames = frames

        def kinetic(bodies):
            E = ca.SX(0)
            for b in bodies:
                T = frames[b["name"]]
                Td = ca.reshape(ca.jtimes(ca.vec(T), q, qd), 4, 4)
                H = ca.DM(b["pseudo_inertia"])
                E += 0.5 * ca.trace(ca.mtimes([Td, H, Td.T]))
            return E

        massive = [b for b in self.desc["bodies"] if "pseudo_inertia" in b]
        load_coords = set(self.desc["load_coordinates"])
        load = [b for b in massive if {j["coordinate"] for j in b["joints"]} & load_coords]
        Ek = kinetic(massive)
        M = ca.hessian(Ek, qd)[0]
        # Lagrange: d/dt ∂E/∂q̇ − ∂E/∂q = M q̈ + (Ṁ q̇ − ∂E/∂q), Ṁ q̇ = ∂(M q̇)/∂q · q̇
        e = ca.jtimes(ca.mtimes(M, qd), q, qd) - ca.gradient(Ek, q)
        self.kinetic_energy = ca.Function("Ek", [q, qd], [Ek, kinetic(load)])
        self.mass_matrix = ca.Function("M", [q], [M])
        self.coriolis = ca.Function("e", [q, qd], [e])
        self.applied_forces = ca.Function("Q", [q, qd], [self._applied_forces(massive)])

    def _applied_forces(self, massive) -> ca.SX:
        """Generalized applied forces ``Q`` from the description alone (docs/spec.md §3–5).

        Gravity ``−∂V/∂q`` with ``V = g Σ m z_c``; each support
        ``Jᵀ(−K δ − C δ̇)`` with ``δ = p(q) − p(0)`` and ``p(0)`` its base-frame
        position (the base frame is {0} at ``q_base = 0``); each rope
        ``−N ∂ℓ/∂q`` with ``N = k(ℓ − ℓ0) + c ℓ̇`` while ``ℓ > ℓ0`` and
        ``N > 0``, else 0, ``k = EA/ℓ0``.
        """
        q, qd, desc = self.q_sx, self.qd_sx, self.desc
        frames = self.frames
        g = -desc["gravity"][2]
        V = ca.SX(0)
        for b in massive:
            com = ca.mtimes(frames[b["name"]], ca.DM([*b["com"], 1.0]))
            V += g * b["mass"] * com[2]
        Q = -ca.gradient(V, q)
        for s in desc["supports"]:
            p = ca.mtimes(frames[s["body"]], ca.DM([*s["position"], 1.0]))[:3]
            J = ca.jacobian(p, q)
            delta = p - ca.DM(s["position"])
            rate = ca.mtimes(J, qd)
            F = -ca.DM(s["stiffness"]) * delta - ca.DM(s["damping"]) * rate
            Q += ca.mtimes(J.T, F)
        points = {p["name"]: p for p in desc["points"]}
        for r in desc["ropes"]:
            a, b = points[r["point_a"]], points[r["point_b"]]
            pa = ca.mtimes(frames[a["body"]], ca.DM([*a["position"], 1.0]))[:3]
            pb = ca.mtimes(frames[b["body"]], ca.DM([*b["position"], 1.0]))[:3]
            length = ca.norm_2(pa - pb)
            grad = ca.gradient(length, q)
            k = r["EA"] / r["length"]
            stretch = length - r["length"]
            N = k * stretch + r["damping"] * ca.dot(grad, qd)
            N = ca.if_else(ca.logic_and(stretch > 0, N > 0), N, 0)
            Q -= N * grad
        return Q

    def transform(self, body: str, q) -> np.ndarray:
        return np.array(ca.Function("T", [self.q_sx], [self.frames[body]])(q).full())

    def point(self, name: str, q) -> np.ndarray:
        """Inertial position of a named point of the description (m)."""
        p = next(p for p in self.desc["points"] if p["name"] == name)
        return (self.transform(p["body"], q) @ np.array([*p["position"], 1.0]))[:3]

    def point_in(self, name: str, frame: str, q) -> np.ndarray:
        """A named point in the components of ``frame``'s axes, relative to its origin."""
        T = self.transform(frame, q)
        return (np.linalg.solve(T, np.array([*self.point(name, q), 1.0])))[:3]


@pytest.fixture(scope="session")
def reference():
    """``reference(variant)`` -> cached :class:`ReferenceModel`."""
    cache: dict = {}

    def get(variant: str) -> ReferenceModel:
        if variant not in cache:
            cache[variant] = ReferenceModel(variant)
        return cache[variant]

    return get


def generated(variant: str):
    """The committed generated module of ``variant``."""
    return importlib.import_module(f"cranegen.generated.{variant}")


def random_states(mod, count: int, seed: int):
    """``count`` states ``(q, qd, t)`` near the initial guess, seeded.

    Base and load positions move by centimetres to decimetres, the crane's
    joints by up to ~0.2 rad or 0.1 m, the rigid loads tilt by up to 0.3 rad;
    velocities are O(1) in every coordinate; t covers all five phases.
    """
    rng = np.random.default_rng(seed)
    q0 = np.array(mod.INITIAL_GUESS, dtype=float)
    scale = []
    for c in mod.COORDINATES:
        if c.startswith("base_"):
            scale.append(0.05)
        elif c.startswith("load_"):
            scale.append(0.3)
        elif c.startswith("psi"):
            scale.append(0.2)
        else:  # prismatic crane joints
            scale.append(0.1)
    scale = np.array(scale)
    out = []
    for _ in range(count):
        q = q0 + scale * rng.uniform(-1, 1, q0.size)
        qd = rng.normal(0.0, 1.0, q0.size)
        t = rng.uniform(0.0, 25.0)
        out.append((q, qd, t))
    return out


def warm_cache(cache: Path, module, compiler: Path | None = None) -> list[Path]:
    """Copy into the empty cache ``cache`` the libraries a run of ``module`` needs, from the suite's cache.

    For tests of what happens to a cache that has been filled already: the
    copies are the very files a first run would compile, without compiling
    them again.  ``compiler``: a wrapper ``$CC`` that runs the real compiler
    (as ``_counting_compiler`` in test_compiled.py); the copies are named by
    the cache key a run with that ``$CC`` looks for (the key holds the
    compiler's path, not the cache's folder).  Returns the copied libraries.
    """
    import shutil

    from cranegen.engine.backends import RUN_ROLES, optimization_of
    from cranegen.engine.compiler import compile_library, library_name

    cache.mkdir(parents=True, exist_ok=True)
    folder = Path(module.__file__).parent
    copied = []
    for unit, roles in module.C_UNITS.items():
        if set(roles) & set(RUN_ROLES):
            level = optimization_of(roles)
            built = compile_library(folder / unit, optimization=level)  # in the suite's cache: once per session
            target_so = cache / library_name(folder / unit, level, str(compiler) if compiler else None)
            shutil.copy2(built, target_so)
            shutil.copy2(built.with_suffix(".sha256"), target_so.with_suffix(".sha256"))
            copied.append(target_so)
    return copied


COARSE_RIGID_STEP = 5e-4


def coarse_scenario(base=None):
    """``base`` (default: the built-in scenario) with the rigid loads at an RK4 step of 0.5 ms.

    For tests of what a study writes and how its parts fit together, not of
    accuracy: at 0.5 ms the box's phase maxima of the default cycle agree with
    the default 0.1 ms to 1e-10 relative (measured), in a fifth of the time.
    """
    from cranegen.study.cycle.scenario import default_scenario

    base = base or default_scenario(builtin_machine())
    return base.with_changes({"integration": {"step_sphere_s": COARSE_RIGID_STEP,
                                              "step_box_s": COARSE_RIGID_STEP}}, "tests")


def rel_err(a, b) -> float:
    """max |a − b| / max |b| (b the reference; 0/0 counts as 0)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = np.max(np.abs(b))
    diff = np.max(np.abs(a - b)) if a.size else 0.0
    return diff / scale if scale > 0 else diff


class FreshBuild(NamedTuple):
    folder: Path  # a fresh `cranegen build` of the whole generated package
    differ: list  # file names that differ from, or exist on one side only of, the committed generated/


def generated_tree(directory: Path) -> dict:
    """``{name: bytes}`` of the files of a generated folder (hidden files and folders such as __pycache__ skipped)."""
    return {p.name: p.read_bytes() for p in sorted(Path(directory).iterdir())
            if p.is_file() and not p.name.startswith(".")}


@pytest.fixture(scope="session")
def fresh_build(tmp_path_factory) -> FreshBuild:
    """The one rebuild of ``generated/`` of the test session (about 7 s), compared with the committed tree.

    Built in a fresh interpreter with ``PYTHONHASHSEED=0`` and a scratch working
    directory, so that neither this process's imports nor its hash seed nor its
    location can leak into the output.  ``differ`` lists every file whose bytes
    differ, or that only one of the two folders has.
    """
    out = tmp_path_factory.mktemp("fresh-build") / "generated"
    cwd = tmp_path_factory.mktemp("fresh-build-cwd")
    code = f"from cranegen.codegen.build import build; build({str(out)!r})"
    res = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, PYTHONHASHSEED="0"), cwd=cwd,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, f"cranegen build failed:\n{res.stderr[-3000:]}"
    fresh, committed = generated_tree(out), generated_tree(GENERATED)
    differ = sorted(set(fresh) ^ set(committed))
    differ += [name for name in sorted(set(fresh) & set(committed)) if fresh[name] != committed[name]]
    return FreshBuild(out, sorted(differ))


@pytest.fixture
def view_figures(monkeypatch):
    """The ``(tracks, Figure)`` of every picture ``cranegen view`` draws (its PNG) while the test runs."""
    from cranegen.study.view import scenes

    drawn, draw = [], scenes.view_figure
    monkeypatch.setattr(scenes, "view_figure", lambda tracks, title: drawn.append((tracks, draw(tracks, title)))
                        or drawn[-1][1])
    return drawn


def check_view_figure(tracks, fig) -> None:
    """The plotted data of a ``cranegen view`` picture against its inputs: a legend entry per variant in its
    colour, and every rope of every variant drawn between its two points, hanging (its ends at different
    heights) above the ground."""
    from cranegen.study.view.animation import TRACK_COLOURS
    from cranegen.study.view.kinematics import body_poses, point_positions

    (ax,) = fig.axes
    legend = ax.get_legend()
    assert [t.get_text() for t in legend.get_texts()] == [t.label for t in tracks]
    assert [h.get_color() for h in legend.legend_handles] == [TRACK_COLOURS[k] for k in range(len(tracks))]
    lines = [np.asarray(line.get_data_3d()).T for line in ax.get_lines()]
    for k, track in enumerate(tracks):
        d = track.drawing
        points = point_positions(d, body_poses(d, track.q[:1]))
        mine = [xyz for line, xyz in zip(ax.get_lines(), lines) if line.get_color() == TRACK_COLOURS[k]]
        for rope in d["ropes"]:
            a, b = points[rope["a"]][0], points[rope["b"]][0]
            assert any(len(xyz) == 2 and np.allclose(xyz, [a, b], rtol=0, atol=1e-12) for xyz in mine), rope
            assert abs(a[2] - b[2]) > 0 and min(a[2], b[2]) > 0, rope
