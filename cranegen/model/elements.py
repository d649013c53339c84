"""The vocabulary of a crane model: plain, frozen data types (docs/spec.md §1–4).

Nothing in here computes dynamics, and nothing in here is a number of a
particular machine: a model file (:mod:`cranegen.model.file.reader`; the
paper's crane is ``spec/models/paper-crane.toml``) is read into these types.
Derivation code reads a :class:`Model` and never hard-codes a number of the
crane.

Conventions
-----------
* SI units throughout (m, kg, s, N, rad); constant rotations in ``B`` are
  written in degrees because they are exact multiples of 90°.
* A body's transform is ``T_i = T_parent · B_i · D_1(q_1) · D_2(q_2) …``,
  where ``B_i`` is a product of elementary constant transforms and each
  ``D`` is an elementary joint (``Rz``/``Tz`` for the crane links; the base and
  the rigid loads use the chain ``Tx Ty Tz Rz Ry Rx`` = ``Tr(x,y,z)·Rz(ψ)·Ry(θ)·Rx(φ)``).
* Numbers a user may want to change without rebuilding (masses, inertias,
  stiffness, damping, rope properties, load sizes, gravity, Baumgarte terms,
  drive strokes and windows) are :class:`Parameter` s and are referred to by
  name, or by a small arithmetic expression of parameter names, everywhere
  else in the model.  Geometry is structural where the model writes numbers
  and a runtime parameter where it writes an expression: entries of ``B``,
  point positions, inertia and rope lengths may all be expressions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union

Number = Union[float, int]
Expr = Union[Number, str]  # a number or an expression in parameter names


#: drive profile laws the generator implements; the runtime parameter ``drive_law`` is the
#: index (the branches of :func:`cranegen.codegen.drives.drive_law` follow this order)
DRIVE_LAWS = ("cycloidal", "harmonic", "polynomial5")


@dataclass(frozen=True)
class Parameter:
    """A runtime parameter of the generated functions (SI units)."""

    name: str
    default: float
    unit: str
    description: str


@dataclass(frozen=True)
class Joint:
    """An elementary joint: ``kind`` is one of Tx Ty Tz Rx Ry Rz (local axis)."""

    kind: str
    coordinate: str
    initial: float  # initial guess of the coordinate (rad or m)
    unit: str


@dataclass(frozen=True)
class Inertia:
    """Mass properties about the body frame, as expressions in parameters.

    ``com`` is the centre of mass in the body frame (m); ``principal`` are the
    moments of inertia about the centre of mass about axes parallel to the
    body axes (kg·m²), the diagonal of the central inertia tensor ``I_c``;
    ``products`` its off-diagonal entries ``(I_xy, I_xz, I_yz)`` (kg·m²,
    ``I_xy = −∫ x y dm`` about the centre of mass).  With ``products`` zero
    (the default) the body's principal axes are aligned with its frame and
    the derivation adds no product terms.

    ``I_c = [[I_xx, I_xy, I_xz], [I_xy, I_yy, I_yz], [I_xz, I_yz, I_zz]]``
    """

    mass: Expr
    com: tuple[Expr, Expr, Expr]
    principal: tuple[Expr, Expr, Expr]
    products: tuple[Expr, Expr, Expr] = (0, 0, 0)

    @property
    def has_products(self) -> bool:
        """Whether any product of inertia is written (a nonzero number or an expression)."""
        return any(isinstance(v, str) or v != 0 for v in self.products)

    def tensor_entry(self, a: int, b: int) -> Expr:
        """Entry ``(a, b)`` of ``I_c`` (0 = x, 1 = y, 2 = z), as written in the model."""
        if a == b:
            return self.principal[a]
        return self.products[{(0, 1): 0, (0, 2): 1, (1, 2): 2}[(min(a, b), max(a, b))]]


@dataclass(frozen=True)
class Body:
    """One rigid body (or massless coordinate frame when ``inertia`` is None)."""

    name: str
    label: str
    parent: str  # "world" for the inertial frame {0}
    constant: tuple[tuple, ...]  # elementary ops: ("Tr", x, y, z) | ("Rx"|"Ry"|"Rz", deg)
    joints: tuple[Joint, ...]
    inertia: Inertia | None


@dataclass(frozen=True)
class Point:
    """A point fixed in a body, coordinates in that body's frame (m)."""

    name: str
    body: str
    position: tuple[Expr, Expr, Expr]


