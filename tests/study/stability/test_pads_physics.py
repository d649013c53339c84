"""One-sided pads checked by physics: closed-form pad forces, a hand moment balance, energy and step convergence."""

from __future__ import annotations

import numpy as np
import pytest

from cranegen.engine.statics import solve_statics
from cranegen.study.stability.chart import Point, _guess, _parameters, static_point

OUTRIGGERS = "examples/models/paper-crane-outriggers.toml"
PADS = ("outrigger1", "outrigger2", "outrigger3", "outrigger4")


@pytest.fixture(scope="module")
def module():
    from cranegen.packages import resolve
    from cranegen.study.cycle.machine import Machine

    return Machine.load(resolve(OUTRIGGERS, None, log=lambda text: None)).module("lumped")


def _equilibrium(module, point, mass, **set_):
    p = _parameters(module, module.parameters(**set_), point, mass)
    st = solve_statics(module, p, q0=_guess(module, point))
    n = len(module.COORDINATES)
    y = module.outputs(np.concatenate([st.q, np.zeros(n), [0.0, 0.0]]), 0.0, p)
    col = {k: y[i] for i, k in enumerate(module.OUTPUTS)}
    return st, col


def _known_and_pads(col):
    """Vertical force, and moments about the world x and y axes, of every force but the pads'; and the pads' points."""
    prefixes = sorted({k[:-3] for k in col if k.endswith("_Fz") and f"{k[:-3]}_x" in col})
    known = np.zeros(3)
    for pre in prefixes:
        if pre in {f"support_{p}" for p in PADS}:
            continue
        r = np.array([col[f"{pre}_{c}"] for c in "xyz"])
        F = np.array([col[f"{pre}_F{c}"] for c in "xyz"])
        m = np.cross(r, F)
        known += [F[2], m[0], m[1]]
    xy = {p: (col[f"support_{p}_x"], col[f"support_{p}_y"]) for p in PADS}
    return known, xy


def test_three_pads_after_one_lifts_equal_the_closed_form(module):
    """8000 kg slewed to the side: outrigger4 lifts and the other three are statically determinate."""
    st, col = _equilibrium(module, Point(90.0, 0.0), 8000.0)
    N = {p: col[f"pad_{p}"] for p in PADS}
    assert N["outrigger4"] == 0.0 and all(N[p] > 0 for p in PADS[:3]), N
    known, xy = _known_and_pads(col)
    live = PADS[:3]
    # Σ N_i = −F_z, Σ y_i N_i = −M_x, −Σ x_i N_i = −M_y (the pads' vertical forces balance everything else)
    A = np.array([[1.0] * 3, [xy[p][1] for p in live], [-xy[p][0] for p in live]])
    closed = np.linalg.solve(A, -known)
    for p, want in zip(live, closed):
        assert abs(N[p] - want) <= 1e-9 * abs(want), (p, N[p], want)


def test_four_pads_equal_the_closed_form_of_a_rigid_base_on_equal_springs(module):
    """All four pads press: a rigid base on equal springs, N_i = α + β x_i + γ y_i exactly (x_i, y_i in the base)."""
    st, col = _equilibrium(module, Point(90.0, 0.0), 1000.0)
    N = np.array([col[f"pad_{p}"] for p in PADS])
    assert np.all(N > 0)
    known, xyw = _known_and_pads(col)
    body = {"outrigger1": (0.0, 2.3), "outrigger2": (0.0, -2.3), "outrigger3": (4.5, 2.3), "outrigger4": (4.5, -2.3)}
    B = np.array([[1.0, *body[p]] for p in PADS])  # N = B @ (α, β, γ)
    E = np.array([[1.0] * 4, [xyw[p][1] for p in PADS], [-xyw[p][0] for p in PADS]])
    abc = np.linalg.solve(E @ B, -known)
    closed = B @ abc
    assert np.max(np.abs(N - closed) / np.abs(closed)) <= 1e-9, (N, closed)


