"""The FMU of a variant (issue 32, docs/fmu.md): valid, the numbers of `cranegen simulate`, roll-back, errors.

The lumped FMU is built once per module (about 8 s, cached by content afterwards); the sphere, box and
tower-crane FMUs, the driven comparison, the reproducible rebuild and the real-time harness are audits.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

# fmpy is a test dependency (pyproject's test extra, installed by `make install`): imported, never skipped
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from cranegen.study.cycle.machine import Machine  # noqa: E402
from cranegen.study.cycle.scenario import default_scenario  # noqa: E402
from cranegen.study.cycle.simulation import simulate  # noqa: E402
from cranegen.study.fmu import build_fmu, fmu_sources  # noqa: E402
from cranegen.study.cycle.machine import builtin_machine

REPO = Path(__file__).resolve().parents[3]
TOWER = REPO / "examples" / "models" / "tower-crane.toml"


@pytest.fixture(scope="module")
def lumped_fmu(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmu") / "lumped.fmu"
    build_fmu(Machine.load().module("lumped"), out)
    return out


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _work_cycle_agreement(fmu: Path, variant: str, machine: Machine) -> dict:
    """max relative difference of E_load and the load's position between the FMU's work cycle and simulate's."""
    run = simulate(variant, default_scenario(machine))
    assert run.complete
    load = list(machine.module(variant).LOAD_COORDINATES[:3])  # the load body's position (m)
    rec = run.t[1] - run.t[0]
    res = simulate_fmu(str(fmu), start_time=0.0, stop_time=float(run.t[-1]), step_size=rec, output_interval=rec,
                       start_values={**run.extra["parameters"], "work_cycle": True, "step_size": run.step},
                       output=["E_load", *load])
    assert len(res) == len(run.t)
    np.testing.assert_allclose(res["time"], run.t, rtol=0, atol=1e-9)
    out = {"E_load": _relative(res["E_load"], run.Y[:, run.output_names.index("E_load")])}
    for c in load:
        x = run.X[:, run.state_names.index(c)]
        out[c] = float(np.max(np.abs(res[c] - x)) / max(np.max(np.abs(x)), 1.0))
    return out


def test_lumped_fmu_validates(lumped_fmu):
    assert validate_fmu(str(lumped_fmu)) == []
    names = set(zipfile.ZipFile(lumped_fmu).namelist())
    assert {"modelDescription.xml", "binaries/linux64/lumped.so", "sources/cranegen_step.c",
            "sources/lumped.c", "sources/driven_block.c"} <= names


def test_lumped_work_cycle_equals_simulate(lumped_fmu):
    diff = _work_cycle_agreement(lumped_fmu, "lumped", Machine.load())
    assert max(diff.values()) <= 1e-12, diff


def test_variables_follow_the_module_and_are_stable():
    module = Machine.load().module("lumped")
    first, second = fmu_sources(module), fmu_sources(module)
    assert first == second  # the same module, the same bytes: value references and GUID too
    md = first["modelDescription.xml"].decode()
    # parameters in the module's order, each with its default as start value and its unit
    names = [v for v in module.PARAMETERS]
    positions = [md.index(f'name="{n}" ') for n in names]
    assert positions == sorted(positions)
    assert 'name="E_load"' in md and 'name="max_constraint_residual"' in md
    assert 'name="d1_position"' in md and 'causality="input"' in md


def _slave(fmu: Path, tmp: Path, messages: list):
    md = read_model_description(str(fmu))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu), str(tmp)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="test")
    s.instantiate(callbacks=None, loggingOn=False)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return s, vr, md


ANTISWAY = REPO / "docs" / "antisway" / "drives_robust.json"


