"""The MuJoCo benchmark peer rebuilds the same machine in the same coordinates."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

# benchmarks/ is a top-level directory of the repository, not part of the installed package
_ROOT = str(Path(__file__).resolve().parents[2])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)

from benchmarks import mujoco_peer as mp  # noqa: E402
from cranegen.model.describe import describe  # noqa: E402
from cranegen.model.file.reader import build_model, read_model_file  # noqa: E402

VARIANTS = read_model_file().variants

CYLINDERS = ("psi5", "z6", "psi7", "z8")


@pytest.fixture(scope="module", params=VARIANTS)
def variant(request):
    return request.param


@pytest.fixture(scope="module")
def description(variant):
    return describe(build_model(variant))


@pytest.fixture(scope="module")
def model(description):
    return mujoco.MjModel.from_xml_string(mp.build_mjcf(description, 1e-4))


def test_mjcf_builds_with_the_cranegen_coordinates(description, model):
    from importlib import import_module

    gen = import_module(f"cranegen.generated.{description['variant']}")
    coords = list(gen.COORDINATES)
    assert coords == description["coordinates"]
    assert model.nq == model.nv == len(coords)
    kinds = {int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)}
    assert all(int(model.jnt_type[j]) in kinds for j in range(model.njnt))
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    joints = {j["coordinate"]: j for b in description["bodies"] for j in b["joints"]}
    for k, name in enumerate(names):
        want = mujoco.mjtJoint.mjJNT_HINGE if joints[name]["type"] == "hinge" else mujoco.mjtJoint.mjJNT_SLIDE
        assert int(model.jnt_type[k]) == int(want)
        np.testing.assert_array_equal(model.jnt_axis[k], joints[name]["axis"])
        np.testing.assert_array_equal(model.jnt_pos[k], [0.0, 0.0, 0.0])
    # MuJoCo orders joints depth-first over the body tree; cranegen's order is not a
    # depth-first order (the column's cylinder is listed before boom 1's), so the two
    # cylinder pairs are swapped and every other coordinate keeps its index.
    assert names == mp.joint_order(description)
    perm = mp.permutation(description)
    assert [coords[i] for i in perm] == names
    moved = [c for i, c in enumerate(coords) if names[i] != c]
    assert set(moved) <= set(CYLINDERS)
    assert names[: coords.index("psi5")] == coords[: coords.index("psi5")]
    assert names[coords.index("z8") + 1:] == coords[coords.index("z8") + 1:]
    # qpos0 = 0 (no joint refs): qpos is cranegen's q itself, and the keyframe is the initial guess
    assert np.all(model.qpos0 == 0.0)
    np.testing.assert_array_equal(model.key_qpos[0], np.asarray(description["initial_guess"])[perm])
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.opt.timestep == 1e-4
    np.testing.assert_array_equal(model.opt.gravity, description["gravity"])


def test_mjcf_comes_from_the_json_description(description):
    # what `cranegen describe <variant> --json` prints rebuilds the same model
    again = json.loads(json.dumps(description))
    assert mp.build_mjcf(again, 1e-3) == mp.build_mjcf(description, 1e-3)


def test_elements_from_the_description(description, model):
    assert model.neq == len(description["cut_joints"]) + len(description["drives"])
    assert model.ntendon == 3 * len(description["supports"]) + len(description["ropes"])
    for r in description["ropes"]:
        t = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, r["name"])
        # dead band [0, l0]: tension-only elasticity
        np.testing.assert_allclose(model.tendon_lengthspring[t], [0.0, r["length"]], rtol=0, atol=0)
        assert model.tendon_stiffness[t] == pytest.approx(r["EA"] / r["length"], rel=1e-15)
    total = sum(b.get("mass", 0.0) for b in description["bodies"])
    assert mujoco.mj_getTotalmass(model) == pytest.approx(total, rel=1e-14)


def test_drive_reference_is_the_model_drive_law(description):
    from importlib import import_module

    gen = import_module(f"cranegen.generated.{description['variant']}")
    ends = [v for dr in description["drives"] for v in (dr["t_start"], dr["t_end"])]  # the half-open ends too
    for t in (0.0, 0.7, 1.05, 2.1, 3.3, 6.0, 9.0, 12.5, 16.8, 20.0, *ends):
        ours = mp.drive_reference(description, t)
        theirs = gen.drive_reference(t)
        for a, b in zip(ours, theirs):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_mass_matrices_agree(variant):
    err = mp.mass_matrix_errors(variant, n=20, seed=0)
    assert err["full"] < 1e-9, err
    assert err["crane"] < 1e-9 and err["load"] < 1e-9, err
    assert err["coupling_abs"] == 0.0, err


def test_forces_and_cut_joints_agree(variant):
    f = mp.force_check(variant, n=10)
    assert f["bias"] < 1e-9, f  # gravity + Coriolis: same equations of motion
    assert f["passive"] < 1e-5, f  # supports through far anchors (~δ⊥/D), ropes exact
    assert mp.cut_joint_check(variant, n=10) < 1e-12


def test_steps_and_holds_the_constraints():
    # what `make bench` times; the timings themselves are not asserted (bench reports them)
    res = mp.mujoco_step_us("lumped", timestep=1e-3, n_steps=200, repeats=1)
    assert res["finite"] and res["nq"] == 17
    assert res["solver_iterations_last_step"] >= 1
    # from the (not equilibrated) initial guess; tc = 2 ms holds the loops and drives
    assert res["constraint_residuals_end"]["cut_joints"] < 1e-4
    assert res["constraint_residuals_end"]["drives"] < 1e-4


def test_faithful_run_tracks_the_prescribed_drives(variant):
    """The peer's drive equalities, re-targeted before every step as in the timed
    faithful run, make the drive coordinates follow cranegen's reference law.

    Over the whole lifting phase (z6 strokes 0.3 m in 2 s) the tracking error
    stays below 0.1 mm at every step; without the feed-forward of
    :func:`drive_targets` MuJoCo's drive lags by ~2 tc ṙ ≈ 1 mm and this fails.
    """
    h = 1e-3
    desc, m, d = mp.load_model(variant, h)
    t_end = max(dr["t_end"] for dr in desc["drives"] if dr["phase"] == "lifting")
    n = int(round(t_end / h))
    mp.set_drive_targets(m, desc, 0.5 * h)
    mujoco.mj_forward(m, d)
    drive_error, cut_error = [], []
    for k in range(n):
        mp.set_drive_targets(m, desc, (k + 0.5) * h)
        mujoco.mj_step(m, d)
        res = mp.constraint_residuals(m, d, desc, (k + 1) * h)
        drive_error.append(res["drives"])
        cut_error.append(res["cut_joints"])
    assert np.all(np.isfinite(d.qpos))
    r0, _, _ = mp.drive_reference(desc, 0.0)
    r1, _, _ = mp.drive_reference(desc, n * h)
    assert np.abs(r1 - r0).max() > 0.25  # the lifting cylinder really moved (0.3 m)
    # the drive coordinates, read back from MuJoCo in its own joint order, follow r(t)
    jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, dr["coordinate"]) for dr in desc["drives"]]
    np.testing.assert_allclose(d.qpos[m.jnt_qposadr[jids]], r1, rtol=0, atol=1e-4)
    assert max(drive_error) < 1e-4, max(drive_error)
    # from the (not equilibrated) initial guess the loops close within the first 0.1 s and stay closed
    assert max(cut_error[int(round(0.1 / h)):]) < 1e-4, max(cut_error)


def test_solref_below_refsafe_is_refused(description):
    with pytest.raises(ValueError):
        mp.build_mjcf(description, 1e-3, solref=(1e-3, 1.0))
