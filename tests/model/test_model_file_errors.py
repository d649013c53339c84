"""Bad model files: one line naming the file, the field and what is allowed; exit code 2, never a traceback.

Every bad file is a small edit of one good machine (:func:`good_model`, the
one-link crane of ``docs/model-format.md``), written into ``tmp_path`` and
read through the real command line, ``cranegen describe VARIANT --model
FILE`` (a few through ``cranegen build --model FILE -o DIR``, which must
leave no output folder behind).  Each case asserts the exit code, that
stderr is exactly one line, that the line names the file and the field, and
the part of the message that says what is wrong.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cranegen import cli
from cranegen.model.file.reader import builtin_path

# The minimal complete example of docs/model-format.md: a luffing link on a fixed post, one lumped load.
GOOD = '''\
format = 1
name = "one-link"
title = "one luffing link on a fixed post, with a lumped load"

[parameters]
gravity = { default = 9.81, unit = "m/s^2", description = "gravitational acceleration along -z" }
post_height = { default = 2.0, unit = "m", description = "height of the luffing hinge above the ground" }
link = "section inertia"
baumgarte_alpha = { default = 20.0, unit = "1/s", description = "Baumgarte velocity gain" }
baumgarte_beta = { default = 20.0, unit = "1/s", description = "Baumgarte position gain" }
drive_law = { default = 0, unit = "-", description = "0 cycloidal, 1 harmonic, 2 quintic polynomial" }

[sections]
link = { shape = "rhs", b = 0.20, h = 0.15, t = 0.006 }

[[bodies]]
name = "link"
label = "luffing link"
parent = "world"
B = [["Tr", 0, 0, "post_height"], ["Rx", 90]]
joints = [{ kind = "Rz", coordinate = "luff", initial_deg = 30, unit = "rad" }]
inertia = { section = "link", length = 3.0, axis = "x", in_plane = "y" }

[points]
tip = { body = "link", position = [3.0, 0, 0] }

[phases]
raise = [0.0, 2.0]

[[drives]]
name = "d1"
coordinate = "luff"
phase = "raise"
label = "luffing angle"
key = "d1_luff_deg"
stroke = [30, 45]
stroke_unit = "deg"
limits = [0, 1.5]

[loads.lumped]
label = "lumped mass"
step = 1e-3

[loads.lumped.parameters]
load_mass = { default = 500.0, unit = "kg", description = "mass of the load" }
rope_EA = { default = 1.0e7, unit = "N", description = "axial stiffness EA of the rope" }
rope_damping = { default = 1.0e3, unit = "N*s/m", description = "damping of the rope" }
rope_length = { default = 1.0, unit = "m", description = "unstretched length of the rope" }

[loads.lumped.body]
label = "lumped mass"
joints = [
    { kind = "Tx", coordinate = "load_x", initial = 2.598, unit = "m" },
    { kind = "Ty", coordinate = "load_y", initial = 0.0, unit = "m" },
    { kind = "Tz", coordinate = "load_z", initial = 2.495, unit = "m" },
]
inertia = { mass = "load_mass", com = [0, 0, 0], principal = [0, 0, 0] }

[loads.lumped.points]
load_attachment = { position = [0, 0, 0] }

[[loads.lumped.ropes]]
name = "rope"
from = "tip"
to = "load_attachment"
EA = "rope_EA"
damping = "rope_damping"
length = "rope_length"
'''

# A second link on the tip of the first, inserted before [points]: for trees, cycles and cut joints.
ARM = '''\
[[bodies]]
name = "arm"
parent = "link"
B = [["Tr", 3.0, 0, 0]]
joints = [{ kind = "Rz", coordinate = "fold", initial_deg = -30, unit = "rad" }]
inertia = { mass = 50, com = [1.0, 0, 0], principal = [0.1, 4.0, 4.0] }

'''

# A file that adds a load to a base file (`extends`).
EXTENSION = '''\
format = 1
name = "one-link-heavy"
extends = "base.toml"

[loads.heavy]
label = "heavy lumped mass"
step = 1e-3

[loads.heavy.parameters]
load_mass = { default = 2000.0, unit = "kg" }
heavy_EA = { default = 2.0e7, unit = "N" }
heavy_damping = { default = 2.0e3, unit = "N*s/m" }

[loads.heavy.body]
name = "heavy"
joints = [
    { kind = "Tx", coordinate = "heavy_x", initial = 2.598, unit = "m" },
    { kind = "Ty", coordinate = "heavy_y", initial = 0.0, unit = "m" },
    { kind = "Tz", coordinate = "heavy_z", initial = 2.495, unit = "m" },
]
inertia = { mass = "load_mass" }

[loads.heavy.points]
heavy_attachment = { position = [0, 0, 0] }

[[loads.heavy.ropes]]
name = "rope"
from = "tip"
to = "heavy_attachment"
EA = "heavy_EA"
damping = "heavy_damping"
length = 1.0
'''


def good_model() -> str:
    """The TOML text of a valid small machine (a copy: edit it freely)."""
    return str(GOOD)


def edit(text: str, *pairs: tuple[str, str]) -> str:
    """``text`` with each ``old`` replaced by ``new``; ``old`` must occur exactly once (the edit is the case)."""
    for old, new in pairs:
        assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times in the model"
        text = text.replace(old, new)
    return text


def before(text: str, anchor: str, insert: str) -> str:
    """``text`` with ``insert`` placed just before the (unique) line ``anchor``."""
    return edit(text, (anchor, insert + anchor))


def without(text: str, line: str) -> str:
    """``text`` without one line (which must occur exactly once)."""
    return edit(text, (line + "\n", ""))


def run(capsys, argv) -> tuple[int, str]:
    code = cli.main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.err


def describe(capsys, path: Path, variant: str = "lumped") -> tuple[int, str]:
    return run(capsys, ["describe", variant, "--model", path])


# --- the good files pass ------------------------------------------------------------------

def test_the_good_model_passes(tmp_path, capsys):
    path = tmp_path / "one-link.toml"
    path.write_text(good_model())
    code, err = describe(capsys, path)
    assert code == 0, err
    assert err == ""


def test_the_good_model_builds(tmp_path, capsys):
    path = tmp_path / "one-link.toml"
    path.write_text(good_model())
    out = tmp_path / "pkg"
    code, err = run(capsys, ["build", "--model", path, "-o", out, "-q"])
    assert code == 0, err
    assert {"__init__.py", "lumped.c", "lumped.py", "model.toml"} <= {p.name for p in out.iterdir()}


def test_the_good_extension_passes(tmp_path, capsys):
    (tmp_path / "base.toml").write_text(good_model())
    path = tmp_path / "heavy.toml"
    path.write_text(EXTENSION)
    code, err = describe(capsys, path, "heavy")
    assert code == 0, err
    code, err = describe(capsys, path, "lumped")  # the base's loads come along
    assert code == 0, err


def test_the_good_model_with_a_second_link_passes(tmp_path, capsys):
    path = tmp_path / "two-link.toml"
    path.write_text(before(good_model(), "[points]\n", ARM))
    code, err = describe(capsys, path)
    assert code == 0, err


def _documented(heading: str) -> str:
    """The first TOML example after ``heading`` in docs/model-format.md."""
    doc = (Path(__file__).resolve().parents[2] / "docs" / "model-format.md").read_text()
    return doc.split(heading, 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]


def test_the_documented_example_is_the_good_model():
    assert _documented("## A minimal complete example") == good_model()


def test_the_documented_extension_passes(tmp_path, capsys):
    path = tmp_path / "paper-crane-heavy.toml"
    path.write_text(_documented("## `extends`: adding loads"))
    code, err = describe(capsys, path, "heavy")
    assert code == 0, err


@pytest.mark.parametrize("variant", ["lumped", "sphere", "box"])
def test_the_paper_crane_file_passes(capsys, variant):
    code, err = describe(capsys, builtin_path("paper-crane"), variant)
    assert code == 0, err
    assert err == ""


# --- bad files ------------------------------------------------------------------------------

G = good_model()
TWO = before(G, "[points]\n", ARM)  # the good machine with the arm (valid, see above)
LOAD_INERTIA = 'inertia = { mass = "load_mass", com = [0, 0, 0], principal = [0, 0, 0] }'
LINK_JOINT = '[{ kind = "Rz", coordinate = "luff", initial_deg = 30, unit = "rad" }]'
LINK_INERTIA = 'inertia = { section = "link", length = 3.0, axis = "x", in_plane = "y" }'

# id -> (file text, the field the message names, fragments of the message); each file is written as bad.toml
# and described with variant "lumped".
CASES = {
    # -- the kinematic tree
    "unknown parent": (
        edit(G, ('parent = "world"', 'parent = "post"')),
        "bodies[0].parent", ["unknown parent 'post' (allowed: world)"]),
    "cycle in the tree": (
        edit(TWO, ('parent = "world"', 'parent = "arm"')),
        "bodies[0].parent", ["cycle in the kinematic tree: link -> arm -> link"]),
    "body listed before its parent": (
        before(G, '[[bodies]]\nname = "link"', ARM),
        "bodies[0].parent", ["body 'arm' is listed before its parent 'link'", "(allowed: parents first)"]),
    "body is its own parent": (
        edit(G, ('parent = "world"', 'parent = "link"')),
        "bodies[0].parent", ["cycle in the kinematic tree: link -> link"]),
    # -- duplicate names
    "duplicate body name": (
        edit(TWO, ('name = "arm"', 'name = "link"'),
             ('parent = "link"\nB = [["Tr", 3.0', 'parent = "world"\nB = [["Tr", 3.0')),
        "bodies", ["duplicate body name 'link'"]),
    "duplicate coordinate name": (
        edit(TWO, ('coordinate = "fold"', 'coordinate = "luff"')),
        "bodies", ["duplicate coordinate name 'luff'"]),
    "duplicate parameter name (load and machine)": (
        before(G, 'rope_EA = {', 'gravity = { default = 9.81, unit = "m/s^2" }\n'),
        "loads.lumped.parameters.gravity", ["duplicate parameter name 'gravity' (the machine has it)"]),
    "duplicate parameter name (section inertia)": (
        before(G, "baumgarte_alpha", 'link_mass = { default = 100.0, unit = "kg" }\n'),
        "bodies[0].inertia", ["the section inertia defines parameter 'link_mass', which [parameters] already has"]),
    "duplicate parameter name (a drive's runtime parameter)": (
        before(G, "baumgarte_alpha", 'd1_t_end = { default = 2.0, unit = "s" }\n'),
        "drives[0].name", ["drive 'd1' defines parameter 'd1_t_end', which the machine already has"]),
    "load parameter named like a machine coordinate": (
        before(G, 'rope_EA = {', 'luff = { default = 1.0, unit = "rad" }\n'),
        "loads.lumped.parameters.luff", ["has the name of a coordinate of the machine"]),
    "a name that is a coordinate's velocity": (
        before(G, "baumgarte_alpha", 'luff_dot = { default = 0.1, unit = "rad/s" }\n'),
        "parameters.luff_dot", ["'luff_dot' is the name of the velocity of coordinate 'luff'"]),
    "reserved name": (
        edit(G, ('coordinate = "load_y"', 'coordinate = "t"')),
        "loads.lumped.body.joints[1].coordinate", ["'t' is not a usable name"]),
    # -- expressions
    "undefined parameter in B": (
        edit(G, ('"post_height"]', '"post_heigth"]')),
        "bodies[0].B[0][3]", ["undefined parameter 'post_heigth'", "did you mean 'post_height'?"]),
    "undefined parameter in a point": (
        edit(G, ("position = [3.0, 0, 0]", 'position = ["link_length", 0, 0]')),
        "points.tip.position[0]", ["undefined parameter 'link_length'"]),
    "undefined parameter in an inertia": (
        edit(G, (LOAD_INERTIA, LOAD_INERTIA.replace('mass = "load_mass"', 'mass = "load_mas"'))),
        "loads.lumped.body.inertia.mass", ["undefined parameter 'load_mas'", "did you mean 'load_mass'?"]),
    "undefined parameter in a rope length": (
        edit(G, ('length = "rope_length"', 'length = "rope_lenght + 0.1"')),
        "loads.lumped.ropes[0].length", ["undefined parameter 'rope_lenght'", "did you mean 'rope_length'?"]),
    "expression that is not arithmetic (a call)": (
        edit(G, ('"post_height"]', '"__import__(\'os\')"]')),
        "bodies[0].B[0][3]", ["uses 'call'", "(allowed: numbers, parameter names, + - * / **, parentheses)"]),
    "default that is not arithmetic (an attribute)": (
        edit(G, ("post_height = { default = 2.0", 'post_height = { default = "os.sep"')),
        "parameters.post_height.default", ["uses 'attribute'"]),
    "default that uses a name": (
        edit(G, ("post_height = { default = 2.0", 'post_height = { default = "2*gravity"')),
        "parameters.post_height.default", ["uses names (gravity); a default must be a number"]),
    "default that overflows": (
        edit(G, ("post_height = { default = 2.0", 'post_height = { default = "10.0**1000"')),
        "parameters.post_height.default", ["'10.0**1000' has no finite real value"]),
    "default that is complex": (
        edit(G, ("post_height = { default = 2.0", 'post_height = { default = "(-4)**0.5"')),
        "parameters.post_height.default", ["has no finite real value (the result is a complex number)"]),
    "expression that divides by zero at the defaults": (
        edit(G, ("position = [3.0, 0, 0]", 'position = ["3.0/(post_height - 2.0)", 0, 0]')),
        "points.tip.position[0]", ["has no finite real value at the parameter defaults"]),
    # -- joints
    "joint kind that does not exist": (
        edit(G, ('kind = "Rz"', 'kind = "Rzz"')),
        "bodies[0].joints[0].kind", ["unknown joint kind 'Rzz'", "did you mean 'Rz'?",
                                     "(allowed: Tx, Ty, Tz, Rx, Ry, Rz)"]),
    "joint without a unit": (
        edit(G, (LINK_JOINT, LINK_JOINT.replace(', unit = "rad"', ""))),
        "bodies[0].joints[0].unit", ["missing: the unit of coordinate 'luff'", "(allowed: rad for a Rz joint)"]),
    "wrong unit for a joint kind": (
        edit(G, ('"load_x", initial = 2.598, unit = "m"', '"load_x", initial = 2.598, unit = "rad"')),
        "loads.lumped.body.joints[0].unit", ["'rad' for a Tx joint (allowed: m)"]),
    "degrees on a sliding joint": (
        edit(G, ('coordinate = "load_x", initial = 2.598', 'coordinate = "load_x", initial_deg = 2.598')),
        "loads.lumped.body.joints[0].initial_deg", ["a Tx joint slides (allowed: initial, in m)"]),
    # -- cut joints
    "cut joint whose points are on the same body": (
        before(edit(G, ("tip = { body", 'mid = { body = "link", position = [1.5, 0, 0] }\ntip = { body')),
               "[phases]", '[[cut_joints]]\nname = "loop"\npoints = ["mid", "tip"]\nframe = "link"\n'
                           'components = ["x", "y"]\n\n'),
        "cut_joints[0].points", ["both points are on body 'link'", "(allowed: points on different bodies)"]),
    "cut joint frame that is not an ancestor": (
        before(edit(TWO, ("tip = { body", 'arm_end = { body = "arm", position = [2.0, 0, 0] }\ntip = { body')),
               "[phases]", '[[cut_joints]]\nname = "loop"\npoints = ["tip", "arm_end"]\nframe = "arm"\n'
                           'components = ["x", "y"]\n\n'),
        "cut_joints[0].frame", ["body 'link' is not below 'arm' in the tree",
                                "(allowed: a common ancestor of 'link' and 'arm')"]),
    "cut joint frame that is a list": (
        before(edit(TWO, ("tip = { body", 'arm_end = { body = "arm", position = [2.0, 0, 0] }\ntip = { body')),
               "[phases]", '[[cut_joints]]\nname = "loop"\npoints = ["tip", "arm_end"]\nframe = ["link"]\n'
                           'components = ["x", "y"]\n\n'),
        "cut_joints[0].frame", ["unknown body ['link']"]),
    # -- drives and phases
    "drive on an unknown coordinate": (
        edit(G, ('coordinate = "luff"\nphase', 'coordinate = "lufff"\nphase')),
        "drives[0].coordinate", ["unknown coordinate 'lufff'", "did you mean 'luff'?",
                                 "(allowed: the machine's coordinates luff)"]),
    "drive coordinate that is a list": (
        edit(G, ('coordinate = "luff"\nphase', 'coordinate = ["luff"]\nphase')),
        "drives[0].coordinate", ["unknown coordinate ['luff']"]),
    "drive with an unknown phase": (
        edit(G, ('phase = "raise"', 'phase = "lift"')),
        "drives[0].phase", ["unknown phase 'lift'", "(allowed: raise)"]),
    "stroke outside its limits": (
        edit(G, ("stroke = [30, 45]", "stroke = [30, 100]")),
        "drives[0].stroke", ["1.74533 rad is outside the limits [0, 1.5] rad"]),
    "stroke unit that does not fit the coordinate": (
        edit(G, ('stroke_unit = "deg"', 'stroke_unit = "mm"')),
        "drives[0].stroke_unit", ["'mm' for a coordinate in rad (allowed: rad, deg)"]),
    "phases overlapping": (
        edit(G, ("raise = [0.0, 2.0]", "raise = [0.0, 2.0]\nhold = [1.5, 3.0]")),
        "phases.hold", ["starts at 1.5 s, before 'raise' ends at 2 s", "must not overlap"]),
    "phase that ends before it starts": (
        edit(G, ("raise = [0.0, 2.0]", "raise = [2.0, 1.0]")),
        "phases.raise", ["ends at 1 s, not after its start 2 s", "(allowed: [start, end], end > start)"]),
    # -- masses, lengths, inertia
    "negative mass": (
        edit(G, ("load_mass = { default = 500.0", "load_mass = { default = -500.0")),
        "loads.lumped.parameters.load_mass.default", ["a mass must be > 0 kg, got -500"]),
    "zero mass": (
        edit(G, (LOAD_INERTIA, LOAD_INERTIA.replace('mass = "load_mass"', "mass = 0"))),
        "loads.lumped.body.inertia.mass", ["the mass of body 'load' is 0 kg at the defaults", "(allowed: > 0)"]),
    "negative section length": (
        edit(G, ("length = 3.0", "length = -3.0")),
        "bodies[0].inertia.length", ["must be > 0, got -3"]),
    "negative rope length at the defaults": (
        edit(G, ('length = "rope_length"', 'length = "rope_length - 1.5"')),
        "loads.lumped.ropes[0].length", ["the unstretched length is -0.5 m at the defaults", "(allowed: > 0)"]),
    "moments violating the triangle inequality": (
        edit(G, (LOAD_INERTIA, LOAD_INERTIA.replace("principal = [0, 0, 0]", "principal = [1, 1, 5]"))),
        "loads.lumped.body.inertia.principal", ["are not a positive semi-definite physical inertia",
                                                "no more than the sum of the other two"]),
    "a negative moment": (
        without(edit(G, (LINK_INERTIA, 'inertia = { mass = 95.5, com = [1.5, 0, 0], principal = [0.9, 72.0, -1.0] }')),
                'link = "section inertia"'),
        "bodies[0].inertia.principal", ["[0.9, 72.0, -1.0]", "(allowed: each >= 0"]),
    "zero moment about the joint axis": (
        without(edit(G, (LINK_INERTIA, 'inertia = { mass = 95.5, com = [0, 0, 0.2], principal = [0.5, 0.5, 0] }')),
                'link = "section inertia"'),
        "bodies[0].inertia.principal", ["body 'link' turns about its z axis but has no moment of inertia about it"]),
    "a Python keyword as a parameter name": (
        edit(G, ('post_height = { default', 'lambda = { default = 1.0, unit = "m" }\npost_height = { default')),
        "parameters.lambda", ["'lambda' is a Python keyword"]),
    # -- units, keys, required parameters
    "parameter without a unit": (
        edit(G, ('post_height = { default = 2.0, unit = "m", ', "post_height = { default = 2.0, ")),
        "parameters.post_height.unit", ["missing: every parameter needs its unit"]),
    "parameter that is a bare number": (
        edit(G, ('post_height = { default = 2.0, unit = "m", description = "height of the luffing hinge above '
                 'the ground" }', "post_height = 2.0")),
        "parameters.post_height", ['expected a table { default = ..., unit = "..." }', "got a number 2.0"]),
    "unknown key in a body": (
        edit(G, ("\ninertia = { section", "\nintertia = { section")),
        "bodies[0].intertia", ["unknown key; did you mean 'inertia'?", "(allowed: name, label, parent, B, joints"]),
    "unknown top-level key": (
        edit(G, ("[parameters]", "[parameter]")),
        "parameter", ["unknown key; did you mean 'parameters'?"]),
    "missing gravity": (
        without(G, 'gravity = { default = 9.81, unit = "m/s^2", description = "gravitational acceleration along -z" }'),
        "parameters", ["missing parameter 'gravity'", "the generated code needs gravity, baumgarte_alpha"]),
    "missing load_mass": (
        edit(G, ('load_mass = { default = 500.0', 'payload = { default = 500.0'),
             (LOAD_INERTIA, LOAD_INERTIA.replace('"load_mass"', '"payload"'))),
        "loads.lumped.parameters", ["missing parameter 'load_mass'"]),
    "section inertia placement for no such body": (
        before(G, "baumgarte_alpha", 'post = "section inertia"\n'),
        "parameters.post", ["'section inertia' names no body with a section inertia (bodies with one: link)"]),
    "unknown section shape": (
        edit(G, ('shape = "rhs"', 'shape = "rhx"')),
        "sections.link.shape", ["unknown shape 'rhx'", "did you mean 'rhs'?", "(allowed: rhs, chs, cs)"]),
    "section wall too thick": (
        edit(G, ("t = 0.006", "t = 0.08")),
        "sections.link.t", ["too thick", "(allowed: t < min(b, h)/2)"]),
    "constant transform that is no elementary operation": (
        edit(G, ('B = [["Tr", 0, 0, "post_height"], ["Rx", 90]]', 'B = [["Tz", "post_height"], ["Rx", 90]]')),
        "bodies[0].B[0]", ['expected ["Tr", x, y, z] (m) or ["Rx"|"Ry"|"Rz", degrees]']),
    # -- supports
    "support stiffness that is no parameter": (
        before(G, "[loads.lumped]\n", '[[supports]]\nname = "foot"\nbody = "link"\nposition = [0, 0, 0]\n'
                                      'stiffness = ["k", "k", "k"]\ndamping = ["gravity", "gravity", "gravity"]\n\n'),
        "supports[0].stiffness[0]", ["undefined parameter 'k'", "(allowed: a parameter name, N/m or N*s/m)"]),
    "support damping that is a list": (
        before(G, "[loads.lumped]\n", '[[supports]]\nname = "foot"\nbody = "link"\nposition = [0, 0, 0]\n'
                                      'stiffness = ["gravity", "gravity", "gravity"]\n'
                                      'damping = [["gravity"], "gravity", "gravity"]\n\n'),
        "supports[0].damping[0]", ["undefined parameter ['gravity']"]),
    # -- parents, products of inertia, a machine that nothing constrains
    # the allowed parents are the bodies listed before this one (a parent must come first)
    "unknown parent of the first body names no later body": (
        edit(TWO, ('parent = "world"', 'parent = "post"')),
        "bodies[0].parent", ["unknown parent 'post' (allowed: world)"]),
    "unknown parent of the second body names the first": (
        edit(TWO, ('parent = "link"', 'parent = "lnk"')),
        "bodies[1].parent", ["unknown parent 'lnk'; did you mean 'link'? (allowed: world, link)"]),
    # -- products of inertia
    "impossible product of inertia": (  # eigenvalues of [[10, 40], [40, 20]] go negative
        edit(TWO, ("principal = [0.1, 4.0, 4.0] }", "principal = [10, 20, 25], products = [40.0, 0, 0] }")),
        "bodies[1].inertia.products", ["not a physical inertia", "principal moments are >= 0"]),
    "products breaking the triangle inequality": (  # positive definite, but 1.991 > 0.909 + 1
        edit(TWO, ("principal = [0.1, 4.0, 4.0] }", "principal = [1.0, 1.0, 1.9], products = [0, 0.3, 0] }")),
        "bodies[1].inertia.products", ["principal moments [0.909167, 1.0, 1.99083]", "no more than the sum"]),
    "products with an undefined parameter": (
        edit(TWO, ("principal = [0.1, 4.0, 4.0] }", 'principal = [0.1, 4.0, 4.0], products = ["arm_Ixy", 0, 0] }')),
        "bodies[1].inertia.products[0]", ["undefined parameter 'arm_Ixy'"]),
    "products not three": (
        edit(TWO, ("principal = [0.1, 4.0, 4.0] }", "principal = [0.1, 4.0, 4.0], products = [0, 0] }")),
        "bodies[1].inertia.products", ["expected 3 entries, got 2"]),
    # a machine with nothing to hold it: derive once failed here with a SymPy TypeError
    "no drive and no cut joint": (
        G[:G.index("[[drives]]")] + G[G.index("[loads.lumped]"):],
        "drives", ["no drive and no cut joint", "allowed: at least one [[drives]] entry"]),
    # -- the file
    "unsupported format": (
        edit(G, ("format = 1", "format = 2")),
        "format", ["unsupported format 2 (allowed: 1)"]),
    "bad model name": (
        edit(G, ('name = "one-link"', 'name = "one link"')),
        "name", ["'one link' is not a usable model name"]),
}


def _check_one_line(err: str, path: Path, field: str | None, fragments) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, f"stderr is not one line:\n{err}"
    line = lines[0]
    assert line.startswith("cranegen: error: "), line
    assert str(path) in line, f"the file {path} is not named: {line}"
    if field is not None:
        assert f": {field}: " in line, f"the field {field!r} is not named: {line}"
    for fragment in fragments:
        assert fragment in line, f"{fragment!r} not in the message: {line}"
    assert "Traceback" not in err and "internal error" not in err, err
    return line


@pytest.mark.parametrize("text, field, fragments", list(CASES.values()), ids=list(CASES))
def test_bad_model_file(tmp_path, capsys, text, field, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, err = describe(capsys, path)
    assert code == 2, f"exit code {code}, expected 2; stderr:\n{err}"
    _check_one_line(err, path, field, fragments)


def test_not_toml(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(edit(G, ("stroke = [30, 45]", "stroke = [30, 45")))
    code, err = describe(capsys, path)
    assert code == 2, err
    line = _check_one_line(err, path, None, ["is not valid TOML", "(at line"])
    assert line.startswith(f"cranegen: error: model file '{path}' is not valid TOML"), line


def test_file_missing(tmp_path, capsys):
    path = tmp_path / "missing.toml"
    code, err = describe(capsys, path)
    assert code == 2, err
    _check_one_line(err, path, None, [f"model file '{path}' does not exist"])


def test_not_utf8(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_bytes(G.encode() + b"\n# \xff\xfe\n")
    code, err = describe(capsys, path)
    assert code == 2, err
    _check_one_line(err, path, None, ["is not a UTF-8 text file"])


# --- extends ----------------------------------------------------------------------------------

def test_extends_a_missing_file(tmp_path, capsys):
    path = tmp_path / "heavy.toml"
    path.write_text(EXTENSION)  # no base.toml next to it
    code, err = describe(capsys, path, "heavy")
    assert code == 2, err
    _check_one_line(err, path, "extends", ["no model file 'base.toml'", "(allowed: a built-in model paper-crane"])


def test_extends_a_folder(tmp_path, capsys):
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "base.toml").write_text(G)
    path = tmp_path / "heavy.toml"
    path.write_text(edit(EXTENSION, ('extends = "base.toml"', 'extends = "models/base.toml"')))
    code, err = describe(capsys, path, "heavy")
    assert code == 2, err
    _check_one_line(err, path, "extends", ["no model file 'models/base.toml'", "in the same folder"])


def test_extends_a_bad_base_names_the_base(tmp_path, capsys):
    base = tmp_path / "base.toml"
    base.write_text(edit(G, ('parent = "world"', 'parent = "post"')))
    path = tmp_path / "heavy.toml"
    path.write_text(EXTENSION)
    code, err = describe(capsys, path, "heavy")
    assert code == 2, err
    _check_one_line(err, base, "bodies[0].parent", ["unknown parent 'post'"])


def test_extends_two_levels(tmp_path, capsys):
    (tmp_path / "base.toml").write_text(edit(EXTENSION, ('extends = "base.toml"', 'extends = "paper-crane"')))
    path = tmp_path / "heavy.toml"
    path.write_text(EXTENSION.replace("heavy", "light"))
    code, err = describe(capsys, path, "light")
    assert code == 2, err
    _check_one_line(err, path, "extends", ["'base.toml' extends another file itself (allowed: one level)"])


def test_extends_with_a_load_the_base_has(tmp_path, capsys):
    (tmp_path / "base.toml").write_text(G)
    path = tmp_path / "heavy.toml"
    path.write_text(EXTENSION.replace("loads.heavy", "loads.lumped"))
    code, err = describe(capsys, path, "lumped")
    assert code == 2, err
    _check_one_line(err, path, "loads.lumped", ["'base.toml' already has a load 'lumped' (allowed: new names)"])


def test_extends_with_machine_tables(tmp_path, capsys):
    (tmp_path / "base.toml").write_text(G)
    path = tmp_path / "heavy.toml"
    path.write_text(before(EXTENSION, "[loads.heavy]\n", "[phases]\nraise = [0.0, 3.0]\n\n"))
    code, err = describe(capsys, path, "heavy")
    assert code == 2, err
    _check_one_line(err, path, "phases", ["unknown key", "(allowed: format, name, extends, loads, title, variants)"])


# --- build leaves nothing behind --------------------------------------------------------------

@pytest.mark.parametrize("case", ["unknown parent", "undefined parameter in a rope length", "missing load_mass"])
def test_failed_build_writes_nothing(tmp_path, capsys, case):
    text, field, fragments = CASES[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "pkg"
    code, err = run(capsys, ["build", "--model", path, "-o", out])
    assert code == 2, err
    _check_one_line(err, path, field, fragments)
    assert not out.exists(), f"a failed build left {sorted(p.name for p in out.iterdir())}"


def test_failed_build_of_a_file_that_is_not_toml_writes_nothing(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("format = 1\nname = \n")
    out = tmp_path / "pkg"
    code, err = run(capsys, ["build", "--model", path, "-o", out])
    assert code == 2, err
    _check_one_line(err, path, None, ["is not valid TOML"])
    assert not out.exists()
