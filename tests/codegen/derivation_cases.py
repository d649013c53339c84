"""The models, states and evaluator shared by the derivation's reference checks (test_rnea.py, test_crba.py).

The paper's three loads and every load of the example model files; seeded
random states with every parameter perturbed by up to ±5 %; a CasADi
evaluator of SymPy matrices over a derivation's symbols.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cranegen.codegen.derive import derive
from cranegen.codegen.lower import SympyToCasadi
from cranegen.model.file.reader import build_model

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "models"
CASES = [
    (None, "lumped"), (None, "sphere"), (None, "box"),
    (EXAMPLES / "paper-crane-extra-loads.toml", "roll"), (EXAMPLES / "paper-crane-extra-loads.toml", "beam"),
    (EXAMPLES / "luffing-crane.toml", "lumped"), (EXAMPLES / "luffing-crane.toml", "crate"),
]
IDS = [f"{'paper' if f is None else f.stem}-{v}" for f, v in CASES]
N_STATES = 12


def _evaluator(D, *matrices):
    """A CasADi function ``(q, q̇, p) -> matrices`` (dense arrays) of SymPy matrices over the symbols of ``D``."""
    S = D.sym
    q, qd, p = ca.SX.sym("q", len(S.q)), ca.SX.sym("qd", len(S.qd)), ca.SX.sym("p", len(S.p))
    inputs = {**dict(zip(S.q, ca.vertsplit(q))), **dict(zip(S.qd, ca.vertsplit(qd))),
              **dict(zip(S.p, ca.vertsplit(p)))}
    lower = SympyToCasadi(inputs)
    fn = ca.Function("f", [q, qd, p], [lower.matrix(m) for m in matrices])
    return lambda *x: [np.asarray(y, dtype=float) for y in fn.call(list(x))]


def _states(model, seed: int):
    """``(q, q̇, p)``: coordinates within ±0.5 of the initial guess, O(1) velocities, parameters ±5 %."""
    rng = np.random.default_rng(seed)
    q0 = np.array(model.initial_guess, dtype=float)
    p0 = np.array([p.default for p in model.parameters], dtype=float)
    for _ in range(N_STATES):
        yield (q0 + rng.uniform(-0.5, 0.5, q0.size), rng.normal(0.0, 1.0, q0.size),
               p0 * (1 + 0.05 * rng.uniform(-1, 1, p0.size)))


@pytest.fixture(scope="module", params=CASES, ids=IDS)
def case(request):
    path, variant = request.param
    model = build_model(variant, path)
    return model, derive(model)  # a Derivation prints as one line in a failure report
