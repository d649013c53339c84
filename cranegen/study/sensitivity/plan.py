"""The sensitivity file: what ``cranegen sensitivity`` samples, how far, and when it stops growing.

A TOML file, every key optional::

    method = "pce"          # "pce": a sparse polynomial-chaos surrogate; "saltelli": SALib's sampling estimator
    parameters = ["rope_EA", "outrigger_kz"]   # default: the robustness study's 17 assumed parameters
    spread = 0.2            # each parameter uniform in default·(1 ± spread)
    masses = [1000.0, 2000.0]                  # kg: the tables' two load masses
    n_start = 128           # first round's N (a power of 2): base samples (saltelli, default 64) or design
                            # points (pce, default 128)
    n_max = 512             # N is doubled until the criterion holds or N reaches this (a power of 2;
                            # default 512 for pce, 1024 for saltelli)
    half_width = 0.05       # criterion: the ST confidence half-width of the top five of every cell
    top = 5                 # ... of this many largest ST per cell
    seed = 1                # scrambling of the Sobol sequence and of the bootstrap
    resamples = 200         # bootstrap resamples of the confidence intervals
    confidence = 0.95       # level of the confidence intervals
    second_order = false    # saltelli only: also S2 (N·(2D+2) runs per round instead of N·(D+2))
    degree = 5              # pce only: the largest total degree tried (1, 2, ... while Q² improves)
    q_norm = 0.5            # pce only: hyperbolic truncation of the candidate basis, in (0, 1]
    q2 = 0.95               # pce only: a cell's surrogate is good at this leave-one-out Q² or above ...
    q2_share = 0.8          # pce only: ... and N grows while fewer than this share of cells have a good one
    scenario = "base.toml"  # base scenario, relative to this file (default: the built-in one)

    [steps]                 # RK4 step per load model, s (default below)
    sphere = 5e-4

Every mistake is a :class:`~cranegen.errors.UserError` naming the file,
the key and what is allowed, before anything is created.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from ...errors import UserError, did_you_mean
from ...files import read_toml
from ..cycle.machine import Machine
from ..cycle.scenario import Scenario, default_scenario, load_scenario
from ..calibration.targets import MASSES
from ..robustness.plan import REFERENCE, SPREAD, uncertain_parameters
from .pce import DEGREE_MAX, Q_NORM

KEYS = ("method", "parameters", "spread", "masses", "n_start", "n_max", "half_width", "top", "seed", "resamples",
        "confidence", "second_order", "degree", "q_norm", "q2", "q2_share", "scenario", "steps")
METHODS = ("pce", "saltelli")
#: the keys only one method reads: a file giving one to the other method is a mistake, not a silent no-op
METHOD_KEYS = {"second_order": "saltelli", "degree": "pce", "q_norm": "pce", "q2": "pce", "q2_share": "pce"}
#: the first round's N per method when the file does not say: Saltelli's N is base samples (N·(D+2) points),
#: the surrogate's N is points (a cell's sparse PCE in 17 inputs selects tens of terms, up to ~100)
N_START = {"saltelli": 64, "pce": 128}
#: the largest N per method when the file does not say: for the surrogate 512 points, twice the design at
#: which the default study met its criterion (256) and a bound on its cost (3,072 runs)
N_MAX = {"saltelli": 1024, "pce": 512}

#: RK4 step per load model (s).  Sobol indices need the δ of a cell, a difference of a percent or more
#: between two models, not the tenth digit: at 0.5 ms the rigid loads' phase indicators agree with
#: those at 0.1 ms to ~1e-10 relative (``cranegen convergence sphere|box``, docs/sensitivity.md), in
#: a fifth of the steps; the lumped mass keeps its own 1 ms.
DEFAULT_STEPS = {"lumped": 1e-3, "sphere": 5e-4, "box": 5e-4}


@dataclass
class SensitivitySpec:
    """A read sensitivity file (or the defaults)."""

    path: Path | None
    parameters: list[str]
    method: str = "pce"
    spread: float = SPREAD
    masses: tuple[float, ...] = MASSES
    n_start: int = 64
    n_max: int = 1024
    half_width: float = 0.05
    top: int = 5
    seed: int = 1
    resamples: int = 200
    confidence: float = 0.95
    second_order: bool = False
    degree: int = DEGREE_MAX
    q_norm: float = Q_NORM
    q2_min: float = 0.95
    q2_share: float = 0.8
    base: Scenario = field(kw_only=True)  # the base scenario (its machine is the one studied)
    steps: dict = field(default_factory=dict)  # variant -> RK4 step (s)

    @property
    def machine(self) -> Machine:
        """The machine studied: the base scenario's."""
        return self.base.machine

    @property
    def variants(self) -> tuple[str, ...]:
        return tuple(self.machine.variants)


