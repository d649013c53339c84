"""What a scenario takes from the model it runs (issue 20, bugs a–c).

One small package with two loads of different default masses (the one-link
machine of ``docs/model-format.md`` with a 2 t and a 300 t load), built once
(derived and emitted, not compiled: nothing here is integrated), and its
:class:`~cranegen.study.cycle.machine.Machine`.

* (a) a variant runs at its own ``load_mass`` unless the scenario sets one;
* (b) the bound on a scenario's mass follows the model (100 x its largest
  default), so a model's own printed scenario validates;
* (c) the printed scenario and the generated module name the model's drives
  and units, not the paper crane's.
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import pytest

from cranegen import cli
from cranegen.codegen.function_registry import drive_span
from cranegen.packages import package_for_model
from cranegen.study.cycle.machine import Machine
from cranegen.study.cycle.scenario import default_scenario, load_scenario, validate
from cranegen.study.cycle.run_inputs import run_parameters

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "model"))
from test_model_file_errors import good_model  # noqa: E402

HEAVY = '''
[loads.heavy]
label = "heavy lumped mass"
step = 1e-3

[loads.heavy.parameters]
load_mass = { default = 300000.0, unit = "kg", description = "mass of the heavy load" }
heavy_EA = { default = 1.0e9, unit = "N" }
heavy_damping = { default = 1.0e3, unit = "N*s/m" }

[loads.heavy.body]
name = "heavy"
joints = [
    { kind = "Tx", coordinate = "heavy_x", initial = 2.598, unit = "m" },
    { kind = "Ty", coordinate = "heavy_y", initial = 0.0, unit = "m" },
    { kind = "Tz", coordinate = "heavy_z", initial = 2.495, unit = "m" },
]
inertia = { mass = "load_mass", com = [0, 0, 0], principal = [0, 0, 0] }

[loads.heavy.points]
heavy_attachment = { position = [0, 0, 0] }

[[loads.heavy.ropes]]
name = "heavy_rope"
from = "tip"
to = "heavy_attachment"
EA = "heavy_EA"
damping = "heavy_damping"
length = 1.0
'''


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> Path:
    """The two-load model file (its package is built into the cache once, on first use)."""
    path = tmp_path_factory.mktemp("two-loads") / "two-loads.toml"
    path.write_text(good_model().replace('name = "one-link"', 'name = "two-loads"')
                    .replace("default = 500.0", "default = 2000.0") + HEAVY)
    return path


@pytest.fixture(scope="module")
def machine(model) -> Machine:
    return Machine.load(package_for_model(model))


def _cli(capsys, *args) -> tuple[int, str, str]:
    code = cli.main([str(a) for a in args])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_each_variant_runs_at_its_own_load_mass(machine):
    """(a): the default scenario runs ``heavy`` at 300 t, not at the first load's 2 t; a set mass wins."""
    sc = default_scenario(machine)
    set_ = sc.with_changes({"load": {"mass_kg": 5000.0}}, "--mass")
    got = []
    for v in machine.variants:
        module = machine.module(v)
        for s in (sc, set_):
            p = run_parameters(module, s)
            got.append((v, p[list(module.PARAMETERS).index("load_mass")], s.mass_of(v)))
    assert got == [("lumped", 2000.0, 2000.0), ("lumped", 5000.0, 5000.0),
                   ("heavy", 300000.0, 300000.0), ("heavy", 5000.0, 5000.0)]
    # a file that names the mass sets it for every variant
    assert validate({"load": {"mass_kg": 700.0}}, "f.toml", machine).mass_of("heavy") == 700.0


def test_the_printed_default_of_a_model_validates_and_keeps_each_variants_mass(model, machine, capsys, tmp_path):
    """(a), (b), (c): the printed default checks clean, leaves the mass unset, names the model's drive."""
    code, text, err = _cli(capsys, "scenario", "--print-default", "--model", model)
    assert code == 0, err
    assert "spec section" not in text and "cylinders and telescope" not in text
    assert "d1 (luff) in deg" in text
    assert "# unset: each variant runs at its own load mass (lumped 2000 kg, heavy 300000 kg)" in text
    assert "mass_kg" not in tomllib.loads(text)["load"]
    path = tmp_path / "printed.toml"
    path.write_text(text)
    code, _out, err = _cli(capsys, "scenario", "--check", path, "--model", model)
    assert code == 0, err
    assert load_scenario(path, machine).mass_of("heavy") == 300000.0


def test_the_mass_bound_follows_the_model(model, capsys, tmp_path):
    """(b): 300 t is a mass of this model (the paper crane's 100 t bound rejected it); 100 x 300 t is the bound."""
    for mass, want in ((300000.0, 0), (3.0e7, 0), (3.1e7, 2)):
        path = tmp_path / f"m{mass:g}.toml"
        path.write_text(f"[load]\nmass_kg = {mass!r}\n")
        code, _out, err = _cli(capsys, "scenario", "--check", path, "--model", model)
        assert code == want, (mass, err)
        if want:
            assert err.strip().splitlines() == [
                f"cranegen: error: {path}: load.mass_kg = 3.1e+07 kg is beyond this crane "
                f"(allowed: (0, 3e+07] kg, 100 x its largest default load mass)"]


def test_the_generated_module_names_the_models_drives(machine):
    """(c): a one-drive model's module says "drives d1", not the paper's "d1..d4"."""
    text = Path(machine.module("lumped").__file__).read_text()
    assert "#: drives d1 and the index" in text
    assert "d1..d4" not in text


def test_drive_span():
    assert drive_span(("d1", "d2", "d3", "d4")) == "d1..d4"  # the paper's (generated/ unchanged)
    assert drive_span(("d1", "d2")) == "d1, d2"
    assert drive_span(("slew", "trolley", "hoist")) == "slew, trolley, hoist"
    assert drive_span(("d1", "d3", "d4")) == "d1, d3, d4"
    assert drive_span(()) == "(none)"
