"""Wind on the load: the drag ½ ρ C_d A |v_rel| v_rel of a box, a sphere and a lumped load; the steady tilt.

The drag is evaluated from the generator's own expressions
(:func:`cranegen.codegen.wind.drag_force`, lowered to CasADi) on a small
machine (the one-link crane of docs/model-format.md) whose load declares
wind:

* box: for the wind along each face normal — the box turned so that each of
  its three axes in turn faces the wind — the force is that face's area
  times ½ρC_d U², along the wind, to 1e-12;
* sphere: π r²; lumped: the given area; a load moving with the wind feels none;
* (slow) the lumped load's steady tilt in a steady wind, from the engine's
  statics of the generated code: the rope leans by atan(F/(mg)) within 1e-6 rad;
* a gust piece's force at time t is the steady one of the interpolated speed
  and direction (1e-12); (slow) a constant gust series runs bit for bit as the
  steady wind, and after a step gust the swing, damped by the drag itself,
  settles at the new steady tilt (1e-6 rad) with the energy balance closed.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from cranegen.codegen.kinematics import Symbols
from cranegen.codegen.energies import body_kinematics
from cranegen.codegen.wind import drag_force
from cranegen.model.file.reader import read_model_file
from derivation_cases import _evaluator

RHO, CD, U = 1.225, 1.05, 12.0

BASE = '''\
format = 1
name = "windy"
[parameters]
gravity = { default = 9.81, unit = "m/s^2" }
baumgarte_alpha = { default = 20.0, unit = "1/s" }
baumgarte_beta = { default = 20.0, unit = "1/s" }
drive_law = { default = 0, unit = "-" }
[[bodies]]
name = "link"
parent = "world"
B = [["Tr", 0, 0, 2.0], ["Rx", 90]]
joints = [{ kind = "Rz", coordinate = "luff", initial_deg = 30, unit = "rad" }]
inertia = { mass = 100.0, com = [1.5, 0, 0], principal = [0.5, 75.0, 75.0] }
[points]
tip = { body = "link", position = [3.0, 0, 0] }
[phases]
hold = [0.0, 1.0]
[[drives]]
name = "d1"
coordinate = "luff"
phase = "hold"
stroke = [30, 30]
stroke_unit = "deg"
'''

LOADS = {
    "box": ('{ drag = 1.05, box = ["size_x", 0.8, 0.6] }', '{ free = "load", position = [2.598, 0, 2.0] }',
            '{ mass = "load_mass", principal = [50.0, 80.0, 100.0] }', 'size_x = { default = 1.2, unit = "m" }\n'),
    "sphere": ('{ drag = 1.05, sphere = "radius" }', '{ free = "load", position = [2.598, 0, 2.0] }',
               '{ mass = "load_mass", principal = [64.0, 64.0, 64.0] }', 'radius = { default = 0.4, unit = "m" }\n'),
    "lumped": ('{ drag = 1.05, area = 0.8 }', '''[
    { kind = "Tx", coordinate = "load_x", initial = 2.598, unit = "m" },
    { kind = "Ty", coordinate = "load_y", initial = 0.0, unit = "m" },
    { kind = "Tz", coordinate = "load_z", initial = 2.495, unit = "m" },
]''', '{ mass = "load_mass" }', ''),
}


def model_text(kind: str) -> str:
    wind, joints, inertia, extra = LOADS[kind]
    return BASE + f'''
[loads.{kind}]
label = "{kind} in the wind"
step = 1e-4
wind = {wind}

[loads.{kind}.parameters]
load_mass = {{ default = 1000.0, unit = "kg" }}
rope_EA = {{ default = 1.2e7, unit = "N" }}
rope_damping = {{ default = 1.0e3, unit = "N*s/m" }}
{extra}
[loads.{kind}.body]
joints = {joints}
inertia = {inertia}

[loads.{kind}.points]
attachment = {{ position = [0, 0, 0] }}

[[loads.{kind}.ropes]]
name = "rope"
from = "tip"
to = "attachment"
EA = "rope_EA"
damping = "rope_damping"
length = 1.0
'''


def _drag_expression(tmp_path, kind: str, t: float = 0.0):
    """The model of a load of ``kind``, its symbols, and the drag on it (SymPy, N, world) at time ``t`` (s)."""
    path = tmp_path / f"{kind}.toml"
    path.write_text(model_text(kind))
    model = read_model_file(path).model(kind)
    sym = Symbols(model.coordinates, [p.name for p in model.parameters])
    load = tuple(b for b in model.bodies if b.name == model.load_body)
    _p, F = drag_force(model, body_kinematics(load, sym), sym)
    return model, sym, F.subs(sym.t, t)


def _drag(tmp_path, kind: str, t: float = 0.0):
    """``F(q, q̇, p)`` (N, world) of the load of ``kind`` at time ``t`` (s) and its model."""
    model, sym, F = _drag_expression(tmp_path, kind, t)
    f = _evaluator(SimpleNamespace(sym=sym), F)
    return model, (lambda q, qd, p: f(q, qd, p)[0].ravel())


def _state(model, **q):
    x = np.array(model.initial_guess, dtype=float)
    for name, v in q.items():
        x[model.coordinates.index(name)] = v
    return x


def _params(model, **over):
    values = {p.name: p.default for p in model.parameters}
    values.update(over)
    return np.array([values[p.name] for p in model.parameters])


@pytest.mark.parametrize("turn, wind_dir, face", [
    ({}, 0.0, 0.8 * 0.6),                                     # body x faces a wind along x
    ({}, math.pi / 2, 1.2 * 0.6),                             # body y faces a wind along y
    ({"load_theta": math.pi / 2}, 0.0, 1.2 * 0.8),            # Ry(90°): body z along world x faces it
    ({"load_psi": math.pi / 2}, 0.0, 1.2 * 0.6),              # yawed: body y faces a wind along x
    ({"load_psi": math.pi / 2}, math.pi, 1.2 * 0.6),          # and from the other side
])
def test_box_drag_along_each_face_normal(tmp_path, turn, wind_dir, face):
    model, F = _drag(tmp_path, "box")
    q = _state(model, **{"load_psi": 0.0, "load_theta": 0.0, "load_phi": 0.0, **turn})
    got = F(q, np.zeros_like(q), _params(model, wind_speed=U, wind_direction=wind_dir))
    want = 0.5 * RHO * CD * face * U**2 * np.array([math.cos(wind_dir), math.sin(wind_dir), 0.0])
    assert np.max(np.abs(got - want)) <= 1e-12 * np.linalg.norm(want), (got, want)


def test_box_drag_oblique_is_the_projected_faces(tmp_path):
    model, F = _drag(tmp_path, "box")
    q = _state(model, load_psi=0.0, load_theta=0.0, load_phi=0.0)
    a = math.radians(30)
    got = F(q, np.zeros_like(q), _params(model, wind_speed=U, wind_direction=a))
    area = 0.8 * 0.6 * math.cos(a) + 1.2 * 0.6 * math.sin(a)
    want = 0.5 * RHO * CD * area * U**2 * np.array([math.cos(a), math.sin(a), 0.0])
    assert np.max(np.abs(got - want)) <= 1e-12 * np.linalg.norm(want)


@pytest.mark.parametrize("kind, area", [("sphere", math.pi * 0.4**2), ("lumped", 0.8)])
def test_sphere_and_lumped_drag(tmp_path, kind, area):
    model, F = _drag(tmp_path, kind)
    q = _state(model)
    p = _params(model, wind_speed=U, wind_direction=2.0)
    got = F(q, np.zeros_like(q), p)
    want = 0.5 * RHO * CD * area * U**2 * np.array([math.cos(2.0), math.sin(2.0), 0.0])
    assert np.max(np.abs(got - want)) <= 1e-12 * np.linalg.norm(want)
    # moving with the wind: no relative wind, no force; moving against it: (2U)^2
    qd = np.zeros_like(q)
    ix = [model.coordinates.index(c) for c in ("load_x", "load_y")]
    qd[ix[0]], qd[ix[1]] = U * math.cos(2.0), U * math.sin(2.0)
    assert np.max(np.abs(F(q, qd, p))) <= 1e-12 * np.linalg.norm(want)
    assert np.allclose(F(q, -qd, p), 4 * want, rtol=1e-12, atol=0)


def test_gust_piece_is_the_steady_drag_at_its_interpolated_speed_and_direction(tmp_path):
    # U(t) = U0 + U'(t - t0), theta(t) = theta0 + theta'(t - t0): at t the force is the steady one of U(t), theta(t)
    t, t0, rate, turn = 3.25, 2.0, 1.6, -0.4
    model, F = _drag(tmp_path, "sphere", t=t)
    q = _state(model)
    got = F(q, np.zeros_like(q), _params(model, wind_speed=U, wind_direction=2.0, wind_speed_rate=rate,
                                         wind_direction_rate=turn, wind_time=t0))
    _model, F_steady = _drag(tmp_path, "sphere")
    want = F_steady(q, np.zeros_like(q), _params(model, wind_speed=U + rate * (t - t0),
                                                  wind_direction=2.0 + turn * (t - t0)))
    assert np.max(np.abs(got - want)) <= 1e-12 * np.linalg.norm(want), (got, want)


def test_calm_is_no_force(tmp_path):
    model, F = _drag(tmp_path, "box")
    q = _state(model)
    assert np.all(F(q, np.zeros_like(q), _params(model)) == 0.0)  # the default wind speed is 0


def _drag_velocity_jacobian(tmp_path, kind: str):
    """``∂F/∂q̇`` (N·s/m, world) of the load's drag, by CasADi's AD of the lowered force (as the adjoint does)."""
    import casadi as ca

    from cranegen.codegen.lower import SympyToCasadi

    model, sym, F = _drag_expression(tmp_path, kind)
    q, qd, p = (ca.SX.sym(n, len(v)) for n, v in (("q", sym.q), ("qd", sym.qd), ("p", sym.p)))
    lower = SympyToCasadi({**dict(zip(sym.q, ca.vertsplit(q))), **dict(zip(sym.qd, ca.vertsplit(qd))),
                           **dict(zip(sym.p, ca.vertsplit(p)))})
    J = ca.Function("J", [q, qd, p], [ca.jacobian(lower.matrix(F), qd)])
    return model, (lambda *x: np.asarray(J(*x), dtype=float))


@pytest.mark.parametrize("kind, area", [("sphere", math.pi * 0.4**2), ("lumped", 0.8)])
def test_drag_derivative_is_finite_in_calm_and_right_in_a_wind(tmp_path, kind, area):
    """In calm with the load at rest ∂F/∂q̇ is its limit, 0, to 1e-150 (the bare sqrt(v·v) gave NaN there); in a wind it is
    −½ρC_dA(|v| I + v vᵀ/|v|) with respect to the load's velocity, v = w − v_c."""
    model, J = _drag_velocity_jacobian(tmp_path, kind)
    q = _state(model)
    ix = [model.coordinates.index(c) for c in ("load_x", "load_y", "load_z")]
    calm = J(q, np.zeros_like(q), _params(model))
    assert np.all(np.isfinite(calm)) and np.max(np.abs(calm)) <= 1e-140  # ½ρC_dA·1e-150: the floor's root
    w = np.array([U * math.cos(0.7), U * math.sin(0.7), 0.0])
    got = J(q, np.zeros_like(q), _params(model, wind_speed=U, wind_direction=0.7))[:, ix]
    want = -0.5 * RHO * CD * area * (np.linalg.norm(w) * np.eye(3) + np.outer(w, w) / np.linalg.norm(w))
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want)), (got, want)