def _number(value, f: str, key: str, low: float, high: float, what: str, integer: bool = False,
            open_low: bool = False):
    ok = isinstance(value, int) if integer else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok or not math.isfinite(value) or \
            not ((value > low) if open_low else (value >= low)) or value > high:
        kind = "an integer" if integer else "a number"
        bound = f"> {low:g}" if open_low else f">= {low:g}"
        raise UserError(f"{f}: {key}: expected {kind} {bound} and <= {high:g} ({what}), got {value!r}")
    return int(value) if integer else float(value)


def _power_of_two(value, f: str, key: str, what: str) -> int:
    n = _number(value, f, key, 2, 2 ** 20, what, integer=True)
    if n & (n - 1):
        raise UserError(f"{f}: {key}: expected a power of 2 (Sobol sequences balance at 2^k points: 8, 16, 32, "
                        f"...), got {n}")
    return n


def _method(value, where: str) -> str:
    if value not in METHODS:
        raise UserError(f"{where}: expected one of {', '.join(METHODS)} (pce: the polynomial-chaos surrogate, "
                        f"saltelli: SALib's sampling estimator), got {value!r}")
    return value


def _chosen_method(data: dict, f: str, method: str | None) -> str:
    """The study's method (the command line's over the file's), and no key of the other method in the file."""
    chosen = method or _method(data.get("method", "pce"), f"{f}: method")
    for key, owner in METHOD_KEYS.items():
        if key in data and owner != chosen:
            how = "--method" if method else "method"
            raise UserError(f"{f}: {key}: a key of method {owner}, and this study's method is {chosen} ({how}); "
                            f"drop it or use method {owner}")
    return chosen


def _surrogate_keys(spec: SensitivitySpec, data: dict, f: str) -> None:
    """The PCE method's keys into ``spec`` (their defaults where the file has none)."""
    spec.degree = _number(data.get("degree", DEGREE_MAX), f, "degree", 1, 12, "largest total degree of the expansion",
                          integer=True)
    spec.q_norm = _number(data.get("q_norm", Q_NORM), f, "q_norm", 0, 1, "hyperbolic truncation of the basis",
                          open_low=True)
    spec.q2_min = _number(data.get("q2", 0.95), f, "q2", 0, 1, "leave-one-out Q² of a good surrogate", open_low=True)
    spec.q2_share = _number(data.get("q2_share", 0.8), f, "q2_share", 0, 1, "share of cells with a good surrogate")