@dataclass(frozen=True)
class CutJoint:
    """Two points that must coincide; ``components`` of their difference
    expressed in the frame of ``frame`` are the constraint equations."""

    name: str
    point_a: str
    point_b: str
    frame: str
    components: tuple[int, ...]


@dataclass(frozen=True)
class Drive:
    """A prescribed coordinate: it moves from ``start`` to ``end`` in its phase.

    The stroke is written in the units a person uses (``display_unit``, e.g.
    degrees for a rotation); ``display value × display_factor`` is the SI value
    (``unit``) the generated code works in.  ``key`` names the stroke in a
    scenario file, ``limits`` is the admissible SI range of the coordinate
    (None: unlimited).
    """

    name: str
    coordinate: str
    phase: str
    unit: str
    label: str
    key: str
    display_unit: str
    display_factor: float
    display_start: float
    display_end: float
    limits: tuple[float, float] | None

    @property
    def start(self) -> float:
        """Default value before the phase, SI."""
        return self.display_start * self.display_factor

    @property
    def end(self) -> float:
        """Default value after the phase, SI."""
        return self.display_end * self.display_factor


@dataclass(frozen=True)
class Support:
    """A spring-damper between a base point and its rest point on the ground.

    ``contact = "two-sided"`` (the spec's): along the inertial x, y, z axes,
    ``F = −K δ − C δ̇``, pushing and pulling alike.  ``"one-sided"``: a pad,
    vertical and friction-free, that pushes and never pulls,
    ``F_z = max(0, K_z c + C_z ċ)`` while the compression ``c = −δ_z > 0``,
    else 0 (N); its x and y entries are ``None`` (no force).
    """

    name: str
    body: str
    position: tuple[float, float, float]
    stiffness: tuple  # parameter names kx, ky, kz (kx, ky None for a one-sided pad)
    damping: tuple  # parameter names cx, cy, cz (cx, cy None for a one-sided pad)
    contact: str = "two-sided"

    @property
    def one_sided(self) -> bool:
        return self.contact == "one-sided"


@dataclass(frozen=True)
class Winch:
    """A hoisting drum: the rope's unstretched length is ``ℓ0 = length − radius · θ``.

    ``coordinate`` is the drum's turning coordinate θ (rad; a joint of the
    machine, prescribed by a drive), ``radius`` the drum radius R (m, an
    expression): turning the drum by +θ reels in R θ of rope.
    """

    coordinate: str
    radius: Expr


@dataclass(frozen=True)
class Rope:
    """A tension-only Kelvin–Voigt element between two points.

    ``N = (EA/ℓ0)(ℓ − ℓ0) + c (ℓ̇ − ℓ̇0)`` while ``ℓ > ℓ0`` and ``N > 0``, else 0.
    ``length`` is the unstretched length ℓ0, or with a ``winch`` the length
    at drum angle 0 (then ``ℓ0 = length − R θ`` follows the drum).
    """

    name: str
    point_a: str
    point_b: str
    axial_stiffness: str  # EA parameter, N
    damping: str  # c parameter, N·s/m
    length: Expr  # unstretched length ℓ0 (at drum angle 0 with a winch), m
    winch: Winch | None = None


