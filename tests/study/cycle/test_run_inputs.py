"""A run's scenario is resolved once: ``simulate`` asks each study module at most once on its way to the C.

The metric, traced with :func:`sys.setprofile` from the call of ``simulate`` until the first call
of a compiled block (``CompiledVariant.rk4_block`` of the law, ``CompiledDriven.steps`` /
``DrivenStepper.steps`` of a run along drive profiles):

* every Python ``call`` event is attributed to the module of its code (``co_filename``); code made
  at run time (a dataclass's generated ``__init__``, ``co_filename`` ``<string>``) belongs to the
  module that called it;
* an **entry** into a module ``M`` under ``cranegen/study/`` is a call event of ``M``'s code whose
  caller belongs to another module that is not in the engine layer (``cranegen/engine/``): the
  engine calling back into what it was handed (the drive reference, the progress bar, the
  tipping watch) evaluates the resolved inputs and asks the scenario nothing;
* the assertion: every study module has at most one entry.  A scenario asked piecemeal
  (``step``, ``parameter_overrides``, ``initial_for``, ``wind_pieces`` … one call each) enters
  ``cycle/scenario.py`` once per question and fails it.
"""

from __future__ import annotations

import collections
import os
import sys

import pytest

import cranegen
from cranegen.study.cycle import profiles as dp
from cranegen.study.cycle.machine import builtin_machine
from cranegen.study.cycle.run_inputs import resolve, run_parameters
from cranegen.study.cycle.scenario import default_scenario
from cranegen.study.cycle.simulation import simulate

ROOT = os.path.dirname(cranegen.__file__)
COMPILED = {("engine/variant.py", "rk4_block"), ("engine/driven.py", "steps")}


class _Reached(Exception):
    """The first compiled block call: the trace ends."""


def _module(frame) -> str:
    while frame is not None and frame.f_code.co_filename.startswith("<"):
        frame = frame.f_back  # generated code belongs to its caller's module
    if frame is None:
        return "?"
    name = frame.f_code.co_filename
    return os.path.relpath(name, ROOT) if name.startswith(ROOT) else name


def _entries(*args, **kwargs) -> tuple[collections.Counter, list]:
    """Entries per study module (module docstring) of ``simulate(*args, **kwargs)`` up to the C, and the path."""
    entries, path = collections.Counter(), []

    def profile(frame, event, _arg):
        if event != "call" or frame.f_code.co_filename.startswith("<"):
            return
        here = _module(frame)
        if (here, frame.f_code.co_name) in COMPILED:
            sys.setprofile(None)
            raise _Reached
        caller = _module(frame.f_back)
        if here != caller and here.startswith("study/") and not caller.startswith("engine/"):
            entries[here] += 1
            path.append(f"{caller} -> {here}:{frame.f_code.co_name}")

    reached = False
    sys.setprofile(profile)
    try:
        simulate(*args, **kwargs)
    except _Reached:
        reached = True
    finally:
        sys.setprofile(None)
    assert reached, "the trace never reached a compiled block"
    return entries, path


def _law_file(tmp_path, variant: str):
    module = builtin_machine().module(variant)
    sc = default_scenario(builtin_machine())
    return dp.write_profiles(tmp_path / "law.json", dp.parameter_profiles(module, run_parameters(module, sc)))


@pytest.mark.parametrize("variant, options", [
    ("box", {}),  # the traced call of docs/architecture.md: cranegen simulate box
    ("lumped", {"step": 5e-4, "progress": True, "parameters": {"load_mass": 1500.0}}),
    ("lumped", {"drives": "law file"}),  # along drive profiles: the driven run's compiled loop
])
def test_simulate_enters_every_study_module_at_most_once(tmp_path, variant, options):
    sc = default_scenario(builtin_machine()).with_changes({"initial": {"load_x": {"offset": 0.01}}}, "test")
    if options.get("drives"):
        options = {**options, "drives": _law_file(tmp_path, variant)}
    simulate(variant, sc, t_end=0.01, **options)  # compiled and imported: the trace sees the run, not the set-up
    entries, path = _entries(variant, sc, t_end=0.01, **options)
    assert entries["study/cycle/scenario.py"] == 1, path  # asked once, not piecemeal
    assert entries["study/cycle/run_inputs.py"] == 1, path
    again = {m: n for m, n in entries.items() if n > 1}
    assert not again, "\n".join(path)


def test_the_resolved_inputs_are_what_the_scenario_says():
    """resolve reads the scenario into the engine's grid and stop settings, the start and the parameters."""
    machine = builtin_machine()
    sc = default_scenario(machine).with_changes({"initial": {"load_x": {"offset": 0.02, "velocity": 0.1}},
                                                 "load": {"mass_kg": 1500.0}}, "test")
    inputs = resolve("box", sc, step=5e-4, t_end=3.0, parameters={"outrigger_kz": 2.5e6})
    assert inputs.module is machine.module("box")
    assert (inputs.grid.step, inputs.grid.record_interval, inputs.grid.t_end) == (5e-4, sc.record_interval, 3.0)
    assert inputs.stop.max_residual == sc.max_residual and inputs.stop.watch is None  # the built-in crane: no pads
    assert inputs.initial == sc.initial_for("box") == {"load_x": (0.02, 0.1)}
    assert list(inputs.p) == list(run_parameters(inputs.module, sc, {"outrigger_kz": 2.5e6}))
    names = list(inputs.module.PARAMETERS)
    assert inputs.p[names.index("load_mass")] == 1500.0 and inputs.p[names.index("outrigger_kz")] == 2.5e6
    assert inputs.pieces is None and inputs.reference is None
    default = resolve("lumped", default_scenario(machine))
    assert default.grid.t_end == default_scenario(machine).t_end and default.grid.step == sc.step("lumped")


@pytest.mark.parametrize("mass, runs", [(2000.0, True), (1500.0, False)])
def test_report_reads_its_scenario_file_once(tmp_path, monkeypatch, capsys, mass, runs):
    """``cranegen report --scenario FILE`` parses FILE once (before: once for the scenario, once more for
    its mass); a mass the file sets is run when the report runs it and refused with the masses to give."""
    from cranegen import cli, files
    from cranegen.study.cycle import scenario as scenario_module
    from cranegen.study.paper import report

    reads = []
    original = files.read_toml

    def counted(path, what):
        reads.append(str(path))
        return original(path, what)

    monkeypatch.setattr(files, "read_toml", counted)
    monkeypatch.setattr(scenario_module, "read_toml", counted)

    started = []

    def no_runs(out, sc, **_kw):  # the checks are done: no runs
        started.append((sc.mass, sc.mass_given))
        return {"files": []}

    monkeypatch.setattr(report, "run_report", no_runs)
    path = tmp_path / "s.toml"
    path.write_text(f"[load]\nmass_kg = {mass}\n")
    rc = cli.main(["report", "--scenario", str(path), "-o", str(tmp_path / "out"), "-q"])
    if runs:
        assert rc == 0 and started == [(mass, True)]
    else:
        assert rc == 2 and not started
        assert "sets load.mass_kg = 1500, but the report runs 1000 and 2000 kg" in capsys.readouterr().err
    assert reads == [str(path)]
