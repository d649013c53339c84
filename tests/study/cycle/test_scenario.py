"""Scenario data: the default as TOML, merging of partial files, and every way validation refuses.

:mod:`cranegen.study.cycle.scenario`; the command-line side of the same errors
is in ``test_cli_errors.py``.
"""

from __future__ import annotations

import math
import textwrap
import tomllib

import pytest

from cranegen import cli
from cranegen.errors import UserError
from cranegen.study.cycle.machine import builtin_machine
from cranegen.study.cycle.scenario import default_scenario, load_scenario, to_toml, validate


def _shortest_phase() -> str:
    """``name (length s)`` of the default cycle's shortest phase, as the step check names it."""
    name, start, end = min(default_scenario(builtin_machine()).windows, key=lambda w: w[2] - w[1])
    return f"{name} ({end - start:g} s)"


def write(tmp_path, text: str, name: str = "case.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


# --- the default, as TOML -----------------------------------------------------------

def test_print_default_parses_and_validates_back_to_the_default(capsys):
    assert cli.main(["scenario", "--print-default"]) == 0
    text = capsys.readouterr().out
    data = tomllib.loads(text)
    again = validate(data, "printed default", builtin_machine())
    assert again.data == default_scenario(builtin_machine()).data
    assert again.to_toml() == text, "printing is a fixed point"


def test_printed_default_loads_as_a_file(capsys, tmp_path):
    cli.main(["scenario", "--print-default"])
    path = tmp_path / "default.toml"
    path.write_text(capsys.readouterr().out)
    sc = load_scenario(path, builtin_machine())
    assert sc.data == default_scenario(builtin_machine()).data and sc.source == str(path)
    assert cli.main(["scenario", "--check", str(path)]) == 0
    assert "valid" in capsys.readouterr().out


def test_default_is_the_spec_cycle():
    sc = default_scenario(builtin_machine())
    assert [n for n, _, _ in sc.windows] == ["lifting", "telescoping", "lowering", "rotation", "swinging"]
    assert all(b0 <= a1 for (_, _, b0), (_, a1, _) in zip(sc.windows, sc.windows[1:]))
    assert sc.mass == 1000.0 and sc.record_interval == 1e-3
    assert (sc.step("lumped"), sc.step("sphere"), sc.step("box")) == (1e-3, 1e-4, 1e-4)


def test_scenario_with_parameters_round_trips_through_toml():
    sc = validate({"parameters": {"outrigger_kz": 2e6}, "load": {"mass_kg": 1500}}, "x", builtin_machine())
    assert validate(tomllib.loads(to_toml(sc.data, builtin_machine())), "y", builtin_machine()).data == sc.data


# --- merging: a file names only what it changes ------------------------------------------

SECTION_OVERRIDES = {
    "load": ("[load]\nmass_kg = 2000.0\n", lambda d: d["load"]["mass_kg"] == 2000.0),
    "cycle": ('[cycle]\nlaw = "harmonic"\nswinging = [16.8, 20.0]\n',
              lambda d: d["cycle"]["law"] == "harmonic" and d["cycle"]["swinging"] == [16.8, 20.0]),
    "strokes": ("[strokes]\nd1_column_deg = [90.0, 45.0]\n", lambda d: d["strokes"]["d1_column_deg"] == [90.0, 45.0]),
    "integration": ("[integration]\nstep_box_s = 5e-5\n", lambda d: d["integration"]["step_box_s"] == 5e-5),
    "parameters": ("[parameters]\noutrigger_kz = 2.0e6\n", lambda d: d["parameters"] == {"outrigger_kz": 2e6}),
}


@pytest.mark.parametrize("section", SECTION_OVERRIDES)
def test_override_of_one_section_keeps_every_other_default(tmp_path, section):
    text, changed = SECTION_OVERRIDES[section]
    data = load_scenario(write(tmp_path, text), builtin_machine()).data
    assert changed(data)
    default = default_scenario(builtin_machine()).data
    for name, table in default.items():
        for key, value in table.items():
            if not (name == section and f"\n{key} =" in "\n" + text):
                assert data[name][key] == value, f"{name}.{key} changed by an override of [{section}]"


def test_every_section_at_once(tmp_path):
    text = "".join(t for t, _ in SECTION_OVERRIDES.values())
    data = load_scenario(write(tmp_path, text), builtin_machine()).data
    assert all(check(data) for _, check in SECTION_OVERRIDES.values())


def test_command_line_changes_merge_on_top_of_a_file(tmp_path):
    sc = load_scenario(write(tmp_path, "[load]\nmass_kg = 2000.0\n[parameters]\noutrigger_kz = 2.0e6\n"), builtin_machine())
    merged = sc.with_changes({"parameters": {"wheel_kz": 5e5}}, "--set")
    assert merged.data["parameters"] == {"outrigger_kz": 2e6, "wheel_kz": 5e5}, "parameters add up"
    assert merged.mass == 2000.0 and merged.source.endswith("+ --set")
    assert sc.data["parameters"] == {"outrigger_kz": 2e6}, "with_changes does not touch the original"
    lift = merged.data["cycle"]["lifting"]
    shorter = [0.0, lift[1] - 0.1]
    again = merged.with_changes({"cycle": {"lifting": shorter}}, "calibration")
    assert again.data["cycle"]["lifting"] == shorter
    assert again.data["cycle"]["telescoping"] == merged.data["cycle"]["telescoping"], "other phases untouched"


def test_integers_are_accepted_where_numbers_are_expected(tmp_path):
    data = load_scenario(write(tmp_path, "[load]\nmass_kg = 2000\n[cycle]\nlifting = [0, 1]\n"), builtin_machine()).data
    assert data["load"]["mass_kg"] == 2000.0 and data["cycle"]["lifting"] == [0.0, 1.0]
    assert all(isinstance(v, float) for v in data["cycle"]["lifting"])


def test_parameter_overrides_carry_strokes_and_windows_in_si():
    sc = validate({"strokes": {"d1_column_deg": [90.0, 45.0]}, "cycle": {"law": "polynomial5"}}, "x", builtin_machine())
    p = sc.parameter_overrides()
    assert p["d1_start"] == pytest.approx(math.pi / 2) and p["d1_end"] == pytest.approx(math.pi / 4)
    for drive, key, phase in (("d2", "d2_cylinder1_m", "lifting"), ("d1", "d1_column_deg", "rotation")):
        a, b = sc.data["cycle"][phase]
        mo = sc.data["motion"][key]
        # the drive moves inside its phase, after its rest before and until its rest after
        assert [p[f"{drive}_t_start"], p[f"{drive}_t_end"]] == [a + mo["rest_before"], b - mo["rest_after"]]
        assert p[f"{drive}_law"] == float(sc.machine.drive_laws.index(mo["law"])) and p[f"{drive}_ramp"] == mo["ramp"]
    assert p["drive_law"] == 2.0 and p["load_mass"] == 1000.0


def test_motion_moves_a_drive_inside_its_phase_with_its_own_law():
    sc = validate({"motion": {"d4_telescope_m": {"rest_before": 0.25, "ramp": 0.3}}}, "x", builtin_machine())
    a, b = sc.data["cycle"]["telescoping"]
    p = sc.parameter_overrides()
    assert p["d4_t_start"] == a + 0.25 and p["d4_ramp"] == 0.3
    # the other fields of the entry keep their defaults
    default = default_scenario(builtin_machine()).data["motion"]["d4_telescope_m"]
    assert sc.data["motion"]["d4_telescope_m"]["rest_after"] == default["rest_after"]
    assert p["d4_t_end"] == b - default["rest_after"]


# --- every error path of validate names its location -------------------------------------

# (file text, fragments of the message besides the file name)
ERRORS = {
    "unknown section": ("[loads]\nmass_kg = 1.0\n", ["unknown section [loads]", "did you mean 'load'"]),
    "top-level key of a section": ("mass_kg = 1.0\n", ["'mass_kg' must be inside its section", "[load]"]),
    "top-level unknown key": ("colour = 1\n", ["unknown section [colour]", "allowed: [load], [cycle]"]),
    "section not a table": ("load = 1.0\n", ["[load] must be a table"]),
    "unknown key": ("[cycle]\nswing = [16.8, 24.8]\n", ["unknown key cycle.swing", "did you mean 'swinging'"]),
    "mass a string": ('[load]\nmass_kg = "1 t"\n', ["load.mass_kg (kg)", "expected a number, got str"]),
    "mass a boolean": ("[load]\nmass_kg = true\n", ["load.mass_kg (kg)", "got bool"]),
    "mass zero": ("[load]\nmass_kg = 0\n", ["load.mass_kg (kg)", "must be > 0"]),
    "mass negative": ("[load]\nmass_kg = -3.0\n", ["load.mass_kg (kg)", "must be > 0, got -3"]),
    "mass infinite": ("[load]\nmass_kg = inf\n", ["load.mass_kg (kg)", "inf is not a finite number"]),
    "mass beyond the crane": ("[load]\nmass_kg = 1e6\n", ["load.mass_kg = 1e+06 kg", "allowed: (0, 100000] kg"]),
    "law unknown": ('[cycle]\nlaw = "sine"\n', ["cycle.law = 'sine'", "allowed: cycloidal, harmonic, polynomial5"]),
    "law not a string": ("[cycle]\nlaw = 2\n", ["cycle.law = 2 is not a profile law"]),
    "window not a pair": ("[cycle]\nlifting = [0.0, 1.0, 2.1]\n", ["cycle.lifting (s)", "expected a pair"]),
    "window of strings": ('[cycle]\nlifting = ["0", "2.1"]\n', ["cycle.lifting (s)[0]", "expected a number"]),
    "window NaN": ("[cycle]\nrotation = [8.5, nan]\n", ["cycle.rotation (s)[1]", "not a finite number"]),
    "window before t = 0": ("[cycle]\nlifting = [-1.0, 2.1]\n", ["cycle.lifting starts at -1 s", "t >= 0"]),
    "window empty": ("[cycle]\nswinging = [16.8, 16.8]\n", ["cycle.swinging", "end must be after the start"]),
    "windows overlap": ("[cycle]\nrotation = [7.0, 12.0]\n", ["cycle.rotation = [7, 12] s overlaps cycle.lowering"]),
    "windows out of order": ("[cycle]\nlifting = [5.0, 6.0]\ntelescoping = [2.1, 4.6]\n",
                             ["cycle.telescoping = [2.1, 4.6] s starts before cycle.lifting = [5, 6] s"]),
    "stroke not a pair": ("[strokes]\nd3_cylinder2_m = 0.42\n", ["strokes.d3_cylinder2_m (m)", "expected a pair"]),
    "stroke a string": ('[strokes]\nd1_column_deg = [90, "0"]\n', ["strokes.d1_column_deg (deg)[1]"]),
    "stroke beyond cylinder 1": ("[strokes]\nd2_cylinder1_m = [0.38, 1.2]\n",
                                 ["strokes.d2_cylinder1_m end 1.2 m", "z6", "allowed: [0, 1] m"]),
    "stroke beyond cylinder 2": ("[strokes]\nd3_cylinder2_m = [1.6, 0.42]\n",
                                 ["strokes.d3_cylinder2_m start 1.6 m", "z8", "allowed: [0, 1.5] m"]),
    "stroke beyond the telescope": ("[strokes]\nd4_telescope_m = [1.42, 2.5]\n",
                                    ["strokes.d4_telescope_m end 2.5 m", "allowed: [0, 2.25] m"]),
    "recording interval zero": ("[integration]\nrecord_interval_s = 0.0\n",
                                ["integration.record_interval_s (s)", "must be > 0"]),
    "step negative": ("[integration]\nstep_box_s = -1e-4\n", ["integration.step_box_s (s)", "must be > 0"]),
    "step longer than a phase": ("[cycle]\nlifting = [0.0, 2.1]\ntelescoping = [2.1, 2.1005]\n"
                                 "[motion]\nd4_telescope_m = { rest_before = 0.0, rest_after = 0.0 }\n"
                                 "[integration]\nrecord_interval_s = 1e-3\nstep_lumped_s = 1e-3\n",
                                 ["integration.step_lumped_s = 0.001 s is longer than the shortest phase, "
                                  "telescoping"]),
    "step not dividing": ("[integration]\nstep_lumped_s = 4e-4\n",
                          ["integration.step_lumped_s = 0.0004 s must divide the recording interval 0.001 s"]),
    "step longer than the interval": ("[integration]\nrecord_interval_s = 5e-4\n",
                                      ["integration.step_lumped_s = 0.001 s must divide the recording interval "
                                       "0.0005 s"]),
    "residual limit negative": ("[integration]\nmax_constraint_residual = -1e-6\n",
                                ["integration.max_constraint_residual", "must be > 0"]),
    "parameter unknown": ("[parameters]\nrope_ea = 1e7\n", ["unknown parameter 'rope_ea'", "did you mean 'rope_EA'"]),
    "parameter managed": ("[parameters]\nd2_end = 0.5\n", ["parameter 'd2_end' is set by the scenario's own sections"]),
    "parameter a string": ('[parameters]\nrope_EA = "stiff"\n', ["parameters.rope_EA (N)", "expected a number"]),
    "parameter NaN": ("[parameters]\nrope_damping = nan\n", ["parameters.rope_damping (N*s/m)", "not a finite"]),
    "parameter infinite": ("[parameters]\nsling_EA = inf\n", ["parameters.sling_EA (N)", "inf is not a finite"]),
    "parameter negative": ("[parameters]\nbaumgarte_alpha = -1.0\n", ["parameters.baumgarte_alpha = -1 1/s",
                                                                      ">= 0"]),
    "body mass zero": ("[parameters]\nbase_mass = 0.0\n", ["parameters.base_mass = 0 kg", "> 0"]),
    "length zero": ("[parameters]\nsphere_radius = 0.0\n", ["parameters.sphere_radius = 0 m", "it is a length"]),
    "gravity negative": ("[parameters]\ngravity = -9.81\n", ["parameters.gravity", "> 0"]),
    "motion of an unknown drive": ("[motion]\nd9 = { rest_before = 0.1 }\n", ["unknown key motion.d9"]),
    "motion not a table": ("[motion]\nd2_cylinder1_m = 0.1\n", ["motion.d2_cylinder1_m must be an inline table"]),
    "motion unknown key": ("[motion]\nd2_cylinder1_m = { rest = 0.1 }\n",
                           ["motion.d2_cylinder1_m: unknown key 'rest'", "allowed: rest_before, rest_after, law, ramp"]),
    "motion rest negative": ("[motion]\nd2_cylinder1_m = { rest_after = -0.1 }\n",
                             ["motion.d2_cylinder1_m.rest_after (s)", "must be >= 0"]),
    "motion rests fill the phase": ("[motion]\nd3_cylinder2_m = { rest_before = 50.0 }\n",
                                    ["motion.d3_cylinder2_m: rests 50 +", "leave no move in the lowering window"]),
    "motion ramp too long": ("[motion]\nd1_column_deg = { ramp = 0.7 }\n",
                             ["motion.d1_column_deg.ramp = 0.7", "allowed: 0 < ramp <= 0.5"]),
    "motion ramp zero": ("[motion]\nd1_column_deg = { ramp = 0.0 }\n", ["motion.d1_column_deg.ramp = 0"]),
    "motion law unknown": ('[motion]\nd1_column_deg = { law = "sine" }\n',
                           ["motion.d1_column_deg.law = 'sine' is not a profile law", "ramped"]),
}


@pytest.mark.parametrize("text, fragments", ERRORS.values(), ids=ERRORS.keys())
def test_every_validation_error_names_the_file_and_the_key(tmp_path, text, fragments):
    path = write(tmp_path, text, "where.toml")
    with pytest.raises(UserError) as err:
        load_scenario(path, builtin_machine())
    message = str(err.value)
    assert message.startswith(f"{path}: "), message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"


def test_a_negative_position_is_allowed():
    """Centres of mass are positions, not lengths: any sign."""
    assert validate({"parameters": {"base_com_x": -2.0}}, "x", builtin_machine()).data["parameters"]["base_com_x"] == -2.0


def test_phases_may_leave_gaps():
    sc = validate({"cycle": {"swinging": [17.0, 25.0]}}, "x", builtin_machine())
    assert sc.t_end == 25.0


def test_errors_from_changes_name_the_option():
    with pytest.raises(UserError, match=r"^--set: parameters\.rope_EA"):
        default_scenario(builtin_machine()).with_changes({"parameters": {"rope_EA": float("nan")}}, "--set")
    sc = validate({}, "base.toml", builtin_machine())
    with pytest.raises(UserError, match=r"^base\.toml \+ --mass: load\.mass_kg"):
        sc.with_changes({"load": {"mass_kg": -1.0}}, "--mass")


@pytest.mark.parametrize("step, fragment", [
    (0.0, "--step (s): must be > 0"),
    (float("nan"), "--step (s): nan is not a finite number"),
    (3.0, f"longer than the shortest phase, {_shortest_phase()}"),
    (7e-4, "must divide the recording interval 0.001 s"),
])
def test_checked_step(step, fragment):
    with pytest.raises(UserError) as err:
        default_scenario(builtin_machine()).checked_step(step, "--step")
    assert fragment in str(err.value)


def test_checked_step_accepts_divisors():
    sc = default_scenario(builtin_machine())
    assert [sc.checked_step(h) for h in (1e-3, 5e-4, 2.5e-4, 2e-4, 1e-4, 5e-5)] == [1e-3, 5e-4, 2.5e-4, 2e-4, 1e-4,
                                                                                 5e-5]


def test_parameters_of_another_variant():
    sc = validate({"parameters": {"sling_EA": 5e6}}, "case.toml", builtin_machine())
    sc.check_parameters_for("box")
    with pytest.raises(UserError, match=r"case\.toml: parameter 'sling_EA' belongs to the box variant, not to"):
        sc.check_parameters_for("sphere")
    validate({"parameters": {"rope_EA": 1e7}}, "x", builtin_machine()).check_parameters_for("sphere")  # lumped and sphere share it


@pytest.mark.parametrize("make, fragment", [
    (lambda p: p, "does not exist"),
    (lambda p: (p.mkdir(), p)[1], "cannot be read"),
    (lambda p: (p.write_bytes(b"\xff\xfe\x00"), p)[1], "is not a UTF-8 text file"),
    (lambda p: (p.write_text("[load]\nmass_kg = = 1\n"), p)[1], "is not valid TOML"),
])
def test_unreadable_files_name_the_file(tmp_path, make, fragment):
    path = make(tmp_path / "s.toml")
    with pytest.raises(UserError) as err:
        load_scenario(path, builtin_machine())
    assert str(path) in str(err.value) and fragment in str(err.value)


def test_tables_describe_every_stroke_and_phase():
    """The key lists the messages offer as "allowed" are the sections' real keys."""
    default = default_scenario(builtin_machine()).data
    assert set(default["strokes"]) == set(builtin_machine().strokes)
    assert set(default["cycle"]) == {"law", *builtin_machine().phase_names}
