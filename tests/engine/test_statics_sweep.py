"""Statics that need no hand-made guess (issue 20): every shipped model, every length at ±20 %.

For every load of every shipped model file (the built-in paper crane and
``examples/models``), every link length and attachment point — each number
of a translation in a body's ``B``, each coordinate of a point, machine and
load, and each parameter those are written with — is moved by −20 % and by
+20 %, one at a time, and the statics is solved from the model's own
initial guess (which is not moved: the old guess for the new geometry, as a
user editing a file gets it).  Every case must converge, with every rope
taut; the iteration counts of plain Newton and of the pseudo-transient
continuation that takes over when it fails are printed.

The one exception is a geometry that has no equilibrium at all because a
closed loop cannot be closed (the paper crane's boom-2 hinge 20 % closer to
the column: cylinder 2 at its starting stroke is 3.7 mm too long to reach
its bracket).  There the solve must say so, naming the loop's constraint,
and the test confirms it independently: the assembly alone, started from
40 random configurations around the guess, never closes the loop.

The residual is the generated one (``derive``, lowered to CasADi with its
exact Jacobian, as the build does) on a geometry made runtime parameters,
evaluated by CasADi without compiling: one derivation per load, then every
case is a change of ``p``.  The solver is the engine's
:func:`cranegen.engine.statics.solve_statics`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cranegen.codegen.derive import derive
from cranegen.codegen.lower import SympyToCasadi
from cranegen.codegen.statics_residual import statics_residual
from cranegen.engine.newton import assemble
from cranegen.engine.statics import ASSEMBLY_TOLERANCE, solve_statics
from cranegen.errors import NumericalFailure
from cranegen.model import expressions
from cranegen.model.elements import Parameter, Point
from cranegen.model.file.reader import builtin_path, read_model_file

# physics-grade, and each builds a model: `make audit` and CI run these, `make test` leaves them out
pytestmark = pytest.mark.audit

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "models"
FILES = {"paper-crane": builtin_path(), **{p.stem: p for p in sorted(EXAMPLES.glob("*.toml"))}}
CASES = [(m, v) for m, path in FILES.items() for v in read_model_file(path).variants
         if not (m == "paper-crane-extra-loads" and v in ("lumped", "sphere", "box"))]  # the paper's, once
SPREAD = 0.20


def _names(value) -> set[str]:
    return expressions.names(value) if isinstance(value, str) else set()


def parametrised(model):
    """``model`` with every number of a translation and of a point position made a parameter (unit m),
    and the names of the parameters the geometry is written with (those and the new ones)."""
    new: list[Parameter] = []
    used: set[str] = set()

    def param(name: str, v, what: str):
        if isinstance(v, str):
            used.update(_names(v))
            return v
        if v == 0:
            return v  # a zero offset has no ±20 %
        new.append(Parameter(name, float(v), "m", f"{what} (made a parameter for the sweep)"))
        return name

    bodies = []
    for b in model.bodies:
        ops = []
        for k, op in enumerate(b.constant):
            if op[0] == "Tr":
                op = ("Tr", *(param(f"geom_{b.name}_B{k}_{'xyz'[a]}", v, f"B of {b.name}")
                              for a, v in enumerate(op[1:])))
            ops.append(op)
        bodies.append(dataclasses.replace(b, constant=tuple(ops)))
    points = [Point(pt.name, pt.body, tuple(param(f"geom_{pt.name}_{'xyz'[a]}", v, f"point {pt.name}")
                                             for a, v in enumerate(pt.position))) for pt in model.points]
    crane = set(model.crane_bodies)
    machine_new = tuple(p.name for p in new if not any(p.name.startswith(f"geom_{x}_") for x in
                                                       [pt.name for pt in model.points if pt.body not in crane]))
    out = dataclasses.replace(model, bodies=tuple(bodies), points=tuple(points),
                              parameters=model.parameters + tuple(new),
                              crane_parameters=model.crane_parameters + machine_new)
    geometry = sorted(used | {p.name for p in new})
    return out, geometry


class DerivedStatics:
    """The attributes of a generated module that :func:`solve_statics` reads, from a derivation."""

    def __init__(self, model):
        D = derive(model)
        S = D.sym
        n, nl = len(S.q), len(D.lambdas)
        z = ca.SX.sym("z", n + nl)
        x = ca.SX.sym("x", 2 * n + 2)
        p = ca.SX.sym("p", len(S.p))
        inputs = {**dict(zip(S.q, ca.vertsplit(z[:n]))), **dict(zip(D.lambdas, ca.vertsplit(z[n:]))),
                  **dict(zip(S.p, ca.vertsplit(p)))}
        L = SympyToCasadi(inputs)
        R = statics_residual(L.matrix(D.Q_static), L.matrix(D.Phi_static), z[:n], z[n:])
        self._statics = ca.Function("statics", [z, p], [R, ca.jacobian(R, z)])
        tin = {**dict(zip(S.q, ca.vertsplit(x[:n]))), **dict(zip(S.qd, ca.vertsplit(x[n:2 * n]))),
               **dict(zip(S.p, ca.vertsplit(p))), S.t: 0}
        self._tensions = ca.Function("tensions", [x, p], [SympyToCasadi(tin).matrix(D.tensions)])
        self.VARIANT = model.variant
        self.COORDINATES = tuple(model.coordinates)
        self.CONSTRAINTS = tuple(f"{c.name}_{'xyz'[k]}" for c in model.cut_joints for k in c.components) + \
            tuple(d.name for d in model.drives)
        assert len(self.CONSTRAINTS) == nl
        self.NEUTRAL_COORDINATES = tuple(model.neutral_coordinates)
        self.INITIAL_GUESS = tuple(model.initial_guess)
        self.PARAMETERS = {q.name: (q.default, q.unit, q.description) for q in model.parameters}
        self.ROPES = tuple(r.name for r in model.ropes)
        self.OUTPUT_SLICES = {"tensions": (0, len(self.ROPES))}

    def statics(self, z, p):
        R, J = self._statics(z, p)
        return np.asarray(R, dtype=float).ravel(), np.asarray(J, dtype=float)

    def outputs(self, x, t, p):
        return np.asarray(self._tensions(x, p), dtype=float).ravel()

    def parameters(self, **changes):
        out = np.array([v[0] for v in self.PARAMETERS.values()], dtype=float)
        for k, v in changes.items():
            out[list(self.PARAMETERS).index(k)] = v
        return out


@pytest.mark.slow
@pytest.mark.parametrize("machine,variant", CASES, ids=[f"{m}-{v}" for m, v in CASES])
def test_statics_converge_with_every_length_20_percent_off(machine, variant):
    model, geometry = parametrised(read_model_file(FILES[machine]).model(variant))
    module = DerivedStatics(model)
    base = solve_statics(module, module.parameters())
    assert base.method == "newton"  # the shipped file converges as it is
    counts = {"newton": [], "pseudo-transient": []}
    failures, impossible = [], []
    for name in geometry:
        default = module.PARAMETERS[name][0]
        for factor in (1 - SPREAD, 1 + SPREAD):
            p = module.parameters(**{name: default * factor})
            try:
                st = solve_statics(module, p)
            except NumericalFailure as err:
                if "cannot be assembled" in str(err) and _no_assembly(module, p):
                    impossible.append(f"{name} x {factor:g}")
                else:
                    failures.append(f"{name} x {factor:g}: {err}")
                continue
            assert all(t > 0 for t in st.tensions.values())
            counts[st.method].append(st.iterations + (st.newton_iterations if st.method != "newton" else 0))
    n_cases = 2 * len(geometry)
    print(f"\n{machine} {variant}: {n_cases} cases ({len(geometry)} lengths x 2); plain Newton "
          f"{len(counts['newton'])} (iterations {_spread(counts['newton'])}), pseudo-transient "
          f"{len(counts['pseudo-transient'])} (iterations incl. the failed Newton {_spread(counts['pseudo-transient'])})"
          f"; no assembly exists: {', '.join(impossible) or 'none'}")
    assert not failures, "\n".join(failures)
    assert len(geometry) >= 3
    assert len(impossible) <= 1  # only the paper crane's boom-2 hinge at -20 %


def _no_assembly(module, p, starts: int = 40) -> bool:
    """The constraints alone stay open from every one of ``starts`` random configurations around the guess."""
    n, nl = len(module.COORDINATES), len(module.CONSTRAINTS)
    rng = np.random.default_rng(5)
    for _ in range(starts):
        z = np.zeros(n + nl)
        z[:n] = np.asarray(module.INITIAL_GUESS) + rng.uniform(-1.0, 1.0, n)
        za = assemble(lambda x: module.statics(x, p), z, np.arange(n), np.arange(n, n + nl), 1e-12, 100)
        if np.max(np.abs(module.statics(za, p)[0][n:])) <= ASSEMBLY_TOLERANCE:
            return False
    return True


def _spread(values) -> str:
    return f"{min(values)}-{max(values)}, mean {np.mean(values):.1f}" if values else "-"