def _driven_agreement(fmu: Path, variant: str, tmp: Path, order: int) -> dict:
    """max relative difference of E_load and the load's position between the FMU driven through its inputs by
    the robust anti-sway profile and `simulate --drives` of the same file.

    At every 1 ms communication point the inputs take the spline's position, velocity and acceleration there
    and the acceleration's input derivatives 1 … ``order`` − 2 its higher derivatives (right-sided: the piece
    the interval ahead follows), so the FMU's reference within an interval is the spline's Taylor
    polynomial of degree ``order``: the spline itself with ``order`` = 5, away from a breakpoint.
    """
    from cranegen.study.cycle.profiles import read_profiles

    machine = Machine.load()
    module = machine.module(variant)
    run = simulate(variant, default_scenario(builtin_machine()), drives=ANTISWAY)
    assert run.complete
    profiles = read_profiles(ANTISWAY, module.DRIVE_RECORDS)
    drives = list(module.DRIVE_RECORDS)
    assert sorted(profiles) == sorted(drives)  # every drive follows a spline: its derivatives are known
    t = run.t
    D = np.stack([profiles[d].derivatives(t, order) for d in drives], axis=-1)  # (order + 1, len(t), nd)
    s, vr, _md = _slave(fmu, tmp, [])
    pr = run.extra["parameters"]
    s.setReal([vr[k] for k in pr if k in vr], [pr[k] for k in pr if k in vr])
    ins = [vr[f"{d}_{q}"] for q in ("position", "velocity", "acceleration") for d in drives]
    acc = ins[2 * len(drives):]
    higher = [(vr_acc, m - 2) for m in range(3, order + 1) for vr_acc in acc]
    s.setReal(ins, list(D[:3, 0].ravel()))
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    out = [vr[n] for n in ("E_load", *module.LOAD_COORDINATES[:3])]
    Y = [s.getReal(out)]
    for i in range(1, len(t)):
        s.setReal(ins, list(D[:3, i - 1].ravel()))
        if higher:
            s.setRealInputDerivatives([v for v, _ in higher], [k for _, k in higher], list(D[3:, i - 1].ravel()))
        s.doStep(t[i - 1], t[i] - t[i - 1])
        Y.append(s.getReal(out))
    s.terminate()
    s.freeInstance()
    Y = np.array(Y)
    diff = {"E_load": _relative(Y[:, 0], run.Y[:, run.output_names.index("E_load")])}
    for j, c in enumerate(module.LOAD_COORDINATES[:3], start=1):
        x = run.X[:, run.state_names.index(c)]
        diff[c] = float(np.max(np.abs(Y[:, j] - x)) / max(np.max(np.abs(x)), 1.0))
    return diff


def test_lumped_driven_by_the_antisway_spline(lumped_fmu, tmp_path):
    """Driven through its inputs by the robust anti-sway spline at 1 ms: with the spline's derivatives to the
    5th the FMU is within 1e-6 of `simulate --drives` (E_load and the load's position); with the jerk
    alone (a cubic per interval) the acceleration misses the 4th derivative's τ²/2 term and E_load is
    past it: the test sees the higher derivatives used."""
    quintic = _driven_agreement(lumped_fmu, "lumped", tmp_path / "q", order=5)
    assert max(quintic.values()) <= 1e-6, quintic
    cubic = _driven_agreement(lumped_fmu, "lumped", tmp_path / "c", order=3)
    assert cubic["E_load"] > 1e-6 > quintic["E_load"], (cubic, quintic)


def test_v3_and_plain_copies_give_the_same_numbers(lumped_fmu, tmp_path, monkeypatch):
    """The portable library's two copies of the step functions (templates/fmu/cranegen_kernels.h): the
    x86-64-v3 one on this CPU, the plain one forced by CRANEGEN_KERNELS=x86-64, bit for bit the same."""
    import ctypes

    folder = Path(extract(str(lumped_fmu), str(tmp_path / "lib")))
    lib = ctypes.CDLL(str(folder / "binaries" / "linux64" / "lumped.so"))
    lib.cranegen_kernels.restype = ctypes.c_char_p
    runs = {}
    for forced in (None, "x86-64"):
        if forced:
            monkeypatch.setenv("CRANEGEN_KERNELS", forced)
        kernels = lib.cranegen_kernels().decode()
        s, vr, _md = _slave(lumped_fmu, tmp_path / kernels, [])
        s.setBoolean([vr["work_cycle"]], [True])
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        out = [vr[n] for n in ("E_load", "load_x", "load_z", "tension_rope", "support_outrigger1_Fz")]
        rows = []
        for k in range(1500):  # into the lifting: the load moving
            s.doStep(k * 1e-3, 1e-3)
            rows.append(s.getReal(out))
        s.freeInstance()
        runs[kernels] = rows
    flags = set(next(line for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("flags")).split(":", 1)[1].split())
    v3 = {"avx2", "fma", "bmi1", "bmi2", "movbe", "f16c", "abm"} <= flags  # x86-64-v3's features (lzcnt: abm)
    assert set(runs) == ({"x86-64-v3", "x86-64"} if v3 else {"x86-64"})
    first, second = runs.values()
    assert first == second and first[0] != first[-1]


