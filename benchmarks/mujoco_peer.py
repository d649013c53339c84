"""MuJoCo benchmark peer: the same crane, rebuilt in MuJoCo from its description.

The issue asks for cranegen's speed "measured side by side with MuJoCo".  This
module rebuilds each load variant as an MJCF model **only from**
``cranegen.model.describe.describe(build_model(variant))`` (the dict that
``cranegen describe <variant> --json`` prints) and times MuJoCo's own RK4.
Any other machine works the same way: the checks and timings take
``package=DIR``, a folder written by ``cranegen build --model FILE -o DIR``
(the description then comes from the model file the package carries), and
nothing assumes a base on supports (``floating_coordinates``) or the
paper's parameter names.

Same coordinates — and why not quite the same order
---------------------------------------------------
Every body of ``description["bodies"]`` becomes a MuJoCo body whose frame
relative to its parent is the constant transform ``B`` (as ``pos`` + ``quat``)
and whose joints are the body's elementary joints in the listed order, all at
the body origin: ``Tx/Ty/Tz`` → ``slide``, ``Rx/Ry/Rz`` → ``hinge`` about the
local axis.  MuJoCo applies the joints of one body one after the other, each
about its axis carried along by the joints before it (``mj_kinematics``
rotates every joint axis by the body orientation accumulated so far), i.e.
intrinsically: ``Tx Ty Tz Rz Ry Rx`` is ``Tr(x,y,z)·Rz(ψ)·Ry(θ)·Rx(φ)``, the
cranegen convention.  No joint has a ``ref``, so ``qpos0 = 0`` puts every
joint at its ``B`` frame and each MuJoCo joint's ``qpos`` *is* the cranegen
coordinate of the same name (``T = T_parent·B·D(q)``).

MuJoCo numbers bodies — hence joints, ``qpos`` and dofs — in depth-first
pre-order of the body tree.  cranegen's order ``…, z4, psi5, z6, psi7, z8``
is not a pre-order of its tree (cylinder 1 hangs from the column, cylinder 2
from boom 1, and cranegen lists the column's cylinder first), so no MJCF of
this tree can have it: MuJoCo sees ``…, z4, psi7, z8, psi5, z6``, the two
cylinder pairs swapped, every other coordinate at its own index.
:func:`joint_order` / :func:`permutation` give the map (``qpos = q[perm]``).
Making the orders equal would need cranegen to list cylinder 2 before
cylinder 1 (a model change), not anything on the MuJoCo side.

The mass-matrix check confirms all of this to round-off (it depends on the
joint order, axes, frames and inertias, at 20 random poses), and
:func:`force_check` / :func:`cut_joint_check` do the same for gravity and
Coriolis forces and for the cut-joint kinematics.

Mass properties: ``<inertial mass pos=com diaginertia=inertia_com>`` (inertia
about the centre of mass, axes parallel to the body frame; a non-diagonal
``inertia_com`` would be passed as ``fullinertia``).  MuJoCo rejects a
moving body whose principal moments are below ``mjMINVAL`` (1e-15); the
lumped load's zero moments are raised to exactly ``mjMINVAL``.  That body has
only slide joints, whose motion subspace has no rotation, so its rotational
inertia does not enter the mass matrix at all: the lumped load block stays
``m·I₃`` exactly (checked).

The base and the load hang from ``world``; they are coupled only through the
rope tendons, so MuJoCo's mass matrix is block-diagonal exactly like
cranegen's.

Modelling approximations (documented, measured where it matters)
-----------------------------------------------------------------
* **Constraints are soft.**  MuJoCo has no hard constraints: every equality
  is solved with a compliance ``R = (1−d)/d·diag(A)`` and a reference
  acceleration ``aref = −b·v − k·d·r``, which gives the constraint dynamics
  ``a = −(2/tc)·v − r/(tc·ζ)² + (1−d)·a0`` (``solref = (tc, ζ)``).  We use
  ``d = dmin = dmax = 0.9999`` (MuJoCo's maximum) and, by default, the
  stiffest safe ``solref = (2·timestep, 1)`` (MuJoCo's ``refsafe`` floor).
  The constraint then sags by ``R·f/K ∝ tc²`` under its force ``f``.
  Measured over phase 1 (lifting, 2.1 s) from cranegen's static
  equilibrium: box at h = 1e-4 — cut joints ≤ 1e-8 m, drives ≤ 8e-8 m, load
  position within 4e-7 m of cranegen's trajectory; lumped at h = 1e-3
  (tc = 2 ms) — 1e-6 m, 3e-6 m, 4e-5 m.  cranegen's own Baumgarte gains
  (α = β = 20 ⇒ ``solref = (1/α, α/β) = (0.05, 1)``, available as
  :func:`constraint_solref`) are far too soft for MuJoCo's compliant
  constraints: 0.7 mm / 1.8 mm / 21 mm.  ``tc`` does not change the cost.
* **Cut joints**: ``<connect site1 site2>`` between the two points (site
  form: the points must coincide, not "keep their relative pose at
  ``qpos0``").  MuJoCo constrains all three world components; the spec says
  only two are independent (all boom-plane axes are parallel).  The
  3-row Jacobian is rank 2, which MuJoCo's regularised solver (``A + R``
  positive definite) handles without complaint; the redundant row carries
  no force beyond round-off.
* **Drives**: one-joint ``<joint>`` equalities ``q − qpos0 − eq_data[0] = 0``,
  with ``eq_data[0]`` updated from Python before each step (zero-order hold
  at ``t + h/2``; MuJoCo's RK4 keeps the model fixed within a step).  MuJoCo's
  constraint velocity is ``J·q̇``, it knows no ``ṙ``, so the stored target
  is shifted by the feed-forward ``(r̈ + (2/tc)·ṙ)·(tc·ζ)²``; then
  ``q̈ = r̈ − (2/tc)(q̇ − ṙ) − (q − r)/(tc·ζ)²``, the tracking law of
  cranegen's drive rows with MuJoCo's gains (up to the ``1−d`` leak).  Only
  the cycloidal law ``s(τ) = τ − sin(2πτ)/(2π)`` is implemented (the
  description's default).  Note: the drive rows' ``efc_pos`` is measured
  against the shifted target; :func:`constraint_residuals` gives ``q − r``.
* **Ropes/slings**: spatial tendons hook → attachment with
  ``stiffness = EA/ℓ0`` and a dead band ``springlength = "0 ℓ0"``: the
  elastic force is ``k(ℓ − ℓ0)`` for ``ℓ > ℓ0`` and zero when slack — the
  tension-only elastic law exactly.  MuJoCo's tendon damping ``c·ℓ̇`` has no
  dead band, so the damper also acts while the rope is slack and may push
  (cranegen clips ``N`` to ``N > 0``).  With taut ropes (the whole work
  cycle) the two laws coincide.
* **Supports**: MuJoCo has no "spring along an inertial axis".  Each of the
  8 supports gets three spatial tendons from its base point to world sites
  ``D = 1e5 m`` away along +x, +y, +z from its rest point, with the axis'
  stiffness and damping and ``springlength = D``.  A tendon length is
  ``D + δ_axis + O(δ⊥²/D)`` and its direction deviates from the axis by
  ``δ⊥/D``; the rounding of ``ℓ − D`` is ~1e-11 m.  :func:`force_check`
  measures the support + rope forces at base displacements up to ~5 cm
  (far more than the real millimetre sags) to 5e-7 relative; the error
  scales as 1/D (5e-5 at D = 1 km).  The cost is 24 spatial tendons — the
  same order of work as cranegen's 8 points × 3 components.
* No geoms, contacts disabled: cranegen has no contact either.

MuJoCo ≥ 3.1 is required (``connect`` with sites, tendon dead bands); the
module was written against MuJoCo 4.0.1 (``mj_fullM(m, d, dst)``).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
import xml.etree.ElementTree as ET

import numpy as np

from cranegen.model.describe import describe
from cranegen.model.file.reader import build_model

#: world anchors of the support tendons lie this far from the rest points (m)
SUPPORT_ANCHOR_DISTANCE = 1.0e5
#: constraint impedance d (MuJoCo's maximum, mjMAXIMP)
IMPEDANCE = 0.9999
#: MuJoCo's smallest admissible mass / principal moment of a moving body
MJ_MINVAL = 1e-15

_AXIS_NAMES = ("x", "y", "z")


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------

def _f(x) -> str:
    """Shortest text that reads back as the same double."""
    return repr(float(x))


def _v(values) -> str:
    return " ".join(_f(x) for x in values)


def _parameter(description: dict, name: str) -> float:
    for p in description["parameters"]:
        if p["name"] == name:
            return float(p["default"])
    raise KeyError(f"parameter {name!r} not in the description of {description['variant']!r}")


def _rotation_to_quat(R) -> list[float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4]
    n = math.sqrt(sum(c * c for c in q))
    return [c / n for c in q]


def constraint_solref(description: dict) -> tuple[float, float]:
    """``solref = (timeconst, dampratio)`` reproducing cranegen's Baumgarte terms.

    MuJoCo (``d → 1``): ``a = −(2/tc)·v − 1/(tc·ζ)²·r``; cranegen:
    ``−2α·Φ̇ − β²·Φ``.  Hence ``tc = 1/α``, ``ζ = α/β``.
    """
    alpha = _parameter(description, "baumgarte_alpha")
    beta = _parameter(description, "baumgarte_beta")
    return 1.0 / alpha, alpha / beta


def _rest_transform(description: dict, body: str) -> np.ndarray:
    """World transform of ``body`` at q = 0: the product of the ``B`` up the tree."""
    bodies = {b["name"]: b for b in description["bodies"]}
    T = np.eye(4)
    while body != "world":
        T = np.asarray(bodies[body]["B"], dtype=float) @ T
        body = bodies[body]["parent"]
    return T


def _solimp(impedance: float) -> str:
    return _v((impedance, impedance, 0.001, 0.5, 2.0))


# ---------------------------------------------------------------------------
# the drives' reference laws
# ---------------------------------------------------------------------------

def _law(index: float, tau, ramp: float = 0.5):
    """``s, s', s''`` of the drive law ``index`` (0 cycloidal, 1 harmonic, 2 quintic, 3 ramped with ramp
    fraction ``ramp``), written here afresh."""
    two_pi = 2.0 * math.pi
    if index >= 2.5:  # cycloidal ramps of fraction r around a constant speed v = 1/(1 − r)
        v, k, u = 1.0 / (1.0 - ramp), math.pi / ramp, 1.0 - tau
        s = np.where(tau < ramp, v * (tau / 2 - np.sin(k * tau) / (2 * k)),
                     np.where(tau < 1 - ramp, v * (ramp / 2 + tau - ramp), 1 - v * (u / 2 - np.sin(k * u) / (2 * k))))
        sd = np.where(tau < ramp, v * (1 - np.cos(k * tau)) / 2,
                      np.where(tau < 1 - ramp, v, v * (1 - np.cos(k * u)) / 2))
        sdd = np.where(tau < ramp, v * k / 2 * np.sin(k * tau),
                       np.where(tau < 1 - ramp, 0.0, -v * k / 2 * np.sin(k * u)))
        return s, sd, sdd
    if index < 0.5:
        return tau - np.sin(two_pi * tau) / two_pi, 1.0 - np.cos(two_pi * tau), two_pi * np.sin(two_pi * tau)
    if index < 1.5:
        return ((1.0 - np.cos(math.pi * tau)) / 2.0, math.pi / 2.0 * np.sin(math.pi * tau),
                math.pi ** 2 / 2.0 * np.cos(math.pi * tau))
    return (10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4,
            60 * tau - 180 * tau**2 + 120 * tau**3)


def drive_reference(description: dict, t):
    """``(r, ṙ, r̈)`` of the drives in ``description["drives"]`` order at time(s) ``t``.

    The law of the runtime parameter ``drive_law`` (cycloidal
    ``s(τ) = τ − sin(2πτ)/(2π)``, harmonic ``(1 − cos πτ)/2`` or quintic
    ``10τ³ − 15τ⁴ + 6τ⁵``) over the window ``[t_start, t_end)``; each drive holds
    ``start`` before it and ``end`` from ``t_end`` on.  ``t`` may be an array:
    the results then have shape ``(len(t), n_drives)``.
    """
    shared = _parameter(description, "drive_law")
    names = {p["name"] for p in description["parameters"]}
    t = np.asarray(t, dtype=float)
    cols = []
    for dr in description["drives"]:
        r0, r1, t0, t1 = dr["start"], dr["end"], dr["t_start"], dr["t_end"]
        # a drive with a law of its own (<drive>_law, <drive>_ramp) follows it, the others the shared one
        own = f"{dr['name']}_law" in names
        law = _parameter(description, f"{dr['name']}_law") if own else shared
        ramp = _parameter(description, f"{dr['name']}_ramp") if f"{dr['name']}_ramp" in names else 0.5
        T = t1 - t0
        tau = np.clip((t - t0) / T, 0.0, 1.0)
        inside = (t >= t0) & (t < t1)
        s_, sd_, sdd_ = _law(law, tau, ramp)
        s = np.where(t < t0, 0.0, np.where(t >= t1, 1.0, s_))
        sd = np.where(inside, sd_, 0.0)
        sdd = np.where(inside, sdd_, 0.0)
        cols.append((r0 + (r1 - r0) * s, (r1 - r0) * sd / T, (r1 - r0) * sdd / T**2))
    r, rd, rdd = (np.stack([c[k] for c in cols], axis=-1) for k in range(3))
    return r, rd, rdd


def drive_targets(description: dict, t, solref: tuple[float, float]):
    """The ``eq_data[0]`` of the drive equalities that make MuJoCo track ``r(t)``.

    MuJoCo drives ``q̈ = −(2/tc)·q̇ − K·(q − target)``, ``K = 1/(tc·ζ)²``; with
    ``target = r + (r̈ + (2/tc)·ṙ)/K`` this is ``r̈ − B(q̇ − ṙ) − K(q − r)``.
    ``solref = (tc, ζ)`` must be the drive equalities' own (``model.eq_solref``).
    """
    tc, zeta = solref
    B, K = 2.0 / tc, 1.0 / (tc * zeta) ** 2
    r, rd, rdd = drive_reference(description, t)
    return r + (rdd + B * rd) / K


# ---------------------------------------------------------------------------
# MJCF
# ---------------------------------------------------------------------------

def build_mjcf(description: dict, timestep: float = 1e-4, *,
               anchor_distance: float = SUPPORT_ANCHOR_DISTANCE,
               impedance: float = IMPEDANCE,
               solref: tuple[float, float] | None = None) -> str:
    """An MJCF model of the described crane and load (XML text).

    Everything comes from ``description`` (see the module docstring for the
    mapping and its approximations); ``timestep`` is MuJoCo's RK4 step, s.
    ``solref`` of the cut-joint and drive equalities defaults to
    ``(2·timestep, 1)``; ``anchor_distance`` is the support tendons' D, m.
    """
    d = description
    solref = tuple(solref) if solref is not None else (2.0 * timestep, 1.0)
    if solref[0] > 0 and solref[0] < 2.0 * timestep * (1 - 1e-12):
        # MuJoCo would silently use 2·timestep (refsafe) and the drive feed-forward would be wrong
        raise ValueError(f"solref time constant {solref[0]} s is below 2*timestep = {2 * timestep} s")
    solref_s, solimp_s = _v(solref), _solimp(impedance)

    root = ET.Element("mujoco", model=f"cranegen_{d['variant']}")
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    opt = ET.SubElement(root, "option", timestep=_f(timestep), integrator="RK4", gravity=_v(d["gravity"]))
    ET.SubElement(opt, "flag", contact="disable")
    world = ET.SubElement(root, "worldbody")

    elements = {"world": world}
    for b in d["bodies"]:  # parents before children
        if b["parent"] not in elements:
            raise ValueError(f"body {b['name']!r} comes before its parent {b['parent']!r}")
        B = np.asarray(b["B"], dtype=float)
        attrs = {"name": b["name"]}
        if np.any(B[:3, 3] != 0.0):
            attrs["pos"] = _v(B[:3, 3])
        if np.any(B[:3, :3] != np.eye(3)):
            attrs["quat"] = _v(_rotation_to_quat(B[:3, :3]))
        body = ET.SubElement(elements[b["parent"]], "body", attrs)
        elements[b["name"]] = body
        for j in b["joints"]:
            ET.SubElement(body, "joint", name=j["coordinate"], type=j["type"], pos="0 0 0", axis=_v(j["axis"]))
        if "mass" in b:
            I = np.asarray(b["inertia_com"], dtype=float)
            inertial = {"mass": _f(max(b["mass"], MJ_MINVAL)), "pos": _v(b["com"])}
            if np.any(I != np.diag(np.diag(I))):
                inertial["fullinertia"] = _v((I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))
            else:
                if any(I[k, k] < MJ_MINVAL for k in range(3)) and any(j["type"] == "hinge" for j in b["joints"]):
                    raise ValueError(f"body {b['name']!r} rotates but has a zero principal moment")
                inertial["diaginertia"] = _v(max(I[k, k], MJ_MINVAL) for k in range(3))
            ET.SubElement(body, "inertial", inertial)

    # points of the description (hook, rod ends, brackets, load attachments)
    for p in d["points"]:
        ET.SubElement(elements[p["body"]], "site", name=p["name"], pos=_v(p["position"]))
    # supports: a base site per support, three far world anchors per support
    for s in d["supports"]:
        ET.SubElement(elements[s["body"]], "site", name=f"{s['name']}_point", pos=_v(s["position"]))
        rest = _rest_transform(d, s["body"]) @ np.append(np.asarray(s["position"], dtype=float), 1.0)
        for a, axis in enumerate(_AXIS_NAMES):
            pos = rest[:3].copy()  # the point at q = 0, where the springs are unstressed
            pos[a] += anchor_distance
            ET.SubElement(world, "site", name=f"{s['name']}_anchor_{axis}", pos=_v(pos))

    tendon = ET.SubElement(root, "tendon")
    for s in d["supports"]:
        for a, axis in enumerate(_AXIS_NAMES):
            sp = ET.SubElement(tendon, "spatial", name=f"{s['name']}_{axis}", stiffness=_f(s["stiffness"][a]),
                               damping=_f(s["damping"][a]), springlength=_f(anchor_distance))
            ET.SubElement(sp, "site", site=f"{s['name']}_point")
            ET.SubElement(sp, "site", site=f"{s['name']}_anchor_{axis}")
    for r in d["ropes"]:
        sp = ET.SubElement(tendon, "spatial", name=r["name"], stiffness=_f(r["stiffness"]), damping=_f(r["damping"]),
                           springlength=_v((0.0, r["length"])))  # dead band [0, l0]: tension-only elasticity
        ET.SubElement(sp, "site", site=r["point_a"])
        ET.SubElement(sp, "site", site=r["point_b"])

    eq = ET.SubElement(root, "equality")
    for c in d["cut_joints"]:
        ET.SubElement(eq, "connect", name=c["name"], site1=c["point_a"], site2=c["point_b"],
                      solref=solref_s, solimp=solimp_s)
    targets = drive_targets(d, 0.0, solref)
    for dr, target in zip(d["drives"], targets):
        ET.SubElement(eq, "joint", name=f"drive_{dr['name']}", joint1=dr["coordinate"],
                      polycoef=_v((target, 0, 0, 0, 0)), solref=solref_s, solimp=solimp_s)

    # MuJoCo numbers joints in depth-first order of the body tree (see joint_order)
    initial = dict(zip(d["coordinates"], d["initial_guess"]))
    order = [j.get("name") for b in world.iter("body") for j in b.findall("joint")]
    keyframe = ET.SubElement(root, "keyframe")
    ET.SubElement(keyframe, "key", name="initial_guess", time="0", qpos=_v(initial[c] for c in order))

    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def joint_order(description: dict) -> list[str]:
    """The coordinates in MuJoCo's joint (= ``qpos`` = dof) order.

    MuJoCo numbers bodies, hence joints, in depth-first pre-order of the body
    tree.  cranegen's order ``… z4, psi5, z6, psi7, z8`` is not a pre-order
    (cylinder 1 hangs from the column, cylinder 2 from boom 1, and cranegen
    lists the column's cylinder first), so MuJoCo necessarily sees
    ``… z4, psi7, z8, psi5, z6``: the same coordinates with the two cylinder
    pairs swapped.  Every other coordinate keeps its index.
    """
    children: dict[str, list[dict]] = {}
    for b in description["bodies"]:
        children.setdefault(b["parent"], []).append(b)
    out: list[str] = []

    def visit(name: str) -> None:
        for b in children.get(name, []):
            out.extend(j["coordinate"] for j in b["joints"])
            visit(b["name"])

    visit("world")
    return out


def permutation(description: dict) -> np.ndarray:
    """Index array ``perm`` with ``qpos = q[perm]`` (and ``qvel = q̇[perm]``);
    a MuJoCo vector ``v`` in cranegen order is ``v[np.argsort(perm)]``."""
    index = {c: i for i, c in enumerate(description["coordinates"])}
    return np.array([index[c] for c in joint_order(description)])


def description_of(variant: str, package=None) -> dict:
    """What ``cranegen describe VARIANT --json`` prints: of the built-in crane, or of the generated
    package in folder ``package`` (``cranegen build --model FILE -o DIR``), from the model file it carries."""
    if package is None:
        return describe(build_model(variant))
    from cranegen.codegen.build import package_model

    return describe(build_model(variant, package_model(package)))


def load_model(variant: str, timestep: float = 1e-4, *, package=None, **options):
    """``(description, MjModel, MjData)`` with the data at the initial guess.

    ``package``: a generated package folder (default: the built-in crane)."""
    import mujoco

    desc = description_of(variant, package)
    model = mujoco.MjModel.from_xml_string(build_mjcf(desc, timestep, **options))
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    if names != joint_order(desc):
        raise AssertionError(f"MuJoCo joint order {names} is not the expected depth-first order")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    return desc, model, data


def _drive_equalities(model, description) -> np.ndarray:
    import mujoco

    return np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"drive_{dr['name']}")
                     for dr in description["drives"]])


def model_drive_targets(model, description, t, ids=None):
    """:func:`drive_targets` with the model's own drive ``solref``, minus ``qpos0``
    (MuJoCo's one-joint equality is ``q − qpos0 − eq_data[0] = 0``)."""
    ids = _drive_equalities(model, description) if ids is None else ids
    solref = tuple(float(v) for v in model.eq_solref[ids[0]])
    return drive_targets(description, t, solref) - model.qpos0[model.jnt_qposadr[model.eq_obj1id[ids]]]


def set_drive_targets(model, description, t: float, ids=None) -> None:
    """Point the drive equalities at the reference law at time ``t``."""
    ids = _drive_equalities(model, description) if ids is None else ids
    model.eq_data[ids, 0] = model_drive_targets(model, description, t, ids)


def constraint_residuals(model, data, description, t: float) -> dict:
    """Max |Φ| of the cut joints (m, all three world components of each
    ``connect``) and of the drives, ``|q − r(t)|`` (m or rad).

    The drive rows' own ``efc_pos`` is *not* the tracking error: it is taken
    against the feed-forward-shifted target of :func:`drive_targets`.
    """
    import mujoco

    cut = 0.0
    for c in description["cut_joints"]:
        a, b = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, c[k]) for k in ("point_a", "point_b"))
        cut = max(cut, float(np.abs(data.site_xpos[a] - data.site_xpos[b]).max()))
    r, _, _ = drive_reference(description, t)
    jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, dr["coordinate"]) for dr in description["drives"]]
    q = data.qpos[model.jnt_qposadr[jids]]
    return {"cut_joints": cut, "drives": float(np.abs(q - r).max())}


