"""Bad loads in model files: one line naming the file, the field and what is allowed; exit code 2.

The loads' part of :mod:`test_model_file_errors` (which holds the good
machine and the helpers; the machine's sections and the file as a whole are
checked there): the loads table, ropes, winch drums, hook blocks (more
bodies in a load, ropes between any two bodies).  Each case is a small edit
of the one-link machine of ``docs/model-format.md`` or of the tower crane of
``examples/models/tower-crane.toml``, read through the real command line,
``cranegen describe VARIANT --model FILE``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from test_model_file_errors import _check_one_line, describe, edit, good_model

G = good_model()
# the tower crane: a slewing jib, a trolley and a hoist rope on a winch drum
TOWER_FILE = (Path(__file__).resolve().parents[2] / "examples" / "models" / "tower-crane.toml").read_text()
TOWER = TOWER_FILE[:TOWER_FILE.index("\n# The hook block (150 kg)")]  # the machine and its lumped load
# ... and the hook variant: a hook block on the hoist rope, a point load on a sling from it
TOWER_HOOK = TOWER_FILE[:TOWER_FILE.index("\n# The hook block and a 2 t box")]
WINCH = 'winch = { coordinate = "winch", radius = "drum_radius" }'

CASES = {
    # -- the loads table, ropes, neutral coordinates, variants
    "no loads": (
        G[:G.index("[loads.lumped]")],
        "loads", ["missing (required)"]),
    "empty loads table": (
        G[:G.index("[loads.lumped]")] + "[loads]\n",
        "loads", ["no load variants (allowed: one or more [loads.<name>] tables)"]),
    "rope EA that is a number": (
        edit(G, ('EA = "rope_EA"', "EA = 1.0e7")),
        "loads.lumped.ropes[0].EA", ["(allowed: the name of a parameter, N)"]),
    "rope between two machine points": (
        edit(G, ('to = "load_attachment"', 'to = "tip"')),
        "loads.lumped.ropes[0]", ["both ends are on body 'link': a rope runs between two bodies"]),
    "neutral coordinate that is not the load's": (
        edit(G, ("step = 1e-3", 'step = 1e-3\nneutral = ["luff"]')),
        "loads.lumped.neutral[0]", ["'luff' is not a coordinate of the load (allowed: load_x, load_y, load_z)"]),
    "variants naming no load": (
        edit(G, ('title = "', 'variants = ["lumpd"]\ntitle = "')),
        "variants", ["no load 'lumpd'; did you mean 'lumped'?"]),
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
}


@pytest.mark.parametrize("text, field, fragments", list(CASES.values()), ids=list(CASES))
def test_bad_model_file(tmp_path, capsys, text, field, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, err = describe(capsys, path)
    assert code == 2, f"exit code {code}, expected 2; stderr:\n{err}"
    _check_one_line(err, path, field, fragments)
