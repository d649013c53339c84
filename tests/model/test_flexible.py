"""Flexible links in rigid finite elements (``segments = n``) and joint spring-dampers (``[[springs]]``).

Reading only, no derivation: the expansion of :mod:`cranegen.model.flexible`
as data (element lengths, masses, stiffness, where children and points go),
and bad inputs of the two new parts of the format, each one line and exit 2
through ``cranegen describe`` like every other bad model file.
"""

from __future__ import annotations

from fractions import Fraction

import pytest

from cranegen.model import flexible, sections
from cranegen.model.file.reader import read_model_file
from test_model_file_errors import ARM, _check_one_line, before, describe, edit, good_model

# the one-link machine of docs/model-format.md with a steel section and its link in 4 parts
STEEL = ('link = { shape = "rhs", b = 0.20, h = 0.15, t = 0.006 }',
         'link = { shape = "rhs", b = 0.20, h = 0.15, t = 0.006, E = 2.1e11, G = 8.1e10 }')
SEGMENTS = ('inertia = { section = "link", length = 3.0, axis = "x", in_plane = "y" }',
            'inertia = { section = "link", length = 3.0, axis = "x", in_plane = "y" }\nsegments = 4')


def flexible_text(*more) -> str:
    return edit(good_model(), STEEL, SEGMENTS, *more)


def _read(tmp_path, text):
    path = tmp_path / "m.toml"
    path.write_text(text)
    return read_model_file(path).model("lumped")


def test_division_half_elements_at_the_ends():
    d = flexible.Division(3.0, 4)
    assert d.lengths == (0.375, 0.75, 0.75, 0.75, 0.375)
    assert d.starts == (0.0, 0.375, 1.125, 1.875, 2.625)
    assert sum(d.exact_starts[1:]) == sum((k - Fraction(1, 2)) * Fraction(3, 4) for k in range(1, 5))
    # a position belongs to the element that starts at or before it; the tip to the last one
    assert [d.element_at(s) for s in (0.0, 0.374, 0.375, 1.2, 2.9, 3.0, 3.5)] == [0, 0, 1, 2, 4, 4, 4]


def test_torsion_constants():
    # a round tube and a round bar: the polar moment J_u + J_v
    for shape, dims, sec in (("chs", {"d": 0.1, "t": 0.01}, sections.chs(0.1, 0.01)),
                             ("cs", {"d": 0.04}, sections.cs(0.04))):
        assert flexible.torsion_constant(shape, dims) == pytest.approx(sec.J_u + sec.J_v, rel=1e-14)
    # Bredt for a thin square tube tends to t a^3 (a the mid-wall side) as t/a -> 0
    a, t = 1.0, 1e-4
    assert flexible.torsion_constant("rhs", {"b": a + t, "h": a + t, "t": t}) == pytest.approx(t * a**3, rel=1e-12)


def test_a_link_in_segments_is_the_rigid_link_cut_in_pieces(tmp_path):
    rigid = _read(tmp_path, edit(good_model(), STEEL))
    flex = _read(tmp_path, flexible_text())
    values = {p.name: p.default for p in flex.parameters}
    elements = [b for b in flex.bodies if b.name == "link" or b.name.startswith("link_e")]
    assert [b.name for b in elements] == ["link", "link_e1", "link_e2", "link_e3", "link_e4"]
    assert [b.parent for b in elements] == ["world", "link", "link_e1", "link_e2", "link_e3"]
    assert elements[0].joints == rigid.body("link").joints and elements[0].constant == rigid.body("link").constant
    assert [[j.kind for j in b.joints] for b in elements[1:]] == [["Rz"]] * 4  # about v = z, the luffing axis
    assert [b.constant for b in elements[1:]] == [(("Tr", 0.375, 0.0, 0.0),)] + [(("Tr", 0.75, 0.0, 0.0),)] * 3
    # mass, first and second moments about the link's root add up to the rigid link's
    rv = {p.name: p.default for p in rigid.parameters}
    starts = flexible.Division(3.0, 4).starts
    mass = sum(values[f"{b.name}_mass"] for b in elements)
    first = sum(values[f"{b.name}_mass"] * (s + values[f"{b.name}_com"]) for b, s in zip(elements, starts))
    about_root = sum(values[f"{b.name}_I_v"] + values[f"{b.name}_mass"] * (s + values[f"{b.name}_com"]) ** 2
                     for b, s in zip(elements, starts))
    assert mass == pytest.approx(rv["link_mass"], rel=1e-14)
    assert first == pytest.approx(rv["link_mass"] * rv["link_com"], rel=1e-14)
    assert about_root == pytest.approx(rv["link_I_v"] + rv["link_mass"] * rv["link_com"] ** 2, rel=1e-14)
    # stiffness E J_u / (L/n), the damper off by default; one spring per part
    sec = sections.rhs(0.20, 0.15, 0.006)
    assert values["link_k_bend"] == pytest.approx(2.1e11 * sec.J_u / 0.75, rel=1e-14)
    assert values["link_c_bend"] == 0.0
    assert [(s.coordinate, s.stiffness, s.damping) for s in flex.joint_springs] == [
        (f"link_bend{k}", "link_k_bend", "link_c_bend") for k in range(1, 5)]
    # the tip point moves to the last element, 0.375 m from its start
    tip = flex.point("tip")
    assert (tip.body, tip.position) == ("link_e4", (0.375, 0, 0))


