"""The generated support-force outputs (``support_<name>_Fx/_Fy/_Fz``): the ground's force on the base.

Checked against what the generator does not share with them: the weight at rest (statics), and the
support law ``F = −K δ − C δ̇`` evaluated from the model's drawing (its own kinematics,
:mod:`cranegen.study.view.kinematics`) along a stretch of the work cycle, ``δ̇`` by central differences
of the position along ``q̇``.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from cranegen.engine.statics import solve_statics
from cranegen.model.drawing import drawing
from cranegen.study.cycle.machine import Machine
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.cycle.simulation import simulate
from cranegen.study.view.kinematics import body_poses, transform_points
from cranegen.study.cycle.machine import builtin_machine

VARIANTS = ("lumped", "sphere", "box")


def _names(module) -> list[str]:
    """The supports with force outputs, in output order (each ``support_<name>_Fx, _Fy, _Fz`` in a row)."""
    out = []
    for k, n in enumerate(module.OUTPUTS):
        m = re.fullmatch(r"support_(\w+)_Fx", n)
        if m:
            assert list(module.OUTPUTS[k:k + 3]) == [f"support_{m.group(1)}_F{c}" for c in "xyz"]
            out.append(m.group(1))
    return out


def _support_block(module, y: np.ndarray) -> np.ndarray:
    """``(..., supports, 3)`` of the outputs ``y``."""
    cols = [list(module.OUTPUTS).index(f"support_{s}_F{c}") for s in _names(module) for c in "xyz"]
    y = np.asarray(y)
    return y[..., cols].reshape(*y.shape[:-1], -1, 3)


@pytest.mark.parametrize("variant", VARIANTS)
def test_supports_carry_the_weight_at_rest(variant):
    machine = Machine.load()
    m = machine.module(variant)
    p = m.parameters(**default_scenario(machine).parameter_overrides())
    st = solve_statics(m, p)
    x = np.concatenate([st.q, np.zeros(len(m.COORDINATES)), [0.0, 0.0]])
    y = np.asarray(m.compiled.load().functions["outputs"](x, 0.0, p)).ravel()
    F = _support_block(m, y)
    names = list(m.PARAMETERS)
    weight = p[names.index("gravity")] * sum(p[i] for i, n in enumerate(names) if n.endswith("_mass"))
    total = F.sum(axis=0)
    assert abs(total[2] - weight) <= 1e-9 * weight, (total, weight)
    assert np.all(np.abs(total[:2]) <= 1e-9 * weight), total


def test_support_outputs_follow_the_drawings_support_law():
    machine = Machine.load()
    m = machine.module("box")
    run = simulate("box", default_scenario(builtin_machine()), t_end=3.0)  # lifting: the base rocks on its supports
    d = drawing(None, "box", run.extra["parameters"])
    n = len(m.COORDINATES)
    assert [s["name"] for s in d["supports"]] == _names(m)
    rows = np.arange(0, len(run.t), 50)
    assert d["coordinates"] == list(m.COORDINATES)
    q, qd = run.X[rows, :n], run.X[rows, n:2 * n]
    eps = 1e-6
    F = _support_block(m, run.Y[rows])
    poses, ahead, behind = body_poses(d, q), body_poses(d, q + eps * qd), body_poses(d, q - eps * qd)
    rest = body_poses(d, np.zeros((1, n)))
    for k, s in enumerate(d["supports"]):
        local = np.asarray(s["position"])
        p0 = transform_points(rest[s["body"]], local)[0, 0, :]  # the rest point: the support point at q = 0
        z = transform_points(poses[s["body"]], local)[:, 0, :]
        zd = (transform_points(ahead[s["body"]], local) - transform_points(behind[s["body"]], local))[:, 0, :] / (2 * eps)
        expected = -np.asarray(s["stiffness"]) * (z - p0) - np.asarray(s["damping"]) * zd
        scale = np.max(np.abs(F[:, k, 2]))
        np.testing.assert_allclose(F[:, k, :], expected, rtol=0, atol=1e-7 * scale, err_msg=s["name"])
    assert np.ptp(F[:, :, 2]) > 1e-3 * np.max(np.abs(F[:, :, 2]))  # the forces change: not a check of a constant