@pytest.mark.slow
def test_steady_tilt_of_a_lumped_pendulum(tmp_path):
    import cranegen
    from cranegen.engine.statics import solve_statics

    path = tmp_path / "lumped.toml"
    path.write_text(model_text("lumped"))
    m = cranegen.load(path).lumped
    names = list(m.COORDINATES)
    mass, g = 1000.0, 9.81
    for speed, direction in ((12.0, 0.0), (25.0, 2.0)):
        st = solve_statics(m, m.parameters(wind_speed=speed, wind_direction=direction))
        luff = st.q[names.index("luff")]
        tip = np.array([3.0 * math.cos(luff), 0.0, 2.0 + 3.0 * math.sin(luff)])
        load = np.array([st.q[names.index(c)] for c in ("load_x", "load_y", "load_z")])
        rope = tip - load
        F = 0.5 * RHO * CD * 0.8 * speed**2
        lean = math.atan2(math.hypot(rope[0], rope[1]), rope[2])
        assert abs(lean - math.atan(F / (mass * g))) <= 1e-6, (lean, math.atan(F / (mass * g)))
        # the load is blown downwind
        assert np.dot(load[:2] - tip[:2], [math.cos(direction), math.sin(direction)]) > 0


# -- gust series (a scenario's [wind] gusts = "file.csv", cranegen.study.cycle.gusts) --------------------------