# ---------------------------------------------------------------------------
# checks against cranegen's generated functions
# ---------------------------------------------------------------------------

def _generated(variant: str, package=None):
    """The generated module of ``variant``: built-in, or of the package in folder ``package``."""
    from cranegen.engine.variant import import_package

    return getattr(import_package(package), variant)


def floating_coordinates(description: dict) -> list[int]:
    """Indices of the coordinates of the bodies that stand on supports (the paper's base; none on a
    rigid base)."""
    carried = {s["body"] for s in description["supports"]}
    names = [j["coordinate"] for b in description["bodies"] if b["name"] in carried for j in b["joints"]]
    return [description["coordinates"].index(c) for c in names]


def random_configurations(description: dict, n: int = 20, seed: int = 0, *, base_scale: float = 0.3,
                          scale: float = 0.3) -> np.ndarray:
    """``n`` configurations: the initial guess plus uniform noise (±``scale``
    m or rad; ±``base_scale`` on the coordinates of a base on supports)."""
    rng = np.random.default_rng(seed)
    q0 = np.asarray(description["initial_guess"], dtype=float)
    half = np.full(q0.size, scale)
    half[floating_coordinates(description)] = base_scale
    return q0 + rng.uniform(-1.0, 1.0, size=(n, q0.size)) * half


