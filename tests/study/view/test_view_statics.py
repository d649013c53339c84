"""The drawing's kinematics against the generated code, at each variant's static equilibrium.

At rest the loops are closed, each rope is stretched by its tension
(``l = l0 + N l0 / EA``) and the ground carries the whole weight through the
supports (``Σ F_z = g Σ m``): three facts of the compiled model that the
numpy kinematics of a drawing reproduces only if its transforms, points,
parameters and support law are the model's.  (Uses the compiled statics unit.)
"""

from __future__ import annotations

import numpy as np
import pytest

from cranegen.engine.statics import solve_statics
from cranegen.model.drawing import drawing
from cranegen.study.view.kinematics import body_poses, point_positions
from cranegen.study.view.figures import support_forces

from conftest import generated


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["lumped", "sphere", "box"])
def test_drawing_kinematics_closes_the_loops_stretches_the_ropes_and_carries_the_weight(variant):
    module = generated(variant)
    p = module.parameters()
    st = solve_statics(module, p)
    d = drawing(None, variant)
    q = st.q[None, :]
    poses = body_poses(d, q)
    points = point_positions(d, poses)
    for c in d["cut_joints"]:
        gap = poses[c["frame"]][0, :3, :3].T @ (points[c["a"]][0] - points[c["b"]][0])
        assert np.max(np.abs(gap[c["components"]])) < 1e-9, c["name"]
    values = dict(zip(module.PARAMETERS, p))
    for r in d["ropes"]:
        length = np.linalg.norm(points[r["a"]][0] - points[r["b"]][0])
        l0 = d["ropes_at_rest"][r["name"]]
        ea = values["sling_EA" if variant == "box" else "rope_EA"]
        assert length == pytest.approx(l0 * (1 + st.tensions[r["name"]] / ea), rel=1e-9), r["name"]
    masses = sum(v for k, v in values.items() if k.endswith("_mass"))
    total = sum(f[0] for f in support_forces(d, q, np.zeros(1)).values())
    assert total == pytest.approx(values["gravity"] * masses, rel=1e-7)