def _windy_machine(tmp_path):
    """The Machine of the lumped windy model, built once into the cache."""
    from cranegen.packages import resolve
    from cranegen.study.cycle.machine import Machine

    path = tmp_path / "lumped.toml"
    path.write_text(model_text("lumped"))
    return Machine.load(resolve(path, None, log=lambda _text: None))


def _scenario(tmp_path, machine, wind: str, csv_text: str | None = None, end: float = 1.0, mass: float = 1000.0):
    from cranegen.study.cycle.scenario import load_scenario

    if csv_text is not None:
        (tmp_path / "gusts.csv").write_text(csv_text)
    path = tmp_path / "scenario.toml"
    path.write_text(f"[load]\nmass_kg = {mass!r}\n[cycle]\nhold = [0.0, {end!r}]\n[wind]\n{wind}\n")
    return load_scenario(path, machine)


@pytest.mark.slow
def test_constant_gust_series_is_the_steady_wind_bit_for_bit(tmp_path):
    # samples inside the run make pieces (rates 0, wind_time = each sample's time) and one compiled call
    # per piece: U0 + 0 (t - t0) is U0 exactly and the calls share the global step index, so the rows
    # are the steady wind's bit for bit
    from cranegen.study.cycle.simulation import simulate

    machine = _windy_machine(tmp_path)
    steady = simulate("lumped", _scenario(tmp_path, machine, "speed_m_s = 12.0\ndirection_deg = 30.0"))
    csv_text = "time_s,speed_m_s,direction_deg\n" + "".join(f"{t},12.0,30.0\n" for t in (-1.0, 0.25, 0.5, 0.731, 2))
    gusty_sc = _scenario(tmp_path, machine, 'gusts = "gusts.csv"', csv_text)
    assert [k for k, _ in gusty_sc.wind_pieces()] == [0, 250, 500, 731]
    gusty = simulate("lumped", gusty_sc)
    assert steady.complete and gusty.complete
    assert np.array_equal(steady.X, gusty.X) and np.array_equal(steady.Y, gusty.Y)
    # and the wind does act: the load hangs downwind of calm
    calm = simulate("lumped", _scenario(tmp_path, machine, "speed_m_s = 0.0"))
    assert not np.array_equal(calm.X, steady.X)


