"""The drawing, the numpy kinematics, the meshes and the frame sampling behind animate/view/plot (no compiling)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cranegen.errors import UserError
from cranegen.model.drawing import _solid_of_inertia, drawing
from cranegen.study.cycle.results import phase_numbers
from cranegen.study.view.animation import frame_times, sample_at
from cranegen.study.view.kinematics import body_poses, point_positions
from cranegen.study.view.meshes import CYLINDER_SIDES, solid_mesh
from cranegen.study.view.runs import phase_at, read_run


def _body(name, parent, B, joints, shape=None):
    return {"name": name, "label": name, "parent": parent, "B": B, "joints": joints, "shape": shape}


def _tr(x, y, z):
    return [[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]]


def test_kinematics_chain_turns_and_slides_as_written():
    # a: Tr(1,0,0) then Rz(q0); b: Tr(2,0,0) then Tz(q1); point p at (0,0,1) in b
    d = {"coordinates": ["q0", "q1"],
         "bodies": [_body("a", "world", _tr(1, 0, 0), [["Rz", "q0"]]), _body("b", "a", _tr(2, 0, 0), [["Tz", "q1"]])],
         "points": [{"name": "p", "body": "b", "position": [0, 0, 1]}]}
    q = np.array([[0.0, 0.0], [math.pi / 2, 0.5], [math.pi, -1.0]])
    p = point_positions(d, body_poses(d, q))["p"]
    np.testing.assert_allclose(p, [[3, 0, 1], [1, 2, 1.5], [-1, 0, 0]], atol=1e-12)


@pytest.mark.parametrize("kind, axis, expected", [("Rx", [0, 1, 0], [0, 0, 1]), ("Ry", [0, 0, 1], [1, 0, 0]),
                                                  ("Rz", [1, 0, 0], [0, 1, 0])])
def test_rotations_are_right_handed(kind, axis, expected):
    d = {"coordinates": ["a"], "bodies": [_body("b", "world", _tr(0, 0, 0), [[kind, "a"]])],
         "points": [{"name": "p", "body": "b", "position": axis}]}
    np.testing.assert_allclose(point_positions(d, body_poses(d, [[math.pi / 2]]))["p"][0], expected, atol=1e-12)


def _shape(d, body):
    return next(b["shape"] for b in d["bodies"] if b["name"] == body)


def test_paper_loads_are_drawn_in_their_true_shape_at_the_runs_parameters():
    assert _shape(drawing(None, "lumped"), "load")["kind"] == "point"
    sphere = _shape(drawing(None, "sphere"), "load")
    assert sphere["kind"] == "sphere" and sphere["radius"] == pytest.approx(0.40, rel=1e-12)
    assert _shape(drawing(None, "sphere", {"sphere_radius": 0.55}), "load")["radius"] == pytest.approx(0.55, rel=1e-12)
    box = _shape(drawing(None, "box"), "load")
    np.testing.assert_allclose(box["size"], [1.2, 0.8, 0.6], rtol=1e-12)
    wide = drawing(None, "box", {"box_size_x": 2.0, "not_a_parameter": 1.0})
    np.testing.assert_allclose(_shape(wide, "load")["size"], [2.0, 0.8, 0.6], rtol=1e-12)
    corner = next(p for p in wide["points"] if p["name"] == "corner1")
    assert corner["position"][0] == pytest.approx(1.0)


def test_links_are_the_prisms_of_their_sections():
    d = drawing(None, "box")
    boom1 = _shape(d, "boom1")  # rhs 360 x 280 (b along in_plane y), 2.45 m along x, from 0 to L
    assert boom1["kind"] == "box" and boom1["section"] == "boom1"
    np.testing.assert_allclose(boom1["size"], [2.45, 0.36, 0.28])
    np.testing.assert_allclose(np.asarray(boom1["frame"])[:3, 3], [1.225, 0, 0])
    rod = _shape(d, "cyl2_rod")  # cs d = 40 mm, 1.0 m along z
    assert rod["kind"] == "cylinder" and rod["radius"] == pytest.approx(0.02) and rod["length"] == pytest.approx(1.0)
    drawn = [b["name"] for b in d["bodies"] if b["shape"] is not None]
    assert drawn == ["base", "column", "boom1", "boom2", "telescope", "cyl1_barrel", "cyl1_rod", "cyl2_barrel",
                     "cyl2_rod", "load"]


def test_a_solid_box_is_recovered_from_its_inertia():
    m, a, b, c = 730.0, 2.1, 0.35, 1.4
    moments = [m * (b**2 + c**2) / 12, m * (a**2 + c**2) / 12, m * (a**2 + b**2) / 12]
    solid = _solid_of_inertia(m, [0.1, 0.2, 0.3], moments)
    assert solid["kind"] == "box"
    np.testing.assert_allclose(solid["size"], [a, b, c], rtol=1e-12)
    np.testing.assert_allclose(np.asarray(solid["frame"])[:3, 3], [0.1, 0.2, 0.3])


def _signed_volume(v, tri):
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


@pytest.mark.parametrize("shape, volume", [
    ({"kind": "box", "size": [1.2, 0.8, 0.6], "frame": _tr(0.5, 0, 0)}, 1.2 * 0.8 * 0.6),
    ({"kind": "cylinder", "radius": 0.1, "length": 2.0, "frame": _tr(0, 0, 1)},
     CYLINDER_SIDES / 2 * 0.1**2 * math.sin(2 * math.pi / CYLINDER_SIDES) * 2.0),
    ({"kind": "sphere", "radius": 0.4, "frame": _tr(0, 0, 0)}, None),
])
def test_meshes_are_closed_and_outward(shape, volume):
    v, tri = solid_mesh(shape)
    directed = [(int(a), int(b)) for t in tri for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))]
    assert len(set(directed)) == len(directed)  # each directed edge once: consistently oriented
    assert all((b, a) in set(directed) for a, b in directed)  # and every edge shared: closed
    vol = _signed_volume(v - np.asarray(shape["frame"])[:3, 3], tri)
    if volume is None:  # an inscribed polyhedron: a little less than the sphere
        assert 0.85 * 4 / 3 * math.pi * 0.4**3 < vol < 4 / 3 * math.pi * 0.4**3
    else:
        assert vol == pytest.approx(volume, rel=1e-12)


def test_frames_decimate_to_the_last_sample_at_or_before():
    times = frame_times(1.05, 10.0)
    np.testing.assert_allclose(times, [0, .1, .2, .3, .4, .5, .6, .7, .8, .9, 1.0, 1.05])
    t = np.arange(0, 1.051, 0.001)
    np.testing.assert_array_equal(sample_at(t, t, times), t[np.round(times * 1000).astype(int)])
    assert sample_at(t, t, np.array([5.0]))[0] == t[-1]  # a shorter run stays at its end


def test_phase_column_numbers_the_windows_and_zero_at_rest():
    windows = [("a", 0.0, 1.0), ("b", 1.5, 2.0)]
    t = np.array([0.0, 0.5, 1.0, 1.2, 1.5, 2.0, 2.5])
    np.testing.assert_array_equal(phase_numbers(t, windows), [1, 1, 0, 0, 2, 2, 0])
    assert [phase_at(windows, x) for x in (0.2, 1.2, 1.7, 3.0)] == ["a", "rest", "b", "rest"]


def test_run_folders_are_checked(tmp_path):
    with pytest.raises(UserError, match="does not exist"):
        read_run(tmp_path / "nothing")
    with pytest.raises(UserError, match="no timeseries.npz"):
        read_run(tmp_path)
    np.savez(tmp_path / "timeseries.npz", data=np.zeros((2, 2)), names=np.array(["t", "E_load"]),
             units=np.array(["s", "J"]))
    (tmp_path / "summary.json").write_text(json.dumps({"variant": "box", "mass_kg": 1000.0}))
    run = read_run(tmp_path)
    assert run.label == "box 1000 kg"
    with pytest.raises(UserError, match="did you mean E_load"):
        run.column("E_lod")
