"""Link masses and pseudo-inertias from the cross-sections (docs/spec.md §2).

The expected values are recomputed here from the spec's own formulas and
dimensions, not taken from :mod:`cranegen.model.sections`.
"""

import math

import numpy as np
import pytest

from cranegen.model.describe import describe
from cranegen.generated import box, lumped, sphere
from cranegen.model.file.reader import build_model

RHO = 7850.0

# docs/spec.md §2, "mass, kg (sharp corners)"
SPEC_MASSES = {
    "column": 156.7,
    "boom1": 144.9,
    "boom2": 156.8,
    "telescope": 75.9,
    "cyl1_barrel": 27.1,
    "cyl1_rod": 22.2,
    "cyl2_barrel": 33.3,
    "cyl2_rod": 9.9,
}

# link -> (L, section kind, dimensions in m), docs/spec.md §2
SPEC_LINKS = {
    "column": (1.56, "RHS", (0.360, 0.300, 0.010)),
    "boom1": (2.45, "RHS", (0.360, 0.280, 0.006)),
    "boom2": (2.42, "RHS", (0.420, 0.280, 0.006)),
    "telescope": (2.25, "RHS", (0.270, 0.170, 0.005)),
    "cyl1_barrel": (1.00, "CHS", (0.120, 0.010)),
    "cyl1_rod": (1.00, "CS", (0.060,)),
    "cyl2_barrel": (1.50, "CHS", (0.100, 0.010)),
    "cyl2_rod": (1.00, "CS", (0.040,)),
}


def section(kind, dims):
    """(A, J_u, J_v) of the spec's sections; u is the first dimension."""
    if kind == "RHS":
        b, h, t = dims
        bi, hi = b - 2 * t, h - 2 * t
        return b * h - bi * hi, (b**3 * h - bi**3 * hi) / 12, (b * h**3 - bi * hi**3) / 12
    D = dims[0]
    d = D - 2 * dims[1] if kind == "CHS" else 0.0
    J = math.pi * (D**4 - d**4) / 64
    return math.pi * (D**2 - d**2) / 4, J, J


def body(desc, name):
    return next(b for b in desc["bodies"] if b["name"] == name)


@pytest.fixture(scope="module")
def desc():
    return describe(build_model("lumped"))


@pytest.mark.parametrize("mod", [lumped, sphere, box], ids=lambda m: m.VARIANT)
@pytest.mark.parametrize("link", sorted(SPEC_MASSES))
def test_link_mass_matches_spec_table(mod, link):
    default, unit, _ = mod.PARAMETERS[f"{link}_mass"]
    assert unit == "kg"
    assert abs(default - SPEC_MASSES[link]) <= 0.1 + 1e-12, (link, default)


@pytest.mark.parametrize("link", sorted(SPEC_LINKS))
def test_link_mass_is_rho_A_L(desc, link):
    L, kind, dims = SPEC_LINKS[link]
    A, _, _ = section(kind, dims)
    assert body(desc, link)["mass"] == pytest.approx(RHO * A * L, rel=1e-12)


def _axes(link):
    """(axial, u, v) indices of the body frame: links 2, 3, 5, 7 run along x
    (u = y in the boom plane, v = z the joint axis); 1, 4, 6, 8 along z
    (spec: u = local x, v = local y)."""
    return (0, 1, 2) if link in ("boom1", "boom2", "cyl1_barrel", "cyl2_barrel") else (2, 0, 1)


