"""The calibrated paper crane: the nominal model file with the calibration's cycle written into it.

``paper-crane.toml`` holds the paper's machine with the spec's nominal
cycle (cycloidal law, first-guess windows, the paper's strokes).
``paper-crane-calibrated.toml`` — the default machine — is made from it by
:func:`calibrated_model_text`, never by hand: the same file with

* a law and a ramp of its own for every drive (``<drive>_law`` = ramped,
  ``<drive>_ramp``), and the rests inside each phase (``rest``);
* the calibrated phase windows and strokes;
* the hang depth as a parameter ``hang_depth``: the lumped and sphere ropes
  take their lengths from it, the box's slings their default (the reach to a
  top corner), and the column's mount rises with it, so that the load starts
  where the paper puts it (0.75 m above the ground).

Each edit finds its anchor in the nominal text exactly once, or fails
naming it, so a changed nominal file cannot silently give a wrong model.
"""

from __future__ import annotations

import math
import re

from ..errors import UserError

NAME = "paper-crane-calibrated"

#: how the rigid loads hang against the lumped mass (parameter ``hang_offset`` h of the sphere and the box; 0: the
#: centres equally deep, the structure the paper's Discussion favours among the defensible ones):
#: the load's centre ``hang_depth + h·r`` below the hook, r its half height (docs/model-form.md)
HANG_OFFSET = 0.0


def _fmt(x: float) -> str:
    return repr(round(float(x), 9))


def _once(text: str, old: str, new: str, what: str) -> str:
    n = text.count(old)
    if n != 1:
        raise UserError(f"calibrated model: the nominal model file has {n} places for {what} ({old!r}); expected 1")
    return text.replace(old, new)


def calibrated_model_text(nominal: str, scenario: dict, drive_names: dict) -> str:
    """The calibrated model file's text from the nominal one and the calibration's scenario changes.

    Parameters
    ----------
    nominal : text of ``paper-crane.toml``
    scenario : the calibration's ``scenario`` record: ``cycle`` (phase windows, s), ``motion`` (per stroke key:
        rest_before, rest_after, law, ramp), ``strokes`` (per stroke key, display units) and, if calibrated,
        ``parameters.hang_depth`` (m)
    drive_names : stroke key -> drive name (``d2_cylinder1_m`` -> ``d2``)
    """
    text = _once(nominal, 'name = "paper-crane"\n', f'name = "{NAME}"\n', "the model name")
    text = re.sub(r'^title = "([^"]*)"$', r'title = "\1, calibrated cycle (docs/calibration.md)"', text, count=1,
                  flags=re.M)
    header = ("# Written by `cranegen calibrate --write-model` from paper-crane.toml and the calibration\n"
              "# (cranegen/study/calibration/calibration.json); do not edit: rerun the calibration.\n")
    text = header + text
    lines = []
    # in the order of the drives' names, whatever order the record lists them in: the parameter vector's order
    for key, mo in sorted(scenario["motion"].items(), key=lambda item: drive_names[item[0]]):
        d = drive_names[key]
        lines.append(f'{d}_law = {{ default = 3.0, unit = "-", description = "profile law of drive {d}: '
                     f'3 ramped (calibrated)" }}\n')
        lines.append(f'{d}_ramp = {{ default = {_fmt(mo["ramp"])}, unit = "-", description = "fraction of the '
                     f'move of drive {d} spent accelerating, and again decelerating (calibrated)" }}\n')
    hang = scenario.get("parameters", {}).get("hang_depth")
    if hang is not None:
        lines.append(f'hang_depth = {{ default = {_fmt(hang)}, unit = "m", description = "depth of the load centre '
                     f'below the hook; the column mount follows it (calibrated)" }}\n')
    anchor = re.search(r"^drive_law = .*\n", text, flags=re.M)
    if anchor is None:
        raise UserError("calibrated model: the nominal model file has no drive_law parameter line")
    text = text[: anchor.end()] + "".join(lines) + text[anchor.end():]
    for phase, (a, b) in scenario["cycle"].items():
        text, n = re.subn(rf"^{phase} = \[[^\]]*\]$", f"{phase} = [{_fmt(a)}, {_fmt(b)}]", text, count=1, flags=re.M)
        if n != 1:
            raise UserError(f"calibrated model: no [phases] line for {phase!r} in the nominal model file")
    for key, (s0, s1) in scenario["strokes"].items():
        mo = scenario["motion"][key]
        pattern = rf'(key = "{key}"\nstroke = )\[[^\]]*\]\n'
        new = rf"\g<1>[{_fmt(s0)}, {_fmt(s1)}]\nrest = [{_fmt(mo['rest_before'])}, {_fmt(mo['rest_after'])}]\n"
        text, n = re.subn(pattern, new, text, count=1)
        if n != 1:
            raise UserError(f"calibrated model: no drive with key {key!r} followed by its stroke in the nominal file")
    if hang is not None:
        # 23/200 = 0.115 m, the spec's hang depth less its mount height (a fraction: no float literal, so the
        # description evaluates it without SymPy)
        text = _once(text, 'B = [["Tr", 0, 0, 1.50]]', 'B = [["Tr", 0, 0, "hang_depth - 23/200"]]',
                     "the column's mount")
        text = _hang_from_parameter(text, hang)
    return text