def test_supports_are_outputs_and_carry_the_weight(lumped_fmu, tmp_path):
    s, vr, md = _slave(lumped_fmu, tmp_path, [])
    names = [v.name for v in md.modelVariables if v.name.startswith("support_") and v.causality == "output"]
    assert len(names) == 3 * 8 and "support_outrigger1_Fz" in names  # the default crane's eight supports
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    F = np.array(s.getReal([vr[n] for n in names])).reshape(-1, 3)
    masses = [v.name for v in md.modelVariables if v.causality == "parameter" and v.name.endswith("_mass")]
    weight = s.getReal([vr["gravity"]])[0] * sum(s.getReal([vr[n] for n in masses]))
    assert abs(F[:, 2].sum() - weight) <= 1e-9 * weight and np.all(np.abs(F[:, :2].sum(axis=0)) <= 1e-9 * weight)
    s.freeInstance()


def test_input_derivatives_past_the_fifth_are_refused(lumped_fmu, tmp_path):
    from fmpy.fmi1 import FMICallException

    s, vr, _md = _slave(lumped_fmu, tmp_path, [])
    s.setRealInputDerivatives([vr["d1_acceleration"]], [3], [0.5])  # the 5th derivative: taken
    s.setRealInputDerivatives([vr["d1_position"]], [5], [0.5])
    with pytest.raises(FMICallException):
        s.setRealInputDerivatives([vr["d1_acceleration"]], [4], [0.5])
    with pytest.raises(FMICallException):
        s.setRealInputDerivatives([vr["d1_velocity"]], [0], [0.5])
    s.freeInstance()


def test_fmu_state_rolls_back_bit_for_bit(lumped_fmu, tmp_path):
    s, vr, _md = _slave(lumped_fmu, tmp_path, [])
    s.setBoolean([vr["work_cycle"]], [True])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    out = [vr["E_load"], vr["load_x"], vr["load_z"]]
    t, h = 0.0, 1e-3
    for _ in range(500):  # into the lifting phase: the load moving
        s.doStep(t, h)
        t += h
    saved = s.getFMUstate()
    blob = s.serializeFMUstate(saved)
    first = []
    for k in range(300):
        s.doStep(t + k * h, h)
        first.append(s.getReal(out))
    s.setFMUstate(saved)
    again = []
    for k in range(300):
        s.doStep(t + k * h, h)
        again.append(s.getReal(out))
    s.setFMUstate(s.deSerializeFMUstate(blob))
    s.doStep(t, h)
    assert s.getReal(out) == first[0]
    assert first == again and first[0] != first[-1]
    s.freeFMUstate(saved)
    s.terminate()
    s.freeInstance()


def test_errors_come_back_as_status_not_exit(lumped_fmu, tmp_path):
    from fmpy.fmi1 import FMICallException

    s, vr, _md = _slave(lumped_fmu, tmp_path, [])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    with pytest.raises(FMICallException, match="status 3"):
        s.doStep(0.0, 1.5e-3)  # not a whole number of the lumped variant's 1 ms steps
    s.doStep(0.0, 1e-3)  # the instance survives a refused step
    with pytest.raises(FMICallException):
        s.setReal([vr["load_mass"]], [1.0])  # a parameter after initialisation
    # a drive input that jumps far from the crane: the constraint residual bound stops the step
    s.setReal([vr["d2_position"]], [0.9])
    with pytest.raises(FMICallException, match="status 3"):
        s.doStep(1e-3, 1e-3)
    with pytest.raises(FMICallException):
        s.doStep(2e-3, 1e-3)  # in its error state until reset
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 1e-3)
    s.freeInstance()


