"""The paper's crane and its three load variants, written as model data (spec sections 1–4, 7).

The crane of Urbaś, Augustynek and Stadnicki (Materials 2022, 15(22), 8156)
with the engineering choices of ``docs/model.md``: links, their sections and
inertia, points, cut joints, drives and their strokes, supports, phase
windows, and the three loads (lumped mass on a rope, sphere on a rope, box
on four slings).  :func:`build_model` assembles one :class:`~.model.Model`.

Conventions are those of :mod:`cranegen.spec.model`: SI units, constant
rotations in degrees, runtime numbers as named :class:`~.model.Parameter` s.
"""

from __future__ import annotations

import math

from . import sections
from .model import Body, CutJoint, Drive, Inertia, Joint, Model, Parameter, Phase, Point, Rope, Support

VARIANTS = ("lumped", "sphere", "box")
MODEL_NAME = "paper-crane"  # the crane of Urbaś et al. 2022 with our engineering choices

# ---------------------------------------------------------------------------
# The crane (spec sections 1–3)
# ---------------------------------------------------------------------------

def _deg(x: float) -> float:
    return math.radians(x)


def _free_joints(prefix: str, initial: tuple[float, ...]) -> tuple[Joint, ...]:
    """Six coordinates ``Tr(x,y,z)·Rz(ψ)·Ry(θ)·Rx(φ)`` (ZYX order)."""
    kinds = ("Tx", "Ty", "Tz", "Rz", "Ry", "Rx")
    names = ("x", "y", "z", "psi", "theta", "phi")
    units = ("m", "m", "m", "rad", "rad", "rad")
    return tuple(Joint(k, f"{prefix}_{n}", v, u) for k, n, v, u in zip(kinds, names, initial, units))


# Each link: its axis, and the local axis ``u`` of the first section
# dimension, which lies in the boom plane.  Frames 2, 3, 5, 7 run along x
# with u = y; the column runs along z with u = x (its x is the boom plane's
# outward direction); frames 4, 6, 8 (Ry(90°) from an in-plane link) run
# along z with u = y — spec §2's "(local x for links along z)" holds for the
# column only; see docs/model.md.
_LINKS = (
    # name, label, parent, B, joint kind, coordinate, initial, unit, axis, length, section
    ("column", "column (cm,l1)", "base", (("Tr", 0, 0, 1.50),), "Rz", "psi1", _deg(90), "rad", "zx", 1.56, sections.rhs(0.360, 0.300, 0.010)),
    ("boom1", "boom 1 (cm,l2)", "column", (("Tr", 0.35, 0, 1.56), ("Rx", 90)), "Rz", "psi2", _deg(30), "rad", "xy", 2.45, sections.rhs(0.360, 0.280, 0.006)),
    ("boom2", "boom 2 (cm,l3)", "boom1", (("Tr", 2.45, 0, 0),), "Rz", "psi3", _deg(-60), "rad", "xy", 2.42, sections.rhs(0.420, 0.280, 0.006)),
    ("telescope", "telescope (cm,l4)", "boom2", (("Tr", 0.17, 0, 0), ("Ry", 90)), "Tz", "z4", 1.42, "m", "zy", 2.25, sections.rhs(0.270, 0.170, 0.005)),
    ("cyl1_barrel", "cylinder 1 barrel (ca1,l1)", "column", (("Tr", 0.30, 0, 0.20), ("Rx", 90)), "Rz", "psi5", _deg(45.72), "rad", "xy", 1.00, sections.chs(0.120, 0.010)),
    ("cyl1_rod", "cylinder 1 rod (ca1,l2)", "cyl1_barrel", (("Ry", 90),), "Tz", "z6", 0.38, "m", "zy", 1.00, sections.cs(0.060)),
    ("cyl2_barrel", "cylinder 2 barrel (ca2,l1)", "boom1", (("Tr", 1.601, -0.150, 0),), "Rz", "psi7", _deg(-41.85), "rad", "xy", 1.50, sections.chs(0.100, 0.010)),
    ("cyl2_rod", "cylinder 2 rod (ca2,l2)", "cyl2_barrel", (("Ry", 90),), "Tz", "z8", 1.12, "m", "zy", 1.00, sections.cs(0.040)),
)

# Phase windows (s): the calibrated durations of docs/calibration.md — the
# only numbers tuned to the paper (its lumped 1000 kg E_max row).  The spec's
# first guess was [0, 2.1], [2.1, 4.6], [4.6, 8.5], [8.5, 16.8], [16.8, 24.8].
DEFAULT_PHASES = (
    Phase("lifting", 0.0, 1.999),
    Phase("telescoping", 1.999, 4.127),
    Phase("lowering", 4.127, 8.374),
    Phase("rotation", 8.374, 15.315),
    Phase("swinging", 15.315, 18.601),
)