@pytest.mark.parametrize("link", ["boom1", "column", "cyl1_barrel", "cyl2_rod"])
def test_pseudo_inertia_matches_spec_formulas(desc, link):
    """H_aa = ρAL³/3, H_a4 = ρAL²/2, H_uu = ρL J_u, H_vv = ρL J_v, H_44 = ρAL, rest 0."""
    L, kind, dims = SPEC_LINKS[link]
    A, Ju, Jv = section(kind, dims)
    a, u, v = _axes(link)
    want = np.zeros((4, 4))
    want[a, a] = RHO * A * L**3 / 3
    want[a, 3] = want[3, a] = RHO * A * L**2 / 2
    want[u, u] = RHO * L * Ju
    want[v, v] = RHO * L * Jv
    want[3, 3] = RHO * A * L
    H = np.array(body(desc, link)["pseudo_inertia"])
    np.testing.assert_allclose(H, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


def test_pseudo_inertia_consistent_with_mass_com_inertia(desc):
    """Every body: H[:3,3] = m c, H44 = m, H₃ = ½tr(I_c)·1 − I_c + m c cᵀ, SPD."""
    for b in desc["bodies"]:
        if "pseudo_inertia" not in b:
            continue
        H, m, c, Ic = (np.array(b[k], dtype=float) for k in ("pseudo_inertia", "mass", "com", "inertia_com"))
        np.testing.assert_allclose(H, H.T, rtol=0, atol=0)
        np.testing.assert_allclose(H[:3, 3], m * c, rtol=1e-12, atol=1e-12)
        assert H[3, 3] == pytest.approx(m, rel=1e-14)
        # I_c from H: I_c = tr(H₃ − m c cᵀ)·1 − (H₃ − m c cᵀ)
        S = H[:3, :3] - m * np.outer(c, c)
        np.testing.assert_allclose(np.trace(S) * np.eye(3) - S, Ic, rtol=1e-10, atol=1e-10 * np.abs(Ic).max())
        if b["name"] != "load" or desc["variant"] != "lumped":
            np.linalg.cholesky(H)  # a real body has a positive definite pseudo-inertia


def test_base_pseudo_inertia_from_spec():
    """Base: m = 9000 kg, c = (−1.5, 0, 0.9), Ixx, Iyy, Izz = 5770, 28080, 31690 (docs/spec.md §2)."""
    H = np.array(body(describe(build_model("lumped")), "base")["pseudo_inertia"])
    m, c, I = 9000.0, np.array([-1.5, 0.0, 0.9]), np.array([5770.0, 28080.0, 31690.0])
    second = [(I.sum() - 2 * I[k]) / 2 for k in range(3)]  # ∫x'² dm = (Iyy + Izz − Ixx)/2
    want = np.zeros((4, 4))
    want[:3, :3] = m * np.outer(c, c) + np.diag(second)
    want[:3, 3] = want[3, :3] = m * c
    want[3, 3] = m
    np.testing.assert_allclose(H, want, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("variant", ["sphere", "box"])
def test_rigid_load_pseudo_inertia(variant):
    """Solid sphere R = 0.4: ∫x² dm = mR²/5; solid box a×b×c: ∫x² dm = m a²/12 (docs/spec.md §4)."""
    H = np.array(body(describe(build_model(variant)), "load")["pseudo_inertia"])
    m = 1000.0
    diag = [m * 0.4**2 / 5] * 3 if variant == "sphere" else [m * s**2 / 12 for s in (1.2, 0.8, 0.6)]
    np.testing.assert_allclose(H, np.diag([*diag, m]), rtol=1e-12, atol=1e-9)


def _in_plane_axis(desc, link):
    """The body axis that lies in the boom plane and is normal to the link.

    The boom plane's normal is the joint axis of boom 1 (its local z); we
    map it into the link's frame at the initial pose and take the third axis.
    """
    def rotation(name):
        R = np.eye(3)
        chain = []
        while name != "world":
            b = body(desc, name)
            chain.append(b)
            name = b["parent"]
        for b in reversed(chain):
            R = R @ np.array(b["B"])[:3, :3]
            for j in b["joints"]:
                angle = j["initial"] if j["kind"][0] == "R" else 0.0
                a = "xyz".index(j["kind"][1].lower())
                c, s = math.cos(angle), math.sin(angle)
                E = np.eye(3)
                i, k = [(1, 2), (2, 0), (0, 1)][a]
                E[i, i] = E[k, k] = c
                E[k, i], E[i, k] = s, -s
                R = R @ E
        return R

    normal = rotation("boom1")[:, 2]  # joint axis, perpendicular to the boom plane
    local_normal = rotation(link).T @ normal
    axial = _axes(link)[0]
    candidates = [k for k in range(3) if k != axial]
    return max(candidates, key=lambda k: 1 - abs(local_normal[k])), local_normal


@pytest.mark.parametrize("link", ["column", "boom1", "boom2", "telescope"])
def test_first_section_dimension_lies_in_the_boom_plane(desc, link):
    """docs/spec.md §2: 'The first dimension of a cross-section lies in the boom plane, the
    second along the joint axes'.  So ∫u² dm = ρL·J_u (J_u from the first
    dimension) belongs to the body axis that is in the boom plane and normal
    to the link, found here from the kinematics, not from the spec's list of
    which local axis that is for each frame."""
    L, kind, dims = SPEC_LINKS[link]
    A, Ju, Jv = section(kind, dims)
    u, local_normal = _in_plane_axis(desc, link)
    H = np.array(body(desc, link)["pseudo_inertia"])
    assert H[u, u] == pytest.approx(RHO * L * Ju, rel=1e-12), (
        f"{link}: the in-plane axis is local {'xyz'[u]} (boom-plane normal in the link frame "
        f"{np.round(local_normal, 12)}), but H[{u},{u}] = {H[u, u]:.6g} ≠ ρL·J_u = {RHO * L * Ju:.6g}")