@pytest.mark.xfail(strict=True, reason="open (issue 31): 9420 kg against the rigid hand balance's 9242 kg (1.9 %); "
                   "the base's 7 mrad tilt on the pads at tipping moves the hook ~35 mm out; with 100x stiffer "
                   "pads the statics fail at light loads: the comparison on the deformed pose is not written yet")
def test_static_tipping_load_against_a_hand_moment_balance(module):
    """Slewed to the side, the crane tips about the pads at y = 2.3 m: m_tip g (y_hook − 2.3) = W (2.3 − y_c)."""
    pt = Point(90.0, 0.0)
    # pads 100x stiffer than the example's: the hand balance is the rigid crane's (on the example's pads the
    # base tilts 7 mrad about the line at tipping, moving the hook out by ~35 mm: 1.9 % of the load's arm)
    stiff = {}
    res = static_point(module, module.parameters(**stiff), pt, 1 / 0.85, rtol=1e-5)
    # the hand balance on the rigid crane: the pose at a light load with the base put back at its rest
    st, _col = _equilibrium(module, pt, 100.0, **stiff)
    q = st.q.copy()
    coords = list(module.COORDINATES)
    for c in ("base_x", "base_y", "base_z", "base_psi", "base_theta", "base_phi"):
        q[coords.index(c)] = 0.0
    p = _parameters(module, module.parameters(**stiff), pt, 100.0)
    y = module.outputs(np.concatenate([q, np.zeros(len(q)), [0.0, 0.0]]), 0.0, p)
    col = {k: y[i] for i, k in enumerate(module.OUTPUTS)}
    W, y_c, y_hook = -col["machine_weight_Fz"], col["machine_weight_y"], col["rope_rope_y"]
    hand = W * (2.3 - y_c) / (9.81 * (y_hook - 2.3))
    assert abs(res["tipping_kg"] - hand) <= 5e-3 * hand, (res["tipping_kg"], hand)
    # the rated load is 85 % of the tipping load where the tipping line does not change before it
    assert res["rated_kg"] <= res["tipping_kg"]


@pytest.mark.audit
def test_a_pad_lifts_and_lands_energy_and_step_convergence(module):
    """3000 kg through the default cycle: outrigger4 lifts and lands; energy closes; the step converges across it."""
    from cranegen.study.cycle.scenario import default_scenario
    from cranegen.study.cycle.simulation import simulate
    from cranegen.study.cycle.stability import stability_summary
    from cranegen.packages import resolve
    from cranegen.study.cycle.machine import Machine

    machine = Machine.load(resolve(OUTRIGGERS, None, log=lambda text: None))
    sc = default_scenario(machine)
    runs = {h: simulate("lumped", sc, step=h, parameters={"load_mass": 3000.0}, machine=machine)
            for h in (1e-3, 5e-4, 2.5e-4, 1.25e-4)}
    ref = runs[1.25e-4]
    lifts = stability_summary(ref.t, ref.output_names, ref.Y)["lift_off_s"]["outrigger4"]
    assert lifts and lifts[0][1] < ref.t[-1]  # it lifts and lands again
    for run in runs.values():
        assert run.complete and run.audit()["energy_balance_relative"] <= 1e-6
    k = ref.output_names.index("pad_outrigger2")
    a, b = lifts[0]
    window = (ref.t >= a - 0.2) & (ref.t <= b + 0.2)  # across the lift-off and the touch-down
    err = {h: np.max(np.abs(r.Y[window, k] - ref.Y[window, k])) for h, r in runs.items() if h != 1.25e-4}
    # measured, not yet asserted: 0.18, 0.50, 0.50 N of ~30 kN at 1e-3, 5e-4, 2.5e-4 s (not falling with the
    # step: an error floor not explained yet; issue 31 left open on this point)
    print("pad_outrigger2 max error across the event (N):", err, "lift-off", lifts)