def sling_reach(depth: float, a: float, b: float, c: float, offset: float = 0.0) -> float:
    """Length (m) of a sling from the hook to a top corner of an a × b × c box whose centre hangs
    ``depth + offset·c/2`` below the hook: ``√((D + (h − 1)·c/2)² + (a/2)² + (b/2)²)`` (the study's
    :func:`cranegen.study.cycle.hang_depth.sling_reach`, which the layers keep from importing this)."""
    return math.sqrt((depth + (offset - 1.0) * c / 2) ** 2 + (a / 2) ** 2 + (b / 2) ** 2)


def _hang_from_parameter(text: str, hang: float) -> str:
    """The lumped and sphere ropes with lengths from ``hang_depth``; the box's slings keep their parameter,
    whose default becomes the reach at the calibrated depth (a square root the description would need SymPy
    for; the calibration sets it with the depth)."""
    for line in ('rope_length = { default = 1.615, unit = "m", description = "unstretched length of the main rope" }\n',
                 'rope_length = { default = "1.615 - 0.40", unit = "m", description = "unstretched length of the main rope" }\n'):
        text = _once(text, line, "", "a rope length parameter")
    offset = (f'hang_offset = {{ default = {_fmt(HANG_OFFSET)}, unit = "-", description = "the load centre hangs '
              f'hang_depth + hang_offset x its half height below the hook (0 centres level with the lumped mass, '
              f'1 its top, -1 its bottom)" }}\n')
    text = _once(text, 'sphere_radius = { default = 0.40, unit = "m", description = "radius of the solid sphere" }\n',
                 'sphere_radius = { default = 0.40, unit = "m", description = "radius of the solid sphere" }\n' + offset,
                 "the sphere's radius")
    text = _once(text, 'sling_length = { default = 1.4997, unit = "m", description = "unstretched length of each sling" }',
                 f'sling_length = {{ default = {_fmt(sling_reach(hang, 1.2, 0.8, 0.6, HANG_OFFSET))}, unit = "m", '
                 f'description = "unstretched length of each sling: the reach to a top corner at hang_depth and '
                 f'hang_offset" }}\n' + offset.rstrip("\n"),
                 "the box's sling length")
    lengths = {"lumped": '"hang_depth"', "sphere": '"hang_depth + (hang_offset - 1)*sphere_radius"'}
    done = []

    def one(m):
        done.append(m.group(2))
        return m.group(1) + lengths[m.group(2)]

    text = re.sub(r'(\[\[loads\.(lumped|sphere)\.ropes\]\][^\[]*?\nlength = )"rope_length"', one, text)
    if sorted(done) != ["lumped", "sphere"]:
        raise UserError(f"calibrated model: expected one lumped and one sphere rope of length rope_length, "
                        f"found {', '.join(done) or 'none'}")
    return text
