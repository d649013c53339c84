"""The paper's crane with flexible booms (examples/models/paper-crane-flexible.toml): the whole cycle, audited.

The file is the built-in crane with boom 1 and boom 2 in four rigid finite
elements each.  Reading it checks the expansion against the rigid file: the
same coordinates plus eight bending angles, the same total mass, boom 2 and
the cylinder brackets on the right elements.  Then each of the three loads
runs the paper's cycle through the command line (a fresh process, the
model file built into the cache once): complete, constraint residual
≤ 1e-8, energy balance ≤ 1e-9 of the constraint work (the audits of the
rigid crane), and the booms do bend (the spring angles at rest and in the
cycle are not zero).  The mass matrix equals MuJoCo's of the peer's model
(every element a body, every bend a hinge) to 1e-12 at bent poses.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cranegen.model.file.reader import build_model

REPO = Path(__file__).resolve().parents[2]
FLEX = REPO / "examples" / "models" / "paper-crane-flexible.toml"


@pytest.mark.parametrize("variant", ["lumped", "sphere", "box"])
def test_the_flexible_crane_is_the_rigid_one_in_pieces(variant):
    rigid, flex = build_model(variant), build_model(variant, FLEX)
    extra = [c for c in flex.coordinates if c not in rigid.coordinates]
    assert extra == [f"boom{b}_bend{k}" for b in (1, 2) for k in range(1, 5)]
    assert [c for c in flex.coordinates if c in rigid.coordinates] == rigid.coordinates

    def mass(m):
        values = {p.name: p.default for p in m.parameters}
        return sum(values[b.inertia.mass] if isinstance(b.inertia.mass, str) else b.inertia.mass
                   for b in m.bodies if b.inertia is not None)

    assert mass(flex) == pytest.approx(mass(rigid), rel=1e-13)
    parents = {b.name: b.parent for b in flex.bodies}
    assert parents["boom2"] == "boom1_e4" and parents["cyl2_barrel"] == "boom1_e3"  # 1.601 m on 2.45 m
    assert flex.point("cyl1_bracket").body == "boom1_e1" and flex.point("cyl2_bracket").body == "boom2_e3"
    assert len(flex.joint_springs) == 8


@pytest.mark.slow
@pytest.mark.audit
@pytest.mark.parametrize("variant", ["lumped", "sphere", "box"])
def test_flexible_crane_full_cycle(variant, tmp_path):
    res = subprocess.run([sys.executable, "-m", "cranegen", "simulate", variant, "--model", str(FLEX), "--json",
                          "-q", "-o", str(tmp_path / variant)], capture_output=True, text=True, timeout=1800,
                         env=dict(os.environ), cwd=REPO)
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout)
    assert out["complete"] and out["step_s"] == 1e-4
    audit = out["audit"]
    assert audit["max_constraint_residual"] <= 1e-8, audit
    assert audit["energy_balance_relative"] <= 1e-9, audit
    assert audit["dissipated_J"] > 0
    bends = _bend_columns(tmp_path / variant / "timeseries.csv")
    # the booms sag under their load at rest and flex in the cycle: every spring turns, by at most
    # milliradians; boom 1 between its cylinder's bracket and its tip carries the luffing moment (~1e-3 rad)
    peak = {k: float(np.max(np.abs(v))) for k, v in bends.items()}
    assert len(peak) == 8 and all(1e-9 < v < 1e-2 for v in peak.values()), peak
    assert max(peak.values()) > 1e-4, peak


def _bend_columns(csv_path: Path) -> dict:
    header = csv_path.open().readline().strip().split(",")
    cols = [i for i, h in enumerate(header) if "_bend" in h and "_dot" not in h]
    data = np.loadtxt(csv_path, delimiter=",", skiprows=1, usecols=cols)
    return {header[i].strip('"'): data[:, k] for k, i in enumerate(cols)}


@pytest.mark.slow
@pytest.mark.audit
@pytest.mark.parametrize("variant", ["lumped", "box"])
def test_flexible_mass_matrix_equals_mujoco(variant):
    """MuJoCo's ``mj_fullM`` of the peer's model (``benchmarks/mujoco_peer.py``, rebuilt from the flexible
    crane's description: every boom element a body, every bend a hinge) equals the generated M(q) to 1e-12
    at random poses with the booms bent by up to ±0.3 rad per element, as for the rigid crane."""
    pytest.importorskip("mujoco")
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    from benchmarks import mujoco_peer as mp
    from cranegen.packages import resolve

    folder = resolve(FLEX, None, log=lambda _text: None)
    err = mp.mass_matrix_errors(variant, n=5, seed=0, package=folder)
    assert err["full"] <= 1e-12 and err["coupling_abs"] == 0.0, err
    # the bends are in M: bending the booms changes it (so the agreement is not that of a rigid chain)
    gen = mp._generated(variant, folder)
    desc = mp.description_of(variant, folder)
    q = np.asarray(desc["initial_guess"], dtype=float)
    bent = q.copy()
    for k, name in enumerate(desc["coordinates"]):
        if "_bend" in name:
            bent[k] += 0.05
    M0, M1 = np.asarray(gen.mass_matrix(q)), np.asarray(gen.mass_matrix(bent))
    assert np.max(np.abs(M1 - M0)) > 1e-3 * np.max(np.abs(M0))
