"""RK4's one-sided stage rule has one definition: :data:`cranegen.codegen.emit.RK4_STAGE_OFFSET`.

The code generator renders it into the C blocks (``CRANEGEN_EDGE``) and declares it in every
generated module (``RK4_STAGE_OFFSET``); the engine's CasADi block and driven steppers read it
from the module.  No compiling here: the C sources are read as text and the CasADi stepper runs
on a toy right-hand side.
"""

import re
import types
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cranegen.codegen.emit import RK4_STAGE_OFFSET
from cranegen.engine.backends import CasadiBackend
from cranegen.engine.driven import stage_fractions, stage_times

REPO = Path(__file__).resolve().parents[2]
VARIANTS = ("lumped", "sphere", "box")
EDGE_DEFINE = re.compile(r"^#define CRANEGEN_EDGE (\S+)", re.M)


@pytest.mark.parametrize("variant", VARIANTS)
def test_generated_module_and_its_c_blocks_carry_the_generators_offset(variant):
    text = (REPO / "generated" / f"{variant}.py").read_text()
    declared = re.search(r"^RK4_STAGE_OFFSET = (\S+)$", text, re.M)
    assert declared and float(declared.group(1)) == RK4_STAGE_OFFSET
    for unit in (f"{variant}.c", f"{variant}_batch.c"):
        defines = EDGE_DEFINE.findall((REPO / "generated" / unit).read_text())
        assert [float(d) for d in defines] == [RK4_STAGE_OFFSET], unit


def test_templates_and_engine_type_no_offset_of_their_own():
    """The templates render the generator's value; the engine's steppers hold no literal of it."""
    for name in ("rk4_block.in.c", "rk4_batch.in.c"):
        text = (REPO / "templates" / name).read_text()
        assert EDGE_DEFINE.findall(text) == ["${stage_offset}"], name
        assert not re.search(r"\b1e-0?9\b", text), name
    for name in ("backends.py", "driven.py", "driven_block.c"):
        assert not re.search(r"\b1e-0?9\b", (REPO / "cranegen" / "engine" / name).read_text()), name


def test_driven_stage_times_follow_the_modules_offset():
    module = types.SimpleNamespace(RK4_STAGE_OFFSET=0.125)
    assert stage_fractions(module) == (0.125, 0.5, 0.5, 0.875)
    T = stage_times(module, 1.0, 0.5, 2, first=1)
    np.testing.assert_array_equal(T, [[1.5625, 1.75, 1.75, 1.9375], [2.0625, 2.25, 2.25, 2.4375]])


def _step_backend(stage_offset: float) -> CasadiBackend:
    """ẋ = 1 from t = 1 on, 0 before: a jump exactly on a step boundary."""
    x, t, p = ca.SX.sym("x"), ca.SX.sym("t"), ca.SX.sym("p")
    rhs = ca.Function("rhs", [x, t, p], [ca.if_else(t >= 1.0, 1.0, 0.0)])
    outputs = ca.Function("outputs", [x, t, p], [ca.vertcat(x, 0.0)])
    return CasadiBackend({"rhs": rhs, "outputs": outputs}, slice(1, 2), stage_offset)


@pytest.mark.parametrize("offset, exact", [(RK4_STAGE_OFFSET, True), (0.0, False)])
def test_casadi_block_is_one_sided_at_a_jump_on_the_step_grid(offset, exact):
    """With the offset, the step ending where ẋ jumps sees its left limit (0) and the one starting there
    its right limit (1): ∫₀² ẋ dt = 1 exactly; without it the earlier step takes k4 = 1 (h/6 too much)."""
    h, n = 0.125, 16
    x, X, Y = np.zeros(1), np.zeros((n, 1)), np.zeros((n, 2))
    assert _step_backend(offset).rk4_block(x, 0.0, 0, h, 1, n, np.zeros(1), np.inf, X, Y) == n
    expected = 1.0 if exact else 1.0 + h / 6
    assert X[-1, 0] == pytest.approx(expected, abs=1e-15)