def mass_matrix_errors(variant: str, n: int = 20, seed: int = 0, *, package=None) -> dict:
    """MuJoCo's ``mj_fullM`` against cranegen's ``mass_matrix(q)`` at ``n`` poses.

    Returns the largest ``max|ΔM| / max|M|`` over the poses for the whole
    matrix and separately for the crane block, the load block (each relative
    to its own ``max|M|``) and the crane–load coupling (zero in both).
    ``package``: a generated package folder (default: the built-in crane).
    """
    import mujoco

    desc, m, d = load_model(variant, package=package)
    gen = _generated(variant, package)
    if tuple(gen.COORDINATES) != tuple(desc["coordinates"]):
        raise AssertionError("generated module and description disagree on the coordinates")
    nc = len(desc["crane_coordinates"])
    perm = permutation(desc)
    inv = np.argsort(perm)
    out = {"full": 0.0, "crane": 0.0, "load": 0.0, "coupling_abs": 0.0, "max_abs_M": 0.0}
    Mmj = np.zeros((m.nv, m.nv))
    for q in random_configurations(desc, n, seed):
        d.qpos[:] = q[perm]
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, Mmj)
        M = Mmj[np.ix_(inv, inv)]  # back to cranegen's coordinate order
        Mg = np.asarray(gen.mass_matrix(q))
        dM = np.abs(M - Mg)
        out["full"] = max(out["full"], dM.max() / np.abs(Mg).max())
        out["crane"] = max(out["crane"], dM[:nc, :nc].max() / np.abs(Mg[:nc, :nc]).max())
        out["load"] = max(out["load"], dM[nc:, nc:].max() / np.abs(Mg[nc:, nc:]).max())
        out["coupling_abs"] = max(out["coupling_abs"], dM[:nc, nc:].max(), dM[nc:, :nc].max())
        out["max_abs_M"] = max(out["max_abs_M"], float(np.abs(Mg).max()))
    return out