# Drives in the paper's order d1..d4 (spec section 7): coordinate, phase,
# label, scenario key, stroke in display units and the SI limits of the
# coordinate (the barrel lengths and the telescope's travel; ψ1 is unlimited).
_DEG = math.pi / 180.0  # display degrees × _DEG = rad (the bits of math.radians)
DRIVES = (
    Drive("d1", "psi1", "rotation", "rad", "column rotation ψ1", "d1_column_deg", "deg", _DEG, 90.0, 0.0, None),
    Drive("d2", "z6", "lifting", "m", "cylinder 1 stroke z6", "d2_cylinder1_m", "m", 1.0, 0.38, 0.68, (0.0, 1.00)),
    Drive("d3", "z8", "lowering", "m", "cylinder 2 stroke z8", "d3_cylinder2_m", "m", 1.0, 1.12, 0.42, (0.0, 1.50)),
    Drive("d4", "z4", "telescoping", "m", "telescope extension z4", "d4_telescope_m", "m", 1.0, 1.42, 0.92,
          (0.0, 2.25)),
)

# Stroke limits of the limited drives (SI), used to validate scenarios.
STROKE_LIMITS = {d.coordinate: d.limits for d in DRIVES if d.limits is not None}

# Drive profile laws; the runtime parameter ``drive_law`` is the index
# (the branches of cranegen.codegen.drives.drive_law follow this order).
DRIVE_LAWS = ("cycloidal", "harmonic", "polynomial5")


def _link_parameters(name: str, label: str, length: float, section: sections.Section) -> list[Parameter]:
    pi = sections.prism_inertia(section, length)
    return [
        Parameter(f"{name}_mass", pi.mass, "kg", f"mass of the {label} ({section.label}, L = {length} m)"),
        Parameter(f"{name}_com", pi.com, "m", f"centre of mass of the {label} along its axis"),
        Parameter(f"{name}_I_axial", pi.I_axial, "kg*m^2", f"central moment of the {label} about its axis"),
        Parameter(f"{name}_I_u", pi.I_u, "kg*m^2", f"central moment of the {label} about its in-plane normal"),
        Parameter(f"{name}_I_v", pi.I_v, "kg*m^2", f"central moment of the {label} about the joint-axis direction"),
    ]


def _link_inertia(name: str, axes: str) -> Inertia:
    """Inertia of a prism link: ``axes`` = link axis + in-plane axis ``u`` (e.g. "xy").

    The centre of mass lies on the link axis; the central moments are
    ``I_axial`` about the link axis, ``I_u`` about ``u`` and ``I_v`` about the
    third axis (the joint-axis direction).
    """
    axial, u = "xyz".index(axes[0]), "xyz".index(axes[1])
    v = 3 - axial - u
    com: list = [0, 0, 0]
    com[axial] = f"{name}_com"
    moments: list = [None, None, None]
    moments[axial], moments[u], moments[v] = f"{name}_I_axial", f"{name}_I_u", f"{name}_I_v"
    return Inertia(f"{name}_mass", tuple(com), tuple(moments))