def test_three_d_links_bend_both_ways_and_twist(tmp_path):
    m = _read(tmp_path, flexible_text((SEGMENTS[1], SEGMENTS[1] + '\nflex = "3d"\nsegment_damping = 1e-4')))
    e1 = m.body("link_e1")
    assert [(j.kind, j.coordinate) for j in e1.joints] == [("Rz", "link_bend1"), ("Ry", "link_sway1"),
                                                          ("Rx", "link_twist1")]
    v = {p.name: p.default for p in m.parameters}
    sec = sections.rhs(0.20, 0.15, 0.006)
    jt = flexible.torsion_constant("rhs", {"b": 0.20, "h": 0.15, "t": 0.006})
    assert v["link_k_sway"] == pytest.approx(2.1e11 * sec.J_v / 0.75, rel=1e-14)
    assert v["link_k_twist"] == pytest.approx(8.1e10 * jt / 0.75, rel=1e-14)
    assert v["link_c_twist"] == pytest.approx(1e-4 * v["link_k_twist"], rel=1e-14)
    assert len(m.joint_springs) == 12


def test_a_child_goes_to_the_element_at_its_position(tmp_path):
    text = before(flexible_text(), "[points]\n", ARM.replace('["Tr", 3.0, 0, 0]', '["Tr", 1.2, 0, 0]'))
    m = _read(tmp_path, text)
    arm = m.body("arm")
    assert arm.parent == "link_e2" and arm.constant[0][0] == "Tr"
    assert Fraction(repr(arm.constant[0][1])) == Fraction("1.2") - Fraction("1.125")


def test_explicit_spring_with_offset_and_preload(tmp_path):
    text = before(good_model(), "[points]\n",
                  '[[springs]]\nname = "luff_spring"\ncoordinate = "luff"\nstiffness = "k_luff"\n'
                  'damping = "c_luff"\noffset = "post_height/4"\npreload = 150.0\n\n')
    text = edit(text, ('drive_law = {', 'k_luff = { default = 2.0e4, unit = "N*m/rad" }\n'
                                        'c_luff = { default = 50.0, unit = "N*m*s/rad" }\ndrive_law = {'))
    m = _read(tmp_path, text)
    (s,) = m.joint_springs
    assert (s.name, s.coordinate, s.stiffness, s.damping, s.offset, s.preload) == (
        "luff_spring", "luff", "k_luff", "c_luff", "post_height/4", 150.0)


# --- bad inputs: one line, exit 2 -----------------------------------------------------------------------

SPRING = '[[springs]]\nname = "s1"\ncoordinate = "luff"\nstiffness = "k_luff"\ndamping = "c_luff"\n\n'
SPRING_PARAMS = ('drive_law = {', 'k_luff = { default = 2.0e4, unit = "N*m/rad" }\n'
                                  'c_luff = { default = 50.0, unit = "N*m*s/rad" }\ndrive_law = {')