def mass_matrix_check(variant: str, n: int = 20, seed: int = 0, *, package=None) -> float:
    """Largest ``max|ΔM| / max|M|`` of MuJoCo vs cranegen over ``n`` random poses."""
    return mass_matrix_errors(variant, n, seed, package=package)["full"]


def _zero_springs(description: dict) -> dict:
    """Every stiffness and damping parameter (of supports, ropes and slings), to zero."""
    names = set()
    for p in description["parameters"]:
        n = p["name"]
        if p["unit"] in ("N/m", "N*s/m") or n.endswith(("_EA", "_damping")):
            names.add(n)
    return {n: 0.0 for n in names}


def force_check(variant: str, n: int = 20, seed: int = 1, *, package=None, **options) -> dict:
    """Generalized forces of MuJoCo vs cranegen at ``n`` random states.

    * ``bias``: gravity + Coriolis/centrifugal/gyroscopic, ``qfrc_bias``
      against cranegen's ``e − Q`` with every spring and damper set to zero
      (random velocities) — should agree to round-off.
    * ``passive``: supports and ropes at rest, ``qfrc_passive`` against
      cranegen's ``Q`` minus its gravity part — differs by the far-anchor
      approximation of the supports (~``δ⊥/D``).

    Each entry is ``max|Δ| / max|f|`` over the states.  The base pose is
    perturbed by at most 1 cm / 0.01 rad (realistic support sags).
    """
    import mujoco

    desc, m, d = load_model(variant, package=package, **options)
    gen = _generated(variant, package)
    p_free = gen.parameters(**_zero_springs(desc))
    perm = permutation(desc)
    inv = np.argsort(perm)
    rng = np.random.default_rng(seed + 1000)
    out = {"bias": 0.0, "passive": 0.0}
    for q in random_configurations(desc, n, seed, base_scale=0.01, scale=0.2):
        qd = rng.uniform(-1.0, 1.0, q.size)
        qd[floating_coordinates(desc)] *= 0.05
        d.qpos[:] = q[perm]
        d.qvel[:] = qd[perm]
        mujoco.mj_forward(m, d)
        e, Qg = gen.coriolis(q, qd, p_free)
        f_gen = np.asarray(e) - np.asarray(Qg)
        out["bias"] = max(out["bias"], np.abs(d.qfrc_bias[inv] - f_gen).max() / np.abs(f_gen).max())
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        zero = np.zeros_like(q)
        _, Q_all = gen.coriolis(q, zero)
        _, Q_grav = gen.coriolis(q, zero, p_free)
        f_pas = np.asarray(Q_all) - np.asarray(Q_grav)
        # a rigid base has no supports: with the rope slack at a random pose there is no passive force at all
        scale = np.abs(f_pas).max() or 1.0
        out["passive"] = max(out["passive"], np.abs(d.qfrc_passive[inv] - f_pas).max() / scale)
    return out


