"""The globalised statics (issue 20) on a small machine: what plain Newton cannot do from a bad guess.

The slewing arm of ``tests/model/models`` (a 200 kg point load on a 1 m rope
from the tip of a 3 m arm 2 m up), its residual derived and evaluated by
CasADi (:class:`test_statics_sweep.DerivedStatics`, no compiling).  From a
guess 3 m on the wrong side of the post, Newton fails in its 50 iterations;
the pseudo-transient continuation then finds the equilibrium the physics
says: the load straight below the tip, the rope stretched by m g ℓ0 / EA.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cranegen.engine.statics import solve_statics
from cranegen.errors import NumericalFailure
from cranegen.model.file.reader import read_model_file
from test_statics_sweep import DerivedStatics

MODEL = Path(__file__).resolve().parents[1] / "model" / "models" / "slewing-arm.toml"


@pytest.fixture(scope="module")
def module():
    return DerivedStatics(read_model_file(MODEL).model("lumped"))


def _with_guess(module, dx: float, dz: float):
    q0 = np.array(module.INITIAL_GUESS, dtype=float)
    q0[module.COORDINATES.index("load_x")] += dx
    q0[module.COORDINATES.index("load_z")] += dz
    return q0


def test_newton_alone_from_the_models_guess(module):
    st = solve_statics(module, module.parameters())
    assert st.method == "newton" and st.iterations == st.newton_iterations


def test_a_far_guess_falls_into_the_hanging_equilibrium(module):
    p = module.parameters()
    module.INITIAL_GUESS, guess = tuple(_with_guess(module, -3.0, 0.5)), module.INITIAL_GUESS
    try:
        st = solve_statics(module, p)
    finally:
        module.INITIAL_GUESS = guess
    assert st.method == "pseudo-transient" and st.newton_iterations == 50  # Newton gave up first
    assert st.residual_norm <= 1e-9
    v = {k: module.PARAMETERS[k][0] for k in ("post_height", "arm_length", "load_mass", "gravity", "rope_EA",
                                              "rope_length")}
    stretched = v["rope_length"] * (1 + v["load_mass"] * v["gravity"] / v["rope_EA"])
    q = dict(zip(module.COORDINATES, st.q))
    assert q["load_x"] == pytest.approx(v["arm_length"], abs=1e-9)
    assert q["load_y"] == pytest.approx(0.0, abs=1e-9)
    assert q["load_z"] == pytest.approx(v["post_height"] - stretched, abs=1e-9)
    assert st.tensions["rope"] == pytest.approx(v["load_mass"] * v["gravity"], rel=1e-9)


def test_an_inverted_balance_on_a_pushing_rope_is_refused(module):
    """A guess straight above the rope point: both attempts end in the inverted balance, the rope pushing."""
    p = module.parameters()
    module.INITIAL_GUESS, guess = tuple(_with_guess(module, 0.0, 2.0)), module.INITIAL_GUESS
    try:
        with pytest.raises(NumericalFailure, match=r"^lumped: statics: rope\(s\) rope are slack at equilibrium"):
            solve_statics(module, p)
    finally:
        module.INITIAL_GUESS = guess
