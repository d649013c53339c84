"""One run of the work cycle: statics, then RK4 at a constant step (spec section 7).

The state ``x = [q; q̇; W_constraint; W_dissipated]`` starts from the static
equilibrium at rest.  The compiled RK4 block advances it in recording
intervals (1 ms by default, ``substeps = interval / h`` steps each) and
returns the state and the recorded outputs at the end of every interval, so
every variant is recorded on the same grid whatever its step.

A run that diverges (non-finite state, or a constraint residual above the
scenario's ``max_constraint_residual``) stops, names the time and the
quantity, and keeps everything computed until then.
"""

from __future__ import annotations

import functools
import importlib
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..spec.describe import describe, fingerprint
from ..errors import UserError
from ..spec.model import VARIANTS, build_model
from ..study import indicators as ind
from .variant import residual_columns
from ..study.scenario import Scenario, default_scenario
from .statics import solve_statics

BLOCK_SECONDS = 0.25  # simulated time per compiled call: progress and Ctrl-C granularity


@functools.lru_cache(maxsize=None)
def _model_fingerprint(variant: str) -> str:
    # describe() parses the model's expressions with SymPy: once per process,
    # not once per run (a calibration makes thousands of runs)
    return fingerprint(describe(build_model(variant)))


def load_variant(variant: str, check_model: bool = True):
    """The generated module of ``variant``, checked against the current model."""
    if variant not in VARIANTS:
        raise UserError(f"unknown variant {variant!r} (allowed: {', '.join(VARIANTS)})")
    try:
        module = importlib.import_module(f"cranegen.generated.{variant}")
    except ImportError as err:
        raise UserError(f"no generated code for variant {variant!r} ({err}); run `cranegen build`") from None
    if check_model and module.MODEL_FINGERPRINT != _model_fingerprint(variant):
        raise UserError(f"the generated code of {variant!r} no longer matches the model in cranegen/model.py: "
                        f"run `cranegen build`")
    return module


@dataclass
class Run:
    """Recorded results of one simulation (rows on the recording grid)."""

    variant: str
    scenario: Scenario
    step: float
    t: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    state_names: list
    output_names: list
    output_units: list
    coordinate_units: list
    statics: dict
    wall_time: float
    complete: bool
    failure: str | None = None
    extra: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        if name in self.output_names:
            return self.Y[:, self.output_names.index(name)]
        return self.X[:, self.state_names.index(name)]

    @property
    def load_energy(self) -> np.ndarray:
        return self.column("E_load")

    def indicators(self) -> list[dict]:
        windows = [(n, a, b) for n, a, b in self.scenario.windows if b <= self.t[-1] + 1e-9]
        if not windows:  # stopped before the first phase ended
            return []
        return ind.phase_indicators(self.t, self.load_energy, windows)

    def audit(self) -> dict:
        """Constraint and energy audit over the recorded samples."""
        phi = residual_columns(self.output_names)
        E = self.column("E_mechanical")
        W = self.column("W_constraint") - self.column("W_dissipated")
        balance = E - E[0] - W
        work_scale = float(np.max(np.abs(self.column("W_constraint")))) or 1.0
        return {
            "max_constraint_residual": float(np.max(np.abs(self.Y[:, phi]))),
            "energy_balance_max_abs_J": float(np.max(np.abs(balance))),
            "energy_balance_relative": float(np.max(np.abs(balance)) / work_scale),
            "constraint_work_max_abs_J": work_scale,
            "dissipated_J": float(self.column("W_dissipated")[-1]),
        }


def simulate(variant: str, scenario: Scenario | None = None, step: float | None = None,
             progress: bool = False, t_end: float | None = None, parameters: dict | None = None) -> Run:
    """Run the work cycle of ``scenario`` for ``variant``.

    Parameters
    ----------
    variant : "lumped", "sphere" or "box"
    scenario : validated scenario (default: the built-in calibrated cycle)
    step : RK4 step in s (default: the scenario's step for the variant)
    progress : show a progress bar on stderr
    t_end : stop earlier than the end of the last phase (s)
    parameters : extra runtime parameter overrides (SI), applied last

    Returns
    -------
    Run
        ``complete`` is False when the run stopped early (``failure`` says why);
        a KeyboardInterrupt also returns the part computed so far.
    """
    scenario = scenario or default_scenario()
    module = load_variant(variant)
    h = scenario.checked_step(step, "step") if step is not None else scenario.step(variant)
    rec = scenario.record_interval
    substeps = round(rec / h)
    end = scenario.t_end if t_end is None else float(t_end)
    n_total = int(math.ceil(end / rec - 1e-6))  # the grid covers the end of the last phase
    # A scenario may set parameters of other variants (one file serves the
    # whole report); validation has already checked that each belongs to one.
    overrides = {k: v for k, v in scenario.parameter_overrides().items() if k in module.PARAMETERS}
    overrides.update(parameters or {})
    try:
        p = module.parameters(**overrides)
    except KeyError as err:
        raise UserError(str(err.args[0])) from None

    wall0 = time.perf_counter()
    st = solve_statics(module, p)
    n = len(module.COORDINATES)
    x = np.concatenate([st.q, np.zeros(n), [0.0, 0.0]])
    y0 = module.outputs(x, 0.0, p)
    out_names = list(module.OUTPUTS)
    rows_x, rows_y = [x.copy()[None, :]], [y0[None, :]]
    done, failure, complete = 0, None, False
    per_block = max(1, int(round(BLOCK_SECONDS / rec)))
    bar = _progress_bar(n_total, f"{variant} h={h:g}s") if progress else None
    try:
        while done < n_total:
            k = min(per_block, n_total - done)
            got, X, Y = module.rk4_block(x, 0.0, done * substeps, h, substeps, k, p, scenario.max_residual)
            rows_x.append(X[:got])
            rows_y.append(Y[:got])
            done += got
            if bar:
                bar.update(got)
            if got < k:
                failure = _diagnose(X[got], Y[got], list(module.STATE), out_names, (done + 1) * rec,
                                    scenario.max_residual)
                # keep the offending row too: it shows what went wrong
                rows_x.append(X[got:got + 1])
                rows_y.append(Y[got:got + 1])
                done += 1
                break
        complete = failure is None
    except KeyboardInterrupt:
        failure = f"interrupted by the user at t = {done * rec:.3f} s"
    finally:
        if bar:
            bar.close()
    wall = time.perf_counter() - wall0
    t = np.arange(done + 1) * rec
    model = build_model(variant)
    units = {j.coordinate: j.unit for b in model.bodies for j in b.joints}
    return Run(
        variant=variant, scenario=scenario, step=h, t=t, X=np.vstack(rows_x), Y=np.vstack(rows_y),
        state_names=list(module.STATE), output_names=out_names, output_units=list(module.OUTPUT_UNITS),
        coordinate_units=[units[c] for c in module.COORDINATES],
        statics=st.report(module.COORDINATES), wall_time=wall, complete=complete, failure=failure,
        extra={"backend": module._compiled.backend, "substeps": substeps, "steps": done * substeps},
    )