def cut_joint_check(variant: str, n: int = 20, seed: int = 2, *, package=None) -> float:
    """MuJoCo's connect residuals against cranegen's loop rows of ``Φ``
    (in-plane components in the frame of each cut joint): max |Δ| in m."""
    import mujoco

    desc, m, d = load_model(variant, package=package)
    gen = _generated(variant, package)
    rows = {name: i for i, name in enumerate(gen.CONSTRAINTS)}
    perm = permutation(desc)
    worst = 0.0
    for q in random_configurations(desc, n, seed):
        d.qpos[:] = q[perm]
        mujoco.mj_kinematics(m, d)
        phi, _ = gen.constraints(q, np.zeros_like(q), 0.0)
        for c in desc["cut_joints"]:
            sa, sb = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, c[k]) for k in ("point_a", "point_b"))
            frame = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, c["frame"])
            diff = d.xmat[frame].reshape(3, 3).T @ (d.site_xpos[sa] - d.site_xpos[sb])
            for k in c["components"]:
                worst = max(worst, abs(diff[k] - phi[rows[f"{c['name']}_{_AXIS_NAMES[k]}"]]))
    return worst


# ---------------------------------------------------------------------------
# timing
# ---------------------------------------------------------------------------

def mujoco_step_us(variant: str, timestep: float = 1e-4, n_steps: int = 2000, repeats: int = 5,
                   q0=None, **options) -> dict:
    """Time MuJoCo's RK4 from the initial guess (or ``q0``), at rest, t = 0.

    Two measurements per repeat, both over ``n_steps`` steps from the same
    start:

    * ``median_us`` — the faithful run: before every ``mj_step`` the drive
      equalities get the reference law at ``t + h/2`` (precomputed table,
      one NumPy slice assignment), so it includes one Python round trip per
      step (~1 µs);
    * ``engine_median_us`` — one ``mj_step(m, d, nstep=n_steps)`` call with
      the references frozen at their t = 0 values: MuJoCo's own cost per step.
    """
    import mujoco

    desc, m, d = load_model(variant, timestep, **options)
    ids = _drive_equalities(m, desc)
    col = m.eq_data[:, 0]
    table = model_drive_targets(m, desc, (np.arange(n_steps) + 0.5) * timestep, ids)

    def reset():
        mujoco.mj_resetDataKeyframe(m, d, 0)
        if q0 is not None:
            d.qpos[:] = np.asarray(q0, dtype=float)[permutation(desc)]
        set_drive_targets(m, desc, 0.5 * timestep, ids)
        mujoco.mj_forward(m, d)

    step = mujoco.mj_step
    loop, engine = [], []
    residual, finite = {}, True
    for _ in range(repeats):
        reset()
        t0 = time.perf_counter()
        for k in range(n_steps):
            col[ids] = table[k]
            step(m, d)
        loop.append((time.perf_counter() - t0) / n_steps * 1e6)
        residual = constraint_residuals(m, d, desc, n_steps * timestep)
        finite = finite and bool(np.all(np.isfinite(d.qpos)))
        reset()
        t0 = time.perf_counter()
        step(m, d, nstep=n_steps)
        engine.append((time.perf_counter() - t0) / n_steps * 1e6)
    return {
        "variant": variant, "timestep": timestep, "n_steps": n_steps, "repeats": repeats,
        "simulated_time": n_steps * timestep,
        "median_us": statistics.median(loop), "min_us": min(loop), "mean_us": statistics.fmean(loop),
        "all_us": loop,
        "engine_median_us": statistics.median(engine), "engine_min_us": min(engine), "engine_all_us": engine,
        "nq": m.nq, "nv": m.nv, "neq": m.neq, "ntendon": m.ntendon, "nefc": int(d.nefc),
        "solver_iterations_last_step": int(d.solver_niter[0]),
        "constraint_residuals_end": residual, "finite": finite,
        "mujoco_version": mujoco.__version__,
    }