def _with_spring(*pairs):
    return edit(before(good_model(), "[points]\n", SPRING), SPRING_PARAMS, *pairs)


BAD = {
    "segments = 0": (flexible_text(("segments = 4", "segments = 0")), "bodies[0].segments",
                     ["expected a whole number of parts >= 1, got 0"]),
    "segments not whole": (flexible_text(("segments = 4", "segments = 2.5")), "bodies[0].segments",
                           ["got 2.5"]),
    "segments a boolean": (flexible_text(("segments = 4", "segments = true")), "bodies[0].segments",
                           ["got True"]),
    "negative E": (edit(flexible_text(), ("E = 2.1e11", "E = -2.1e11")), "sections.link.E",
                   ["must be > 0"]),
    "G not below E": (edit(flexible_text(), ("G = 8.1e10", "G = 3e11")), "sections.link.G",
                      ["is not below E"]),
    "G without E": (edit(flexible_text(), ("E = 2.1e11, ", "")), "sections.link.G", ["G without E"]),
    "section without E": (edit(good_model(), SEGMENTS), "sections.link", ["gives no E"]),
    "3d without G": (edit(good_model(), (STEEL[0], STEEL[1].replace(", G = 8.1e10", "")),
                          (SEGMENTS[0], SEGMENTS[1] + '\nflex = "3d"')),
                     "sections.link", ["flex = \"3d\"", "no G"]),
    "unknown flex": (flexible_text((SEGMENTS[1], SEGMENTS[1] + '\nflex = "curvy"')), "bodies[0].flex",
                     ["unknown flex 'curvy' (allowed: plane, 3d)"]),
    "negative segment damping": (flexible_text((SEGMENTS[1], SEGMENTS[1] + "\nsegment_damping = -1e-4")),
                                 "bodies[0].segment_damping", ["must be >= 0"]),
    "flex without segments": (edit(good_model(), STEEL, (SEGMENTS[0], SEGMENTS[0] + '\nflex = "3d"')),
                              "bodies[0].flex", ["only for a link in segments"]),
    "segments of given mass properties": (
        edit(before(good_model(), "[points]\n", ARM), (ARM.splitlines()[5], ARM.splitlines()[5] + "\nsegments = 2")),
        "bodies[1].segments", ["needs inertia = { section = ..."]),
    "point position an expression on a segmented link": (
        flexible_text(("tip = { body = \"link\", position = [3.0, 0, 0] }",
                       "tip = { body = \"link\", position = [\"post_height\", 0, 0] }")),
        "points.tip.position", ["link 'link' is in segments", "must be a number"]),
    "spring on an unknown coordinate": (_with_spring(('coordinate = "luff"\nstiffness', 'coordinate = "lufff"\nstiffness')),
                                        "springs[0].coordinate", ["unknown coordinate 'lufff'", "did you mean 'luff'"]),
    "spring with an undefined stiffness": (_with_spring(('stiffness = "k_luff"', 'stiffness = "k_lift"')),
                                           "springs[0].stiffness", ["unknown parameter 'k_lift'"]),
    "spring with a negative stiffness": (_with_spring(('default = 2.0e4', 'default = -2.0e4')),
                                         "springs[0].stiffness", ["-20000 at its default (allowed: >= 0)"]),
    "spring with a bad offset": (_with_spring(('damping = "c_luff"\n\n', 'damping = "c_luff"\noffset = "1/0"\n\n')),
                                 "springs[0].offset", ["no finite real value"]),
    "two springs of one name": (before(_with_spring(), "[points]\n", SPRING), "springs", ["duplicate spring name 's1'"]),
}


@pytest.mark.parametrize("text, field, fragments", list(BAD.values()), ids=list(BAD))
def test_bad_flexible_input(tmp_path, capsys, text, field, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, err = describe(capsys, path)
    assert code == 2, f"exit code {code}, expected 2; stderr:\n{err}"
    _check_one_line(err, path, field, fragments)


def test_bad_cases_are_distinct():
    assert len({t for t, _f, _m in BAD.values()}) == len(BAD)
    assert len(BAD) >= 10
