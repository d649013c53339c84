"""A starting state (issue 20): the scenario's ``[initial]`` offsets and velocities, applied after the statics.

The acceptance test is a free swing of the paper crane's lumped load: every
drive held still (each stroke from its start to its start), the load swung
out by 5° about its rope point with the rope at its static stretch.  With
every damper at zero the mechanical energy stays constant to 1e-9 of the
swing's energy (no drive and no damper does work); with the rope's damping
on, the energy that leaves the machine is exactly what the rope dissipates.

The step is 0.25 ms, a quarter of the variant's default: what remains is
RK4's own dissipation of the stiff rope and support modes, which falls as
h⁵ (measured: 9.0e-9 of the swing's energy at 1 ms, 2.8e-10 at 0.5 ms,
9.2e-12 at 0.25 ms over 5 s); the test checks that order too, so the drift
is the integrator's truncation and not a leak in the equations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cranegen.engine.statics import solve_statics
from cranegen.errors import UserError
from cranegen.study.cycle.machine import builtin_machine
from cranegen.study.cycle.scenario import default_scenario, validate
from cranegen.study.cycle.run_inputs import run_parameters
from cranegen.study.cycle.simulation import simulate

SWING_DEG = 5.0
T_END = 5.0  # s, about two swings of the 1.6 m pendulum
STEP = 2.5e-4  # s


def _held(dampers: str) -> dict:
    """A scenario layout with every drive held at its start; ``dampers`` 'none' or 'rope only'."""
    machine = builtin_machine()
    strokes = {rec["key"]: [rec["display_start"]] * 2 for rec in machine.drives.values()}
    module = machine.module("lumped")
    zero = {k: 0.0 for k, (_d, unit, _t) in module.PARAMETERS.items() if unit == "N*s/m"}
    if dampers == "rope only":
        zero.pop("rope_damping")
    return {"strokes": strokes, "parameters": zero}


def _swing(layout: dict) -> tuple[dict, float]:
    """``[initial]`` offsets of a 5° swing in the x–z plane about the rope point, and the swing's energy (J)."""
    sc = validate(layout, "test", builtin_machine())
    module = builtin_machine().module("lumped")
    p = run_parameters(module, sc)
    st = solve_statics(module, p)
    names = list(module.PARAMETERS)
    # the calibrated crane's lumped rope is hang_depth long (docs/model.md)
    EA, l0 = p[names.index("rope_EA")], p[names.index("hang_depth" if "hang_depth" in names else "rope_length")]
    length = l0 * (1 + st.tensions["rope"] / EA)  # the point load hangs straight below the rope point
    a = math.radians(SWING_DEG)
    initial = {"load_x": {"offset": length * math.sin(a)}, "load_z": {"offset": length * (1 - math.cos(a))}}
    energy = sc.mass_of("lumped") * p[names.index("gravity")] * length * (1 - math.cos(a))
    return initial, energy


@pytest.fixture(scope="module")
def swings():
    out = {}
    for dampers in ("none", "rope only"):
        layout = _held(dampers)
        initial, energy = _swing(layout)
        sc = validate({**layout, "initial": initial}, "test", builtin_machine())
        out[dampers] = (simulate("lumped", sc, step=STEP, t_end=T_END), energy, initial)
        if dampers == "none":
            out["none, 2h"] = (simulate("lumped", sc, step=2 * STEP, t_end=T_END), energy, initial)
    return out


@pytest.mark.slow
def test_free_swing_without_damping_keeps_its_energy(swings):
    run, energy, initial = swings["none"]
    assert run.complete, run.failure
    E = run.column("E_mechanical")
    assert np.max(np.abs(run.column("W_constraint"))) <= 1e-9 * energy  # the held drives do no work
    assert run.column("W_dissipated")[-1] == 0.0
    drift = np.max(np.abs(E - E[0])) / energy
    assert drift <= 1e-9, drift
    E2 = swings["none, 2h"][0].column("E_mechanical")
    assert np.max(np.abs(E2 - E2[0])) / energy > 16 * drift  # RK4's truncation: about 2^5 = 32
    # it starts where [initial] put it, at rest, and swings through the rest position to the other side
    x = run.column("load_x")
    x_rest = x[0] - initial["load_x"]["offset"]
    assert abs(run.column("load_x_dot")[0]) == 0.0
    assert np.min(x - x_rest) < -0.9 * initial["load_x"]["offset"]


@pytest.mark.slow
def test_free_swing_decays_only_through_the_rope_damping(swings):
    run, energy, _ = swings["rope only"]
    assert run.complete, run.failure
    E, Wd = run.column("E_mechanical"), run.column("W_dissipated")
    assert Wd[-1] > 1e-6 * energy  # the rope's damper takes energy out of the swing
    assert np.all(np.diff(E) <= 1e-9 * energy)  # and nothing puts it back
    assert np.max(np.abs(E - E[0] + Wd)) / energy <= 1e-9


def test_initial_names_a_known_coordinate_no_drive_moves():
    with pytest.raises(UserError, match=r"initial.lod_x: unknown coordinate 'lod_x'; did you mean 'load_x'\?"):
        validate({"initial": {"lod_x": {"offset": 0.1}}}, "s.toml", builtin_machine())
    with pytest.raises(UserError, match=r"initial.z6: coordinate 'z6' is prescribed by drive d2"):
        validate({"initial": {"z6": {"offset": 0.1}}}, "s.toml", builtin_machine())
    with pytest.raises(UserError, match=r"initial.load_x.speed: unknown key.*allowed: offset \(m\), velocity"):
        validate({"initial": {"load_x": {"speed": 0.1}}}, "s.toml", builtin_machine())
    with pytest.raises(UserError, match=r"initial.load_x.offset \(m\): expected a number"):
        validate({"initial": {"load_x": {"offset": "5 cm"}}}, "s.toml", builtin_machine())
    sc = validate({"initial": {"load_psi": {"velocity": 0.5}}}, "s.toml", builtin_machine())
    assert sc.initial_for("box") == {"load_psi": (0.0, 0.5)}
    assert sc.initial_for("lumped") == {}  # a point load has no yaw
    with pytest.raises(UserError, match=r"initial.load_psi: coordinate 'load_psi' belongs to the sphere and box "
                                        r"variants, not to 'lumped'"):
        sc.check_parameters_for("lumped")


@pytest.mark.slow
def test_a_coordinate_in_a_closed_loop_cannot_be_moved():
    """psi3 is in a cut joint: the run refuses it and names the constraint and what may be moved."""
    sc = validate({"initial": {"psi3": {"offset": 0.01}}}, "s.toml", builtin_machine())
    with pytest.raises(UserError, match=r"initial.psi3: coordinate 'psi3' of lumped is held by the constraint "
                                         r"loop\d_\w.*allowed: .*base_x.*load_z"):
        simulate("lumped", sc, t_end=0.01)


def test_default_scenario_has_no_initial_section():
    """Runs without [initial] start at rest, with the data (and sweep run ids) they always had."""
    assert "initial" not in default_scenario(builtin_machine()).data
