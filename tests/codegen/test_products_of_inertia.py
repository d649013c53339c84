"""Products of inertia (issue 20): a full central tensor in a body's ``inertia``.

The check is physical: a body whose tensor ``I_c = R D Rᵀ`` is written with
products must move exactly like the same body written the old way, with
its principal moments ``D`` in a frame turned by ``R`` (a fixed child body
with a rotated ``B``).  Both models are derived (no compiling) and ``M``,
``e``, ``Q`` and the kinetic energy compared at seeded random states: the
rotated-frame model uses no product term anywhere, so the product code of
the composite-rigid-body ``M``, the Newton–Euler ``e`` and the world
pseudo-inertia (kinetic energy) is checked against a route without it.
The rigid load with products is checked by the two routes of ``M`` and
``e`` that the generator has (CRBA and Newton–Euler against the world
pseudo-inertias), and the description's tensor against the pseudo-inertia.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cranegen.codegen.derive import derive
from cranegen.codegen.energies import composite_bias_forces, composite_mass_matrix
from cranegen.model.file.reader import read_model_file
from derivation_cases import _evaluator

D_PRINCIPAL = (40.0, 25.0, 55.0)  # kg m², principal moments of the counterweight
TURN = (("Rz", 30.0), ("Rx", 20.0), ("Ry", -15.0))  # its principal axes in the arm frame, degrees


def _rot(axis: str, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]), "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def tensor() -> np.ndarray:
    R = np.eye(3)
    for op, deg in TURN:
        R = R @ _rot(op[1].lower(), deg)
    return R @ np.diag(D_PRINCIPAL) @ R.T


MACHINE = '''\
format = 1
name = "tilting-arm"

[parameters]
gravity = { default = 9.81, unit = "m/s^2" }
baumgarte_alpha = { default = 20.0, unit = "1/s" }
baumgarte_beta = { default = 20.0, unit = "1/s" }
drive_law = { default = 0, unit = "-" }

[[bodies]]
name = "yoke"
parent = "world"
B = [["Tr", 0, 0, 2.0]]
joints = [{ kind = "Rz", coordinate = "slew", initial_deg = 10, unit = "rad" }]
inertia = { mass = 80, com = [0.1, 0, 0.1], principal = [3.0, 4.0, 5.0] }

[[bodies]]
name = "arm"
parent = "yoke"
B = [["Tr", 0, 0, 0.3]]
joints = [{ kind = "Ry", coordinate = "tilt", initial_deg = -20, unit = "rad" }]
inertia = { mass = 120, com = [1.2, 0, 0], principal = [1.0, 50.0, 50.0] }

[[bodies]]
name = "weight"
parent = "arm"
$WEIGHT

[points]
tip = { body = "arm", position = [2.5, 0, 0] }

[phases]
move = [0.0, 1.0]

[[drives]]
name = "d1"
coordinate = "slew"
phase = "move"
stroke = [10, 40]
stroke_unit = "deg"

[loads.crate]
label = "crate with products of inertia"
step = 1e-3

[loads.crate.parameters]
load_mass = { default = 300.0, unit = "kg" }
crate_Ixy = { default = 4.0, unit = "kg*m^2" }
rope_EA = { default = 1.0e7, unit = "N" }
rope_damping = { default = 1.0e3, unit = "N*s/m" }

[loads.crate.body]
name = "crate"
joints = { free = "crate", position = [2.3, 0, 0.5], angles_deg = [5, 3, -2] }
inertia = { mass = "load_mass", com = [0.05, -0.02, 0.1], principal = [30, 40, 50], products = ["crate_Ixy", -3.0, 2.5] }

[loads.crate.points]
eye = { position = [0, 0, 0.4] }

[[loads.crate.ropes]]
name = "rope"
from = "tip"
to = "eye"
EA = "rope_EA"
damping = "rope_damping"
length = 1.0
'''


def _models(tmp_path):
    I = [[float(x) for x in row] for row in tensor()]
    products = f"[{I[0][1]!r}, {I[0][2]!r}, {I[1][2]!r}]"
    with_products = (f'B = [["Tr", 1.0, 0.1, 0.2]]\ninertia = {{ mass = 90, com = [0.1, -0.2, 0.05], '
                     f'principal = [{I[0][0]!r}, {I[1][1]!r}, {I[2][2]!r}], products = {products} }}')
    turned = ", ".join(f'["{op}", {deg!r}]' for op, deg in TURN)
    rotated = (f'B = [["Tr", 1.0, 0.1, 0.2], {turned}]\n'
               # the same centre of mass, written in the turned frame: c' = Rᵀ c
               f'inertia = {{ mass = 90, com = {_turned_com(I)}, principal = [{", ".join(map(repr, D_PRINCIPAL))}] }}')
    out = []
    for name, weight in (("products.toml", with_products), ("rotated.toml", rotated)):
        path = tmp_path / name
        path.write_text(MACHINE.replace("$WEIGHT", weight))
        out.append(read_model_file(path).model("crate"))
    return out


def _turned_com(_I) -> str:
    R = np.eye(3)
    for op, deg in TURN:
        R = R @ _rot(op[1].lower(), deg)
    c = R.T @ np.array([0.1, -0.2, 0.05])
    return "[" + ", ".join(repr(float(x)) for x in c) + "]"


@pytest.fixture(scope="module")
def derived(tmp_path_factory):
    a, b = _models(tmp_path_factory.mktemp("products"))
    return (a, derive(a)), (b, derive(b))


def _states(model, seed: int, n: int = 8):
    rng = np.random.default_rng(seed)
    q0 = np.array(model.initial_guess, dtype=float)
    p = np.array([p.default for p in model.parameters], dtype=float)
    for _ in range(n):
        yield q0 + rng.uniform(-0.5, 0.5, q0.size), rng.normal(0.0, 1.0, q0.size), p


def test_products_equal_the_rotated_principal_frame(derived):
    """M, e, Q and E_k of the body with products = those of its principal frame turned (to 1e-12)."""
    (A, DA), (B, DB) = derived
    assert A.coordinates == B.coordinates and A.body("weight").inertia.has_products
    fa = _evaluator(DA, DA.M, DA.e, DA.Q, DA.kinetic_energy * np.ones((1, 1)))
    fb = _evaluator(DB, DB.M, DB.e, DB.Q, DB.kinetic_energy * np.ones((1, 1)))
    for q, qd, p in _states(A, 7):
        for x, y in zip(fa(q, qd, p), fb(q, qd, p)):
            assert np.max(np.abs(x - y)) <= 1e-12 * max(1.0, np.max(np.abs(y)))
        M = fa(q, qd, p)[0]
        np.linalg.cholesky(M)  # symmetric positive definite
        assert np.max(np.abs(M - M.T)) <= 1e-14 * np.max(np.abs(M))


def test_products_change_the_motion(derived):
    """The products matter: the same body without them (principal moments only) has another M."""
    (A, DA), _ = derived
    crate = A.body("crate").inertia
    assert crate.products == ("crate_Ixy", -3.0, 2.5)
    f = _evaluator(DA, DA.M)
    q, qd, p = next(_states(A, 3))
    p0 = p.copy()
    p0[[x.name for x in A.parameters].index("crate_Ixy")] = 0.0
    assert np.max(np.abs(f(q, qd, p)[0] - f(q, qd, p0)[0])) > 0.1  # kg m², of a 4 kg m² product


def test_crba_and_newton_euler_equal_the_world_pseudo_inertias_with_products(derived):
    """The generated M (CRBA) and e (Newton–Euler) against the composite world pseudo-inertia sums."""
    (A, DA), _ = derived
    S = DA.sym
    bodies = tuple(A.bodies)
    ref = _evaluator(DA, composite_mass_matrix(bodies, S), composite_bias_forces(bodies, S))
    gen = _evaluator(DA, DA.M, DA.e)
    for q, qd, p in _states(A, 11):
        for x, y in zip(gen(q, qd, p), ref(q, qd, p)):
            assert np.max(np.abs(x - y)) <= 1e-11 * max(1.0, np.max(np.abs(y)))


def test_description_carries_the_full_tensor(derived):
    from cranegen.model.describe import describe

    (A, _), _ = derived
    w = next(b for b in describe(A)["bodies"] if b["name"] == "weight")
    I = np.array(w["inertia_com"])
    assert np.allclose(I, tensor(), rtol=0, atol=1e-12)
    H = np.array(w["pseudo_inertia"])
    c, m = np.array(w["com"]), w["mass"]
    assert np.allclose(H[:3, :3], 0.5 * np.trace(I) * np.eye(3) - I + m * np.outer(c, c), rtol=0, atol=1e-12)