@dataclass(frozen=True)
class JointSpring:
    """A linear spring-damper on one joint coordinate ``q`` (rotational or translational).

    ``Q = F0 − k (q − q0) − c q̇`` on the coordinate's own row (N | N·m), with
    stiffness ``k`` (N/m | N·m/rad) and damping ``c`` (N·s/m | N·m·s/rad) the
    parameters named, ``q0`` the ``offset`` (m | rad: the coordinate where the
    spring is relaxed) and ``F0`` the ``preload`` (N | N·m: the force it
    exerts there), both expressions.  It stores ``V = ½ k (q − q0)² − F0 (q − q0)``
    (J) and dissipates ``P = c q̇²`` (W).
    """

    name: str
    coordinate: str
    stiffness: str  # parameter name
    damping: str  # parameter name
    offset: Expr = 0
    preload: Expr = 0


@dataclass(frozen=True)
class Wind:
    """Aerodynamic drag on the load body: ``F = ½ ρ C_d A |v_rel| v_rel`` at its centre of mass.

    ``v_rel = w − v`` (m/s): the wind ``w = U (cos θ, sin θ, 0)`` (speed
    ``U = wind_speed + wind_speed_rate (t − wind_time)`` and direction
    ``θ = wind_direction + wind_direction_rate (t − wind_time)``; the rates
    are 0 for a steady wind) less the velocity of the load's centre.  ``A`` (m²) is the area the load shows
    the relative wind: ``shape`` "box" — the faces projected on it,
    ``A |v_rel| = Σ_f A_f |n_f · v_rel|`` with ``dims`` the three edge lengths;
    "sphere" — the disc ``π r²`` (``dims`` = (r,)); "lumped" — ``dims`` = (A,),
    given.  ``ρ`` and ``C_d`` are the parameters ``air_density`` and
    ``drag_coefficient``.
    """

    shape: str
    dims: tuple[Expr, ...]


@dataclass(frozen=True)
class Phase:
    """A named window of the work cycle, ``start`` to ``end`` in s."""

    name: str
    start: float
    end: float


@dataclass(frozen=True)
class Model:
    """The whole machine for one load variant.

    ``name`` is a short id of the machine, ``variant_label`` the load variant
    as a person reads it, ``default_step`` the RK4 step (s) the variant is
    integrated with unless a scenario says otherwise, ``drive_laws`` the
    drive profile laws in the order of the ``drive_law`` parameter's values.
    """

    name: str
    variant: str
    variant_label: str
    default_step: float
    drive_laws: tuple[str, ...]
    bodies: tuple[Body, ...]
    points: tuple[Point, ...]
    cut_joints: tuple[CutJoint, ...]
    drives: tuple[Drive, ...]
    supports: tuple[Support, ...]
    ropes: tuple[Rope, ...]
    parameters: tuple[Parameter, ...]
    phases: tuple[Phase, ...]
    crane_bodies: tuple[str, ...]  # names of the crane's bodies (the rest is load)
    load_body: str
    crane_parameters: tuple[str, ...]  # names of the crane's parameters (the rest is load); same in every variant
    neutral_coordinates: tuple[str, ...] = field(default=())  # held in statics
    joint_springs: tuple[JointSpring, ...] = field(default=())  # spring-dampers on joint coordinates
    wind: Wind | None = None  # drag on the load body, only for a load that declares it

    # -- convenient views -------------------------------------------------
    @property
    def coordinates(self) -> list[str]:
        return [j.coordinate for b in self.bodies for j in b.joints]

    @property
    def crane_coordinates(self) -> list[str]:
        return [j.coordinate for b in self.bodies if b.name in self.crane_bodies for j in b.joints]

    @property
    def load_coordinates(self) -> list[str]:
        return [j.coordinate for b in self.bodies if b.name not in self.crane_bodies for j in b.joints]

    @property
    def initial_guess(self) -> list[float]:
        return [j.initial for b in self.bodies for j in b.joints]

    @property
    def coordinate_units(self) -> list[str]:
        return [j.unit for b in self.bodies for j in b.joints]

    def body(self, name: str) -> Body:
        return next(b for b in self.bodies if b.name == name)

    def point(self, name: str) -> Point:
        return next(p for p in self.points if p.name == name)

    def parameter(self, name: str) -> Parameter:
        return next(p for p in self.parameters if p.name == name)
