"""Hook blocks and multi-body loads (issue 20): a load of several bodies joined by ropes.

* The tower crane's ``hook`` variant (a 150 kg hook block on the hoist rope,
  a 2 t point load on a 1 m sling): with every drive held and the dampers
  off, the small-swing modes of the linearised generated dynamics are those
  of the linearised double pendulum of the two stretched lengths, to 0.5 %
  (measured: ~1e-8, the finite differences of the linearisation).  The
  lateral stiffness of a rope is its tension over its length, so the two
  ropes' tensions (m1 + m2) g and m2 g give exactly the double pendulum.
* The mass matrix of every hook-block variant (tower crane ``hook`` and
  ``box``, the paper crane's ``hook``) against MuJoCo's ``mj_fullM`` of the
  model rebuilt from its description (``benchmarks/mujoco_peer.py``), to
  1e-12 of its largest entry.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from cranegen.codegen.build import package_model
from cranegen.engine.statics import solve_statics
from cranegen.model.describe import describe
from cranegen.model.file.reader import build_model

# physics-grade, and each builds a model: `make audit` and CI run these, `make test` leaves them out
pytestmark = pytest.mark.audit

REPO = Path(__file__).resolve().parents[2]
TOWER = REPO / "examples" / "models" / "tower-crane.toml"
PAPER_HOOK = REPO / "examples" / "models" / "paper-crane-hook.toml"
G = 9.81


@pytest.fixture(scope="module")
def packages():
    import cranegen

    return {"tower": cranegen.load(TOWER), "paper": cranegen.load(PAPER_HOOK)}


def _double_pendulum(m1, m2, l1, l2) -> list[float]:
    """Angular frequencies (rad/s) of the linearised double pendulum, hook m1 on l1, load m2 on l2 below it.

    ``(m1+m2) l1 θ1'' + m2 l2 θ2'' + (m1+m2) g θ1 = 0``, ``l1 θ1'' + l2 θ2'' + g θ2 = 0``.
    """
    M = np.array([[(m1 + m2) * l1, m2 * l2], [l1, l2]])
    K = np.array([[(m1 + m2) * G, 0.0], [0.0, G]])
    w2 = np.linalg.eigvals(np.linalg.solve(M, K))
    return sorted(float(math.sqrt(w.real)) for w in w2)


def _linear_modes(module, p, q) -> np.ndarray:
    """Oscillation frequencies (rad/s) of ``[q̇; q̈(q, q̇)]`` linearised at rest at ``q`` (central differences)."""
    n = len(module.COORDINATES)
    x0 = np.concatenate([q, np.zeros(n)])

    def qdd(x):
        return np.asarray(module.accelerations(x[:n], x[n:], 0.0, p)[0], dtype=float).ravel()

    J = np.zeros((2 * n, 2 * n))
    J[:n, n:] = np.eye(n)
    for k in range(2 * n):
        h = 1e-6 * max(1.0, abs(x0[k]))
        xp, xm = x0.copy(), x0.copy()
        xp[k] += h
        xm[k] -= h
        J[n:, k] = (qdd(xp) - qdd(xm)) / (2 * h)
    lam = np.linalg.eigvals(J)
    return np.sort(np.abs(lam.imag[(lam.imag > 0.05) & (np.abs(lam.real) < 1e-3 * np.abs(lam.imag))]))


@pytest.mark.slow
def test_hook_and_load_swing_as_the_linearised_double_pendulum(packages):
    module = packages["tower"].hook
    names = list(module.PARAMETERS)
    p = module.parameters(d1_end=15.0, d2_end=0.0, d3_end=0.0, rope_damping=0.0, sling_damping=0.0)
    st = solve_statics(module, p)
    val = {k: p[names.index(k)] for k in ("hook_mass", "load_mass", "rope_EA", "rope_length", "sling_EA",
                                           "sling_length")}
    l1 = val["rope_length"] * (1 + st.tensions["hoist"] / val["rope_EA"])  # stretched, winch at 0
    l2 = val["sling_length"] * (1 + st.tensions["sling"] / val["sling_EA"])
    assert st.tensions["hoist"] == pytest.approx((val["hook_mass"] + val["load_mass"]) * G, rel=1e-9)
    assert st.tensions["sling"] == pytest.approx(val["load_mass"] * G, rel=1e-9)
    slow, fast = _double_pendulum(val["hook_mass"], val["load_mass"], l1, l2)
    modes = _linear_modes(module, p, st.q)
    # each swing mode twice (along x and along y); next come the bounce of hook and load on the hoist
    # rope (24 rad/s) and the hook between rope and sling (284 rad/s)
    swing = modes[:4]
    assert modes[4] > 1.5 * fast, modes
    for measured, want in zip(swing, (slow, slow, fast, fast)):
        assert measured == pytest.approx(want, rel=5e-3)
        assert abs(measured / want - 1) < 1e-6  # what is left is the finite differences'
    assert fast / slow > 3  # a light hook on a short sling: a well separated second mode


@pytest.mark.slow
@pytest.mark.parametrize("machine,variant", [("tower", "hook"), ("tower", "box"), ("paper", "hook")])
def test_hook_block_mass_matrix_equals_mujoco(packages, machine, variant):
    mujoco = pytest.importorskip("mujoco")
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    from benchmarks import mujoco_peer as mp

    module = getattr(packages[machine], variant)
    desc = describe(build_model(variant, package_model(Path(module.__file__).parent)))
    assert list(module.COORDINATES) == desc["coordinates"]
    model = mujoco.MjModel.from_xml_string(mp.build_mjcf(desc, 1e-4))
    data = mujoco.MjData(model)
    perm = mp.permutation(desc)
    inv = np.argsort(perm)
    full = np.zeros((model.nv, model.nv))
    worst = 0.0
    for q in mp.random_configurations(desc, n=5, seed=3):
        data.qpos[:] = q[perm]
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, full)
        ours = np.asarray(module.mass_matrix(q))
        worst = max(worst, float(np.max(np.abs(full[np.ix_(inv, inv)] - ours)) / np.max(np.abs(ours))))
    assert worst <= 1e-12, worst