def cranegen_step_us(variant: str, timestep: float = 1e-4, n_steps: int = 2000, repeats: int = 5,
                     q0=None, *, package=None) -> dict:
    """The same measurement for cranegen's compiled RK4 block (side by side)."""
    gen = _generated(variant, package)
    p = gen.parameters()
    x0 = np.zeros(len(gen.STATE))
    n = len(gen.COORDINATES)
    x0[:n] = np.asarray(gen.INITIAL_GUESS if q0 is None else q0, dtype=float)
    gen.rk4_block(x0.copy(), 0.0, 0, timestep, 1, 1, p)  # compile / load outside the timing
    times = []
    for _ in range(repeats):
        x = x0.copy()
        t0 = time.perf_counter()
        done, _, _ = gen.rk4_block(x, 0.0, 0, timestep, n_steps, 1, p)
        times.append((time.perf_counter() - t0) / n_steps * 1e6)
    return {"variant": variant, "timestep": timestep, "n_steps": n_steps, "median_us": statistics.median(times),
            "min_us": min(times), "all_us": times, "backend": gen.compiled.backend.name, "completed": int(done) == 1}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description="MuJoCo benchmark peer of cranegen")
    ap.add_argument("variant", help="a load variant (lumped, sphere, box of the built-in crane)")
    ap.add_argument("--generated", metavar="DIR", help="a package from `cranegen build --model FILE -o DIR`")
    ap.add_argument("--timestep", type=float, default=1e-4)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--xml", action="store_true", help="print the MJCF and exit")
    ap.add_argument("--cranegen", action="store_true", help="also time cranegen's RK4 block")
    args = ap.parse_args(argv)
    if args.xml:
        print(build_mjcf(description_of(args.variant, args.generated), args.timestep))
        return
    res = {"mass_matrix": mass_matrix_errors(args.variant, package=args.generated),
           "mujoco": mujoco_step_us(args.variant, args.timestep, args.steps, args.repeats, package=args.generated)}
    if args.cranegen:
        res["cranegen"] = cranegen_step_us(args.variant, args.timestep, args.steps, args.repeats,
                                           package=args.generated)
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