def crane_parameters() -> list[Parameter]:
    """The crane's runtime parameters with their defaults (spec sections 2–3, 5, 7)."""
    ps: list[Parameter] = [
        Parameter("gravity", 9.81, "m/s^2", "gravitational acceleration along -z"),
        Parameter("base_mass", 9000.0, "kg", "mass of the truck with outriggers"),
        Parameter("base_com_x", -1.5, "m", "centre of mass of the base, x"),
        Parameter("base_com_y", 0.0, "m", "centre of mass of the base, y"),
        Parameter("base_com_z", 0.9, "m", "centre of mass of the base, z"),
        Parameter("base_Ixx", 5770.0, "kg*m^2", "central moment of the base about x"),
        Parameter("base_Iyy", 28080.0, "kg*m^2", "central moment of the base about y"),
        Parameter("base_Izz", 31690.0, "kg*m^2", "central moment of the base about z"),
    ]
    for name, label, _p, _b, _k, _q, _i, _u, _ax, length, sec in _LINKS:
        ps += _link_parameters(name, label, length, sec)
    ps += [
        Parameter("outrigger_kxy", 1.0e6, "N/m", "outrigger stiffness along x and y"),
        Parameter("outrigger_kz", 3.0e6, "N/m", "outrigger stiffness along z"),
        Parameter("outrigger_cxy", 1.0e4, "N*s/m", "outrigger damping along x and y"),
        Parameter("outrigger_cz", 3.0e4, "N*s/m", "outrigger damping along z"),
        Parameter("wheel_kxy", 4.0e5, "N/m", "wheel stiffness along x and y"),
        Parameter("wheel_kz", 8.0e5, "N/m", "wheel stiffness along z"),
        Parameter("wheel_cxy", 4.0e3, "N*s/m", "wheel damping along x and y"),
        Parameter("wheel_cz", 8.0e3, "N*s/m", "wheel damping along z"),
        Parameter("baumgarte_alpha", 20.0, "1/s", "Baumgarte velocity gain alpha (d gets -2*alpha*dPhi/dt)"),
        Parameter("baumgarte_beta", 20.0, "1/s", "Baumgarte position gain beta (d gets -beta^2*Phi)"),
        Parameter("drive_law", 0.0, "-", "drive profile: 0 cycloidal, 1 harmonic, 2 quintic polynomial"),
    ]
    phase = {ph.name: ph for ph in DEFAULT_PHASES}
    for dr in DRIVES:
        dname, coord, ph, unit = dr.name, dr.coordinate, dr.phase, dr.unit
        ps += [
            Parameter(f"{dname}_start", dr.start, unit, f"drive {dname} ({coord}) value before its phase"),
            Parameter(f"{dname}_end", dr.end, unit, f"drive {dname} ({coord}) value after its phase"),
            Parameter(f"{dname}_t_start", phase[ph].start, "s", f"drive {dname} starts moving ({ph})"),
            Parameter(f"{dname}_t_end", phase[ph].end, "s", f"drive {dname} stops moving ({ph})"),
        ]
    return ps


def crane_bodies() -> list[Body]:
    base = Body(
        "base", "base (truck, outriggers)", "world", (), _free_joints("base", (0.0,) * 6),
        Inertia("base_mass", ("base_com_x", "base_com_y", "base_com_z"), ("base_Ixx", "base_Iyy", "base_Izz")),
    )
    bodies = [base]
    for name, label, parent, B, kind, coord, init, unit, axis, _l, _s in _LINKS:
        bodies.append(Body(name, label, parent, B, (Joint(kind, coord, init, unit),), _link_inertia(name, axis)))
    return bodies


def crane_points() -> list[Point]:
    return [
        Point("hook", "telescope", (0, 0, 2.25)),
        Point("cyl1_rod_end", "cyl1_rod", (0, 0, 1.00)),
        Point("cyl1_bracket", "boom1", (0.605, -0.779, 0)),
        Point("cyl2_rod_end", "cyl2_rod", (0, 0, 1.00)),
        Point("cyl2_bracket", "boom2", (1.720, -0.150, 0)),
    ]


def crane_cut_joints() -> list[CutJoint]:
    # Only the two in-plane components of each loop are independent (spec §1).
    return [
        CutJoint("loop1", "cyl1_rod_end", "cyl1_bracket", "column", (0, 2)),
        CutJoint("loop2", "cyl2_rod_end", "cyl2_bracket", "boom1", (0, 1)),
    ]


def crane_drives() -> list[Drive]:
    return list(DRIVES)


def crane_supports() -> list[Support]:
    out = []
    for i, (x, y) in enumerate(((0.0, 2.30), (0.0, -2.30), (4.50, 2.30), (4.50, -2.30)), 1):
        out.append(Support(f"outrigger{i}", "base", (x, y, 0.0),
                           ("outrigger_kxy", "outrigger_kxy", "outrigger_kz"),
                           ("outrigger_cxy", "outrigger_cxy", "outrigger_cz")))
    for i, (x, y) in enumerate(((-2.00, 1.00), (-2.00, -1.00), (3.50, 1.00), (3.50, -1.00)), 1):
        out.append(Support(f"wheel{i}", "base", (x, y, 0.0),
                           ("wheel_kxy", "wheel_kxy", "wheel_kz"),
                           ("wheel_cxy", "wheel_cxy", "wheel_cz")))
    return out


# ---------------------------------------------------------------------------
# The load variants (spec section 4)
# ---------------------------------------------------------------------------

# How each variant is named for a person, and its constant RK4 step (s):
# the paper's integration steps (spec section 7).
VARIANT_LABELS = {"lumped": "lumped mass", "sphere": "sphere", "box": "box"}
DEFAULT_STEPS = {"lumped": 1e-3, "sphere": 1e-4, "box": 1e-4}

# The load's centre of mass starts this far below the hook in every variant.
HANG_DEPTH = 1.615
# Starting guess of the load: the paper's (0, 5.80, 0.75) m, 5 mm lower so the
# rope is taut from Newton's first iterate (the exact point is a hair slack).
LOAD_GUESS = (0.0, 5.80, 0.745)