@pytest.mark.slow
def test_step_gust_settles_to_the_new_steady_tilt(tmp_path):
    # a 1 kg load under a 1 m rope in a wind that steps from 2 to 3 m/s over one recording interval
    # (1 ms) at t = 1 s. The drag's velocity term damps the swing (c = rho C_d A U, decay rate
    # c/(2m) = 1.5 1/s at 3 m/s), so after 15 s the swing of ~0.2 rad has decayed by e^-23 and
    # the rope leans by atan(F/(mg)), F = 1/2 rho C_d A U^2 at the new speed, as the steady tilt test
    # finds from the statics; before the step it hangs at the old tilt (the statics at 2 m/s).
    from cranegen.study.cycle.simulation import simulate

    machine = _windy_machine(tmp_path)
    mass, g, area = 1.0, 9.81, 0.8
    sc = _scenario(tmp_path, machine, 'gusts = "gusts.csv"', "time_s,speed_m_s\n0,2.0\n1.0,2.0\n1.001,3.0\n",
                   end=16.0, mass=mass)
    run = simulate("lumped", sc)
    assert run.complete, run.failure
    names = list(run.state_names)

    def lean(row):
        luff = run.X[row, names.index("luff")]
        tip = np.array([3.0 * math.cos(luff), 0.0, 2.0 + 3.0 * math.sin(luff)])
        load = np.array([run.X[row, names.index(c)] for c in ("load_x", "load_y", "load_z")])
        rope = tip - load
        return math.atan2(math.hypot(rope[0], rope[1]), rope[2])

    def tilt(U):
        return math.atan(0.5 * RHO * CD * area * U**2 / (mass * g))

    before, after = lean(int(round(0.999 / sc.record_interval))), lean(-1)
    assert abs(before - tilt(2.0)) <= 1e-6, (before, tilt(2.0))
    assert abs(after - tilt(3.0)) <= 1e-6, (after, tilt(3.0))
    assert tilt(3.0) - tilt(2.0) > 0.1  # the step is a change the test can see
    # the load was at rest at the new tilt: no swing left
    v = [run.X[-1, names.index(f"{c}_dot")] for c in ("load_x", "load_y", "load_z")]
    assert np.max(np.abs(v)) <= 1e-6
    # the wind's work on the load (its power in P_dissipated, with the gust's own U(t)) closes the balance
    audit = run.audit()
    assert audit["energy_balance_max_abs_J"] <= 1e-9 * abs(audit["dissipated_J"]), audit


@pytest.mark.slow
def test_simulate_many_runs_a_gust_series_as_simulate_does(tmp_path):
    # the batched block holds each lane's parameters through a call: a gust scenario runs on its own
    from cranegen.study.cycle.simulation import simulate, simulate_many

    machine = _windy_machine(tmp_path)
    gusty = _scenario(tmp_path, machine, 'gusts = "gusts.csv"', "time_s,speed_m_s,direction_deg\n0,5,0\n0.5,9,40\n")
    (one,) = simulate_many("lumped", [gusty])
    alone = simulate("lumped", gusty)
    assert one.complete and np.array_equal(one.X, alone.X)
    # and the gust did change the run: the steady wind of its first sample differs
    steady = simulate("lumped", _scenario(tmp_path, machine, "speed_m_s = 5.0"))
    assert not np.array_equal(steady.X, alone.X)