def test_library_holds_no_build_path(lumped_fmu, tmp_path):
    lib = zipfile.ZipFile(lumped_fmu).read("binaries/linux64/lumped.so")
    for text in (str(REPO), str(tmp_path.parent), os.environ.get("CRANEGEN_CACHE", "/nonexistent"), "/tmp/"):
        assert text.encode() not in lib


# -- audits: every variant of the default model and the tower crane, the driven run, reproducibility, harness

def _models():
    return [(None, v) for v in ("sphere", "box")] + [(TOWER, v) for v in ("lumped", "hook", "box")]


@pytest.mark.audit
@pytest.mark.parametrize("model,variant", _models(), ids=lambda x: x.stem if isinstance(x, Path) else str(x))
def test_fmu_validates_and_equals_simulate(model, variant, tmp_path):
    from cranegen.packages import package_for_model

    machine = Machine.load(package_for_model(model)) if model else Machine.load()
    assert variant in machine.variants
    fmu = tmp_path / f"{variant}.fmu"
    build_fmu(machine.module(variant), fmu)
    assert validate_fmu(str(fmu)) == []
    diff = _work_cycle_agreement(fmu, variant, machine)
    assert max(diff.values()) <= 1e-12, diff


@pytest.mark.audit
def test_box_driven_by_the_antisway_profile(tmp_path):
    """The box through its inputs: the robust anti-sway spline to 1e-6 of `simulate --drives` (10 RK4 steps
    of 0.1 ms per 1 ms interval, each stage on the interval's quintic)."""
    fmu = tmp_path / "box.fmu"
    build_fmu(Machine.load().module("box"), fmu)
    diff = _driven_agreement(fmu, "box", tmp_path / "x", order=5)
    assert max(diff.values()) <= 1e-6, diff


@pytest.mark.audit
def test_fmu_built_twice_is_byte_identical(tmp_path, monkeypatch):
    """Two builds in two empty compile caches and two folders: the same bytes (nothing dated, no path)."""
    from cranegen.engine import compiler

    module = Machine.load().module("box")
    digests = []
    for k in range(2):
        monkeypatch.setenv("CRANEGEN_CACHE", str(tmp_path / f"cache{k}"))
        out = tmp_path / f"build{k}" / "deep" / "box.fmu"
        out.parent.mkdir(parents=True)
        build_fmu(module, out)
        digests.append(out.read_bytes())
        assert any((tmp_path / f"cache{k}").glob("box-fmu-*.so"))  # compiled in this cache, not reused
    assert compiler.cache_dir() == tmp_path / "cache1"
    assert digests[0] == digests[1]


@pytest.mark.audit
def test_real_time_harness(tmp_path):
    """The box FMU as shipped (portable: its x86-64-v3 copy on this CPU, templates/fmu/cranegen_kernels.h) runs
    on the wall clock at 1 ms communication steps and reports its real-time factor and worst latency.

    How fast it is, is a benchmark's question (``make bench``, ``make fmu-harness``; docs/fmu.md quotes the
    measured factor), not a timed test's: under a loaded machine a wall-clock bound fails for the machine's
    sake, and on an idle one it proves nothing the bench does not."""
    cc = shutil.which("cc") or shutil.which("gcc")
    exe = tmp_path / "fmu_harness"
    subprocess.run([cc, "-O2", "-o", str(exe), str(REPO / "benchmarks" / "fmu_harness.c"), "-ldl"], check=True)
    fmu = tmp_path / "box.fmu"
    build_fmu(Machine.load().module("box"), fmu)
    folder = tmp_path / "box"
    zipfile.ZipFile(fmu).extractall(folder)
    res = subprocess.run([str(exe), str(folder), "3", "0.001"], capture_output=True, text=True, check=True)
    report = json.loads(res.stdout)
    assert report["steps"] == 3000 and report["step_worst_us"] >= report["step_median_us"] > 0
    assert report["kernels"] in ("x86-64-v3", "x86-64")
    assert report["real_time_factor"] > 0 and math.isfinite(report["real_time_factor"])