def _load_parameters(variant: str) -> list[Parameter]:
    ps = [Parameter("load_mass", 1000.0, "kg", "mass of the load")]
    if variant in ("lumped", "sphere"):
        ps += [
            Parameter("rope_EA", 1.2e7, "N", "axial stiffness EA of the main rope"),
            Parameter("rope_damping", 2.0e3, "N*s/m", "damping of the main rope"),
        ]
    if variant == "lumped":
        ps.append(Parameter("rope_length", HANG_DEPTH, "m", "unstretched length of the main rope"))
    if variant == "sphere":
        ps += [
            Parameter("sphere_radius", 0.40, "m", "radius of the solid sphere"),
            Parameter("rope_length", HANG_DEPTH - 0.40, "m", "unstretched length of the main rope"),
        ]
    if variant == "box":
        ps += [
            Parameter("box_size_x", 1.2, "m", "box length along its local x"),
            Parameter("box_size_y", 0.8, "m", "box width along its local y"),
            Parameter("box_size_z", 0.6, "m", "box height along its local z"),
            Parameter("sling_EA", 6.0e6, "N", "axial stiffness EA of each sling"),
            Parameter("sling_damping", 1.0e3, "N*s/m", "damping of each sling"),
            Parameter("sling_length", 1.4997, "m", "unstretched length of each sling"),
        ]
    return ps


def _load(variant: str) -> tuple[Body, list[Point], list[Rope]]:
    x0, y0, z0 = LOAD_GUESS
    if variant == "lumped":
        joints = tuple(Joint(k, f"load_{n}", v, "m") for k, n, v in zip(("Tx", "Ty", "Tz"), "xyz", (x0, y0, z0)))
        body = Body("load", "lumped mass", "world", (), joints, Inertia("load_mass", (0, 0, 0), (0, 0, 0)))
        points = [Point("load_attachment", "load", (0, 0, 0))]
        ropes = [Rope("rope", "hook", "load_attachment", "rope_EA", "rope_damping", "rope_length")]
        return body, points, ropes
    joints = _free_joints("load", (x0, y0, z0, _deg(90), 0.0, 0.0))
    if variant == "sphere":
        i = "2/5*load_mass*sphere_radius**2"
        body = Body("load", "solid sphere", "world", (), joints, Inertia("load_mass", (0, 0, 0), (i, i, i)))
        points = [Point("load_attachment", "load", (0, 0, "sphere_radius"))]
        ropes = [Rope("rope", "hook", "load_attachment", "rope_EA", "rope_damping", "rope_length")]
        return body, points, ropes
    if variant == "box":
        a, b, c = "box_size_x", "box_size_y", "box_size_z"
        inertia = Inertia("load_mass", (0, 0, 0), (
            f"load_mass*({b}**2 + {c}**2)/12", f"load_mass*({a}**2 + {c}**2)/12", f"load_mass*({a}**2 + {b}**2)/12"))
        body = Body("load", "solid box", "world", (), joints, inertia)
        points, ropes = [], []
        for i, (sx, sy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1)), 1):
            px = f"{a}/2" if sx > 0 else f"-{a}/2"
            py = f"{b}/2" if sy > 0 else f"-{b}/2"
            points.append(Point(f"corner{i}", "load", (px, py, f"{c}/2")))
            ropes.append(Rope(f"sling{i}", "hook", f"corner{i}", "sling_EA", "sling_damping", "sling_length"))
        return body, points, ropes
    raise ValueError(f"unknown load variant {variant!r}; choose one of {', '.join(VARIANTS)}")


def build_model(variant: str) -> Model:
    """The crane with load ``variant`` (one of :data:`VARIANTS`)."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown load variant {variant!r}; choose one of {', '.join(VARIANTS)}")
    load_body, load_points, ropes = _load(variant)
    crane = crane_bodies()
    return Model(
        name=MODEL_NAME,
        variant=variant,
        variant_label=VARIANT_LABELS[variant],
        default_step=DEFAULT_STEPS[variant],
        drive_laws=DRIVE_LAWS,
        bodies=tuple(crane + [load_body]),
        points=tuple(crane_points() + load_points),
        cut_joints=tuple(crane_cut_joints()),
        drives=tuple(crane_drives()),
        supports=tuple(crane_supports()),
        ropes=tuple(ropes),
        parameters=tuple(crane_parameters() + _load_parameters(variant)),
        phases=DEFAULT_PHASES,
        crane_bodies=tuple(b.name for b in crane),
        load_body=load_body.name,
        crane_parameters=tuple(p.name for p in crane_parameters()),
        # A load hung from a single point can yaw freely (spec §6).
        neutral_coordinates=("load_psi",) if variant != "lumped" else (),
    )