def load_spec(path: str | Path | None, machine: Machine, method: str | None = None) -> SensitivitySpec:
    """Read and check a sensitivity file (None: every default) for ``machine``.

    ``method`` (the command line's ``--method``) overrides the file's ``method``; the defaults of
    ``n_start`` follow the method used (:data:`N_START`).

    Raises
    ------
    UserError
        The file is missing, not TOML, or a key is unknown or wrong: the file, the key and what is allowed.
    """
    allowed_params = uncertain_parameters(machine)
    if REFERENCE not in machine.variants or len(machine.variants) < 2:
        raise UserError(f"sensitivity compares load models with the lumped mass: the model needs a variant "
                        f"{REFERENCE!r} and at least one other (it has {', '.join(machine.variants)})")
    if path is None:
        base = default_scenario(machine)
        m = method or "pce"
        return SensitivitySpec(None, allowed_params, method=m, n_start=N_START[m], n_max=N_MAX[m], base=base,
                               steps=_steps({}, "defaults", base))
    path = Path(path)
    f = str(path)
    data = read_toml(path, "sensitivity file")
    for key in data:
        if key not in KEYS:
            raise UserError(f"{f}: unknown key {key!r}{did_you_mean(key, KEYS)} (allowed: {', '.join(KEYS)})")
    chosen = _chosen_method(data, f, method)
    params = data.get("parameters", allowed_params)
    if params == "all":
        params = allowed_params
    if not isinstance(params, list) or not params or not all(isinstance(p, str) for p in params):
        raise UserError(f"{f}: parameters: expected a non-empty list of names or \"all\" (allowed: "
                        f"{', '.join(allowed_params)}), got {params!r}")
    for p in params:
        if p not in allowed_params:
            raise UserError(f"{f}: parameters: {p!r} is not one of the assumed parameters{did_you_mean(p, allowed_params)}"
                            f" (allowed: {', '.join(allowed_params)})")
    if len(set(params)) != len(params):
        raise UserError(f"{f}: parameters names a parameter twice: {params!r}")
    masses = data.get("masses", list(MASSES))
    if not isinstance(masses, list) or not masses or not all(
            isinstance(m, (int, float)) and not isinstance(m, bool) and math.isfinite(m) and m > 0 for m in masses):
        raise UserError(f"{f}: masses: expected a non-empty list of load masses > 0 (kg), e.g. [1000.0, 2000.0], "
                        f"got {masses!r}")
    spec = SensitivitySpec(
        path, list(params), method=chosen,
        spread=_number(data.get("spread", SPREAD), f, "spread", 0, 0.9, "a fraction of the default", open_low=True),
        masses=tuple(float(m) for m in masses),
        n_start=_power_of_two(data.get("n_start", N_START[chosen]), f, "n_start", "base samples of the first round"),
        n_max=_power_of_two(data.get("n_max", N_MAX[chosen]), f, "n_max", "largest base sample"),
        half_width=_number(data.get("half_width", 0.05), f, "half_width", 0, 1, "ST confidence half-width",
                           open_low=True),
        top=_number(data.get("top", min(5, len(params))), f, "top", 1, len(params), "ST per cell the criterion checks",
                    integer=True),
        seed=_number(data.get("seed", 1), f, "seed", 0, 2 ** 31 - 1, "random seed", integer=True),
        resamples=_number(data.get("resamples", 200), f, "resamples", 10, 100_000, "bootstrap resamples",
                          integer=True),
        confidence=_number(data.get("confidence", 0.95), f, "confidence", 0.5, 0.999, "confidence level"),
        base=default_scenario(machine),
    )
    second = data.get("second_order", False)
    if not isinstance(second, bool):
        raise UserError(f"{f}: second_order: expected true or false, got {second!r}")
    spec.second_order = second
    _surrogate_keys(spec, data, f)
    if spec.n_max < spec.n_start:
        raise UserError(f"{f}: n_max ({spec.n_max}) is below n_start ({spec.n_start}); give n_max >= n_start")
    if "scenario" in data:
        value = data["scenario"]
        if not isinstance(value, str) or not value:
            raise UserError(f"{f}: scenario: expected the path of a scenario file, relative to this file, "
                            f"got {value!r}")
        target = Path(value) if Path(value).is_absolute() else path.parent / value
        try:
            spec.base = load_scenario(target, machine)
        except UserError as err:
            raise UserError(f"{f}: scenario = {value!r}: {err}") from None
    spec.steps = _steps(data.get("steps", {}), f, spec.base)
    return spec


def with_budget(spec: SensitivitySpec, samples: int | None = None, max_samples: int | None = None) -> SensitivitySpec:
    """``spec`` with the command line's budget: ``samples`` the first round's N (and, without
    ``max_samples``, the last: one round), ``max_samples`` the largest N (the file's ``n_max``).  Both are
    powers of 2 already (the options' type); a largest N below the first is a UserError naming the options.
    """
    n_start = spec.n_start if samples is None else samples
    n_max = max_samples if max_samples is not None else (samples if samples is not None else spec.n_max)
    if n_max < n_start:
        first = f"--samples {samples}" if samples is not None else \
            f"the first round's N = {n_start} (n_start of {spec.path or 'the defaults'}; give --samples too)"
        raise UserError(f"sensitivity: --max-samples {n_max} is below {first}")
    return replace(spec, n_start=n_start, n_max=n_max)


def _steps(table, f: str, base: Scenario) -> dict:
    if not isinstance(table, dict):
        raise UserError(f"{f}: [steps]: expected a table of variant = step (s) lines, e.g. box = 5e-4, "
                        f"got {table!r}")
    variants = base.machine.variants
    steps = {}
    for v in variants:
        steps[v] = DEFAULT_STEPS.get(v, base.step(v))
    for v, h in table.items():
        if v not in variants:
            raise UserError(f"{f}: steps.{v}: unknown load model (allowed: {', '.join(variants)})")
        if isinstance(h, bool) or not isinstance(h, (int, float)):
            raise UserError(f"{f}: steps.{v}: expected a step in s, e.g. 5e-4, got {h!r}")
        steps[v] = base.checked_step(float(h), f"{f}: steps.{v}")
    return steps
