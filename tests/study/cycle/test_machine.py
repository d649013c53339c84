"""The machine is an explicit value: nothing is read from a generated package when the study is imported,
and one process runs two machines side by side, each with its own results."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cranegen.study.cycle.machine import Machine, builtin_machine
from cranegen.study.cycle.scenario import default_scenario

REPO = Path(__file__).resolve().parents[3]
LUFFING = REPO / "examples" / "models" / "luffing-crane.toml"
ARM_BALL = REPO / "tests" / "model" / "models" / "slewing-arm-ball.toml"

#: every module of the study, read off the tree (a new module is covered without being listed)
STUDY_MODULES = sorted("cranegen." + ".".join(p.relative_to(REPO / "cranegen").with_suffix("").parts)
                       for p in (REPO / "cranegen" / "study").rglob("*.py") if p.name != "__init__.py")


def _run(code: str, timeout: int = 900) -> dict:
    res = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                         timeout=timeout, env=dict(os.environ))
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_the_study_has_modules_in_every_room():
    """The tree-derived list sees the rooms (a wrong root would make the import test below vacuous)."""
    rooms = {name.split(".")[2] for name in STUDY_MODULES}
    assert {"cycle", "sweep", "calibration", "paper", "robustness", "antisway", "view", "sensitivity"} <= rooms
    assert len(STUDY_MODULES) > 40


def test_importing_the_study_reads_no_generated_package():
    """Importing every study module imports no generated package (built-in or other): no module reads the
    machine at import time."""
    result = _run(f"""
        import importlib, json, sys
        for name in {STUDY_MODULES!r}:
            importlib.import_module(name)
        print(json.dumps(sorted(m for m in sys.modules
                                if m.startswith(("cranegen.generated", "cranegen_package_")))))
    """)
    assert result == []


def test_the_builtin_machine_is_built_once_on_first_use():
    m = builtin_machine()
    assert m is Machine.load() is Machine.load(None)
    assert m.directory is None and m.variants == ("lumped", "sphere", "box")
    assert m.phase_names == ("lifting", "telescoping", "lowering", "rotation", "swinging")
    assert set(m.strokes.values()) == set(m.drives) == {"d1", "d2", "d3", "d4"}
    assert default_scenario(builtin_machine()).machine is m


def test_a_machine_pickles_as_its_folder():
    import pickle

    m = builtin_machine()
    assert pickle.loads(pickle.dumps(m)) is m
    sc = default_scenario(builtin_machine())
    assert pickle.loads(pickle.dumps(sc)).machine is m


def test_a_scenario_is_made_for_a_machine_given_explicitly():
    """No scenario without its machine, and no fallback to the built-in crane: a run's machine is its
    scenario's, so a scenario and a machine cannot disagree."""
    from cranegen.study.cycle.scenario import Scenario

    with pytest.raises(TypeError, match="machine"):
        Scenario(default_scenario(builtin_machine()).data, "test")
    with pytest.raises(TypeError, match="machine"):
        default_scenario()


@pytest.mark.audit  # three interpreters, six whole cycles of two machines: a minute of CPU
def test_two_model_files_in_one_process_each_with_its_own_results():
    """One process, the study imported before any package: the luffing crane and the slewing arm run
    side by side, interleaved, and each run equals the same run in a process that knows only that machine."""
    both = _run(f"""
        import json
        from cranegen.study.cycle.simulation import simulate   # the study first: no package chosen yet
        from cranegen.study.cycle.scenario import default_scenario
        from cranegen.study.cycle.machine import Machine
        from cranegen.packages import package_for_model

        luffing = Machine.load(package_for_model({str(LUFFING)!r}))
        arm = Machine.load(package_for_model({str(ARM_BALL)!r}))
        out = {{}}
        for name, machine, variant in (("luffing", luffing, "lumped"), ("arm", arm, "ball"),
                                       ("luffing-crate", luffing, "crate"), ("arm-lumped", arm, "lumped")):
            run = simulate(variant, default_scenario(machine))
            out[name] = {{"complete": run.complete, "phases": machine.phase_names,
                          "indicators": run.indicators(), "variants": machine.variants}}
        print(json.dumps(out))
    """)
    assert both["luffing"]["phases"] != both["arm"]["phases"]
    assert set(both["luffing"]["variants"]) != set(both["arm"]["variants"])
    for name, case in both.items():
        assert case["complete"], name
        assert [ph["name"] for ph in case["indicators"]] == case["phases"], name
    for name, path, variant in (("luffing", LUFFING, "lumped"), ("arm", ARM_BALL, "ball")):
        alone = _run(f"""
            import json
            from cranegen.study.cycle.simulation import simulate
            from cranegen.study.cycle.scenario import default_scenario
            from cranegen.study.cycle.machine import Machine
            from cranegen.packages import package_for_model

            machine = Machine.load(package_for_model({str(path)!r}))
            print(json.dumps(simulate({variant!r}, default_scenario(machine)).indicators()))
        """)
        assert both[name]["indicators"] == alone, name  # bit for bit: nothing of the other machine leaked in