def _diagnose(x, y, state_names, out_names, t, limit) -> str:
    bad = [n for n, v in zip(state_names, x) if not np.isfinite(v)]
    if bad:
        return f"the state became non-finite at t = {t:.3f} s ({', '.join(bad[:5])})"
    phi = [(out_names[i], y[i]) for i in residual_columns(out_names)]
    worst = max(phi, key=lambda nv: abs(nv[1]) if np.isfinite(nv[1]) else np.inf)
    return (f"the constraint residual {worst[0]} = {worst[1]:.3e} exceeded max_constraint_residual "
            f"{limit:g} at t = {t:.3f} s")


def _progress_bar(total: int, label: str):
    if not sys.stderr.isatty():
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, desc=label, unit="ms", unit_scale=False, leave=False, file=sys.stderr)


# -- writing results -------------------------------------------------------------

def _columns(run: Run) -> tuple[list[str], list[str], np.ndarray]:
    n = len(run.coordinate_units)
    names = ["t"] + run.state_names[:2 * n] + run.output_names
    units = ["s"] + run.coordinate_units + [u + "/s" for u in run.coordinate_units] + run.output_units
    data = np.column_stack([run.t, run.X[:, :2 * n], run.Y])
    return names, units, data


def _atomic(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def summary(run: Run) -> dict:
    out = {
        "variant": run.variant,
        "mass_kg": run.scenario.mass,
        "step_s": run.step,
        "record_interval_s": run.scenario.record_interval,
        "complete": run.complete,
        "failure": run.failure,
        "simulated_s": float(run.t[-1]),
        "wall_time_s": run.wall_time,
        "backend": run.extra.get("backend"),
        "rk4_steps": run.extra.get("steps"),
        "statics": run.statics,
        "audit": run.audit(),
        "phases": run.indicators(),
        "scenario": run.scenario.data,
    }
    return out


def writable_dir(path: Path, option: str) -> Path:
    """Create the output folder ``path`` now and prove it is writable.

    Checked before the computation, so a run of minutes cannot fail at its
    end, and a numerical failure can always keep its partial results.
    ``option`` names the input in the message (an option, or "output folder").
    """
    path = Path(path)
    for parent in [path, *path.parents]:
        if parent.exists():
            if not parent.is_dir():
                what = "is a file" if parent == path else f"is inside {str(parent)!r}, which is a file"
                raise UserError(f"{option} {str(path)!r} {what}, not a folder (allowed: a folder that exists "
                                f"or can be created)")
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".cranegen-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise UserError(f"{option} {str(path)!r}: cannot write to this folder ({err.strerror or err}); "
                        f"choose a folder you can write to") from None
    return path


def write_run(run: Run, out_dir: str | Path) -> dict:
    """Write ``timeseries.csv``, ``timeseries.npz`` and ``summary.json``."""
    out_dir = writable_dir(Path(out_dir), "output folder")
    names, units, data = _columns(run)
    header = ",".join(f"{n} [{u}]" for n, u in zip(names, units))
    _atomic(out_dir / "timeseries.csv", lambda p: np.savetxt(p, data, delimiter=",", header=header, comments="",
                                                             fmt="%.10g"))

    def save_npz(p):
        with open(p, "wb") as fh:
            np.savez_compressed(fh, data=data, names=np.array(names), units=np.array(units))

    _atomic(out_dir / "timeseries.npz", save_npz)
    s = summary(run)
    _atomic(out_dir / "summary.json", lambda p: Path(p).write_text(json.dumps(s, indent=2, default=_json_default)))
    return s


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)
