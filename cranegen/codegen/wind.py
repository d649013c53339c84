"""Wind on the load: aerodynamic drag at its centre of mass (only for a load that declares ``wind``).

``F = ½ ρ C_d A |v_rel| v_rel`` (N), ``v_rel = w − v_c`` (m/s), with the wind
``w = U(t) (cos θ(t), sin θ(t), 0)`` and ``v_c`` the velocity of the load's
centre of mass.  Speed and direction are affine in time,

    U(t) = U₀ + U̇ (t − t₀),    θ(t) = θ₀ + θ̇ (t − t₀)

(``wind_speed`` U₀ in m/s, ``wind_direction`` θ₀ in rad, ``wind_speed_rate``
U̇ in m/s², ``wind_direction_rate`` θ̇ in rad/s, ``wind_time`` t₀ in s): a
steady wind has U̇ = θ̇ = 0, and the runtime steps a gust time series as
one such piece per interval between its samples
(:mod:`cranegen.study.cycle.gusts`), so the wind is the series' linear
interpolant in time.  The area ``A`` (m²) the load shows the relative wind, times ``|v_rel|``:

* box (edges ``a_x, a_y, a_z`` along its body axes ``e_x, e_y, e_z``): the faces
  projected on the plane normal to ``v_rel``,
  ``A |v_rel| = a_y a_z |e_x·v_rel| + a_x a_z |e_y·v_rel| + a_x a_y |e_z·v_rel|``
  — for the wind along a face normal, that face's area times ``|v_rel|``;
* sphere of radius ``r``: ``A = π r²``;
* lumped: ``A`` given.

The force acts at the centre of mass (the centre of pressure of a symmetric
body in a uniform flow): a wrench ``(F, p_c × F)`` on the load.  It is in the
statics too (at rest ``v_c = 0``: the steady wind tilts the hanging load;
the statics take the wind at ``t = t₀``, i.e. ``U₀, θ₀``).
The wind is not a conservative force: its power ``F·v_c`` enters the energy
balance as negative dissipation (``P_dissipated −= F·v_c``), so
``E − E₀ = W_constraint − W_dissipated`` still closes.
"""

from __future__ import annotations

import sympy as sp

from ..model.elements import Model
from .forces import ForceContribution, point_wrench
from .kinematics import FrameKinematics, Symbols, point_position, point_velocity
from .lower import hold_entries

#: m²/s², added under the square root of |v_rel| (see :func:`drag_force`)
SPEED_FLOOR_SQUARED = sp.Float("1e-300")


def drag_force(model: Model, kin: dict[str, FrameKinematics], sym: Symbols, at_rest: bool = False):
    """``(p_c, F)``: the world centre of mass of the load (m) and the drag on it (N)."""
    P = sym.by_name
    w = model.wind
    body = model.body(model.load_body)
    frame = kin[body.name]
    p = point_position(frame, [sym.expr(v) for v in body.inertia.com])
    if at_rest:  # the statics have no time: the wind at the piece's start t0
        U, th = P["wind_speed"], P["wind_direction"]
    else:
        elapsed = sym.t - P["wind_time"]
        U = P["wind_speed"] + P["wind_speed_rate"] * elapsed
        th = P["wind_direction"] + P["wind_direction_rate"] * elapsed
    wind = sp.Matrix([U * sp.cos(th), U * sp.sin(th), 0])
    v_rel = wind if at_rest else hold_entries(wind - point_velocity(frame, p))
    # |v_rel| as sqrt(v·v + 1e-300): at v_rel = 0 (calm, the load at rest) sqrt'(0) is infinite and AD
    # gives ∂F/∂q̇ = ∞·0 = NaN (the optimiser's adjoint differentiates F); with the tiny floor the
    # derivative is its true limit, 0. The floor is below half an ulp of v·v for every |v_rel| above
    # 1e-142 m/s, so the force is the same to the bit wherever there is wind.
    speed = sp.sqrt((v_rel.T * v_rel)[0, 0] + SPEED_FLOOR_SQUARED)
    dims = [sym.expr(d) for d in w.dims]
    if w.shape == "box":
        R = frame.T[:3, :3]
        faces = (dims[1] * dims[2], dims[0] * dims[2], dims[0] * dims[1])
        area_speed = sp.Add(*[faces[a] * sp.Abs((R[:, a].T * v_rel)[0, 0]) for a in range(3)])
    elif w.shape == "sphere":
        area_speed = sp.pi * dims[0] ** 2 * speed
    else:
        area_speed = dims[0] * speed
    F = hold_entries(P["air_density"] * P["drag_coefficient"] * area_speed * v_rel / 2)
    return p, F


def wind_forces(model: Model, kin: dict[str, FrameKinematics], sym: Symbols) -> ForceContribution:
    """The drag as wrenches on the load (dynamics and statics) and its power as negative dissipation."""
    out = ForceContribution()
    p, F = drag_force(model, kin, sym)
    p0, F0 = drag_force(model, kin, sym, at_rest=True)
    body = model.load_body
    out.wrenches.append(point_wrench(body, p, F))
    out.wrenches_static.append(point_wrench(body, p0, F0))
    v = point_velocity(kin[body], p)
    out.dissipation.append(-(F.T * v)[0, 0])
    return out
