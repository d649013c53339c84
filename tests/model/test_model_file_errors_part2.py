"""More bad model files (issue 20): one line naming the file, the field and what is allowed; exit code 2.

The cases are small edits of the one-link machine of ``docs/model-format.md``
(:mod:`test_model_file_errors` holds it and the helpers), read through the
real command line, ``cranegen describe VARIANT --model FILE``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from test_model_file_errors import ARM, _check_one_line, before, describe, edit, good_model

G = good_model()
TWO = before(G, "[points]\n", ARM)  # link, then arm on the link's tip
# the tower crane: a slewing jib, a trolley and a hoist rope on a winch drum
TOWER_FILE = (Path(__file__).resolve().parents[2] / "examples" / "models" / "tower-crane.toml").read_text()
TOWER = TOWER_FILE[:TOWER_FILE.index("\n# The hook block (150 kg)")]  # the machine and its lumped load
# ... and the hook variant: a hook block on the hoist rope, a point load on a sling from it
TOWER_HOOK = TOWER_FILE[:TOWER_FILE.index("\n# The hook block and a 2 t box")]
WINCH = 'winch = { coordinate = "winch", radius = "drum_radius" }'

CASES = {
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
    # -- hoisting: a rope on a winch
    "winch without a drive": (  # the d2 table taken out: the drum would spin free
        edit(TOWER, ('[[drives]]\nname = "d2"\ncoordinate = "winch"\nphase = "hoisting"\n'
                     'label = "winch drum angle"\nkey = "d2_winch_rad"\nstroke = [0.0, 16.6667]\n', '')),
        "loads.lumped.ropes[0].winch.coordinate", ["the winch coordinate 'winch' has no drive",
                                                   "nothing would hold the drum"]),
    "negative drum radius": (
        edit(TOWER, ('drum_radius = { default = 0.30,', 'drum_radius = { default = -0.30,')),
        "loads.lumped.ropes[0].winch.radius", ["the drum radius is -0.3 m at the defaults (allowed: > 0)"]),
    "winch on a sliding coordinate": (
        edit(TOWER, (WINCH, 'winch = { coordinate = "trolley_x", radius = "drum_radius" }')),
        "loads.lumped.ropes[0].winch.coordinate", ["'trolley_x' is a Tx joint: a drum turns",
                                                   "allowed: slew, winch"]),
    "winch on an unknown coordinate": (
        edit(TOWER, (WINCH, 'winch = { coordinate = "wench", radius = "drum_radius" }')),
        "loads.lumped.ropes[0].winch.coordinate", ["unknown coordinate 'wench'; did you mean 'winch'?"]),
    "winch reeling the whole rope in": (
        edit(TOWER, ("stroke = [0.0, 16.6667]", "stroke = [0.0, 60.0]")),
        "loads.lumped.ropes[0].winch.coordinate", ["at the end of drive d2 (winch = 60 rad)",
                                                   "would be -3 m", "allowed: > 0 over the stroke"]),
    "winch with an unknown key": (
        edit(TOWER, (WINCH, 'winch = { coordinate = "winch", radius = "drum_radius", inertia = 40 }')),
        "loads.lumped.ropes[0].winch.inertia", ["unknown key", "(allowed: coordinate, radius)"]),
    "winch radius naming no parameter": (
        edit(TOWER, (WINCH, 'winch = { coordinate = "winch", radius = "drum_radus" }')),
        "loads.lumped.ropes[0].winch.radius", ["undefined parameter 'drum_radus'", "did you mean 'drum_radius'?"]),
    # -- hook blocks: more bodies in a load, ropes between any two bodies (the tower crane's hook variant)
    "rope to itself": (
        edit(TOWER_HOOK, ('from = "hook_eye"\nto = "load_eye"', 'from = "load_eye"\nto = "load_eye"')),
        "loads.hook.ropes[1]", ["both ends are on body 'load': a rope runs between two bodies"]),
    "hook body without a rope": (  # the sling hangs the load from the trolley, nothing holds the hook
        edit(TOWER_HOOK, ('name = "hoist"\nfrom = "sheave"\nto = "hook_eye"', 'name = "hoist"\nfrom = "sheave"\nto = "load_eye"'),
             ('name = "sling"\nfrom = "hook_eye"', 'name = "sling"\nfrom = "sheave"')),
        "loads.hook.ropes", ["load body 'hook' hangs from nothing: no rope reaches it"]),
    "hook and load hung only from each other": (
        edit(TOWER_HOOK, ('name = "hoist"\nfrom = "sheave"\nto = "hook_eye"', 'name = "hoist"\nfrom = "load_eye"\nto = "hook_eye"')),
        "loads.hook.ropes", ["load body 'load' hangs from nothing: its ropes reach only hook, not the machine"]),
    "hook body with a parent": (
        edit(TOWER_HOOK, ('name = "hook"\nlabel = "hook block"\n', 'name = "hook"\nlabel = "hook block"\nparent = "trolley"\n')),
        "loads.hook.bodies[0].parent", ["unknown key", "(allowed: name, joints, inertia, label)"]),
    "hook body with the load's name": (
        edit(TOWER_HOOK, ('[[loads.hook.bodies]]\nname = "hook"', '[[loads.hook.bodies]]\nname = "load"')),
        "loads.hook.bodies[0].name", ["duplicate body name 'load'"]),
    "point on an unknown load body": (
        edit(TOWER_HOOK, ('hook_eye = { body = "hook", position = [0, 0, 0] }\nload_eye',
                          'hook_eye = { body = "hok", position = [0, 0, 0] }\nload_eye')),
        "loads.hook.points.hook_eye.body", ["unknown body 'hok'; did you mean 'hook'? (allowed: load, hook)"]),
    # a machine with nothing to hold it: derive once failed here with a SymPy TypeError
    "no drive and no cut joint": (
        G[:G.index("[[drives]]")] + G[G.index("[loads.lumped]"):],
        "drives", ["no drive and no cut joint", "allowed: at least one [[drives]] entry"]),
}


@pytest.mark.parametrize("text, field, fragments", list(CASES.values()), ids=list(CASES))
def test_bad_model_file(tmp_path, capsys, text, field, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, err = describe(capsys, path)
    assert code == 2, f"exit code {code}, expected 2; stderr:\n{err}"
    _check_one_line(err, path, field, fragments)
