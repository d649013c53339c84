"""Drive profiles as data: spline and shaped profiles, evaluated and written to files.

A profile moves one drive from ``start`` to ``end`` (SI: m or rad) and holds
it before and after.  Two kinds:

* **spline** — ``r(t) = start + (end − start) s(τ)``, ``τ = (t − t_start)/T``,
  with ``s`` a clamped B-spline of degree 5 in τ; its first and last three
  coefficients are 0 and 1, so ``s``, ``s'``, ``s''`` are 0 at τ = 0 and
  (1, 0, 0) at τ = 1: zero velocity and acceleration at both ends.  Its
  acceleration ``s''`` is a cubic B-spline — the optimiser's parametrisation.
* **shaped** — an input shaper's: ``r(t) = start + (end − start) Σ A_i s_law((t − t_start − t_i)/T_b)``
  with impulses ``(t_i, A_i)``, ``Σ A_i = 1``, on a base profile of the
  paper's laws (cycloidal, harmonic, polynomial5, or the calibrated ramped) of duration ``T_b``.  One
  impulse ``(0, 1)`` is the plain law. (The ramped law, with its ``ramp``, too: a file of the
  default cycle's own motions, :func:`parameter_profiles`, re-runs the law run.)

A profile file (JSON, ``cranegen-drives/1``) maps drive names (``d1`` …) to
profiles; ``cranegen simulate --drives FILE`` runs it, and ``cranegen
optimize`` writes one per profile it compares.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import UserError

FORMAT = "cranegen-drives/1"
DEGREE = 5
LAWS = ("cycloidal", "harmonic", "polynomial5", "ramped")  # the names of the generated DRIVE_LAWS


# -- the paper's laws ------------------------------------------------------------

def law(name: str, tau: np.ndarray, ramp: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normalised profile ``s``, ``s'``, ``s''`` of a law at ``τ`` (clamped: 0 before 0, 1 after 1).

    cycloidal ``s = τ − sin(2πτ)/(2π)``; harmonic ``s = (1 − cos πτ)/2``;
    polynomial5 ``s = 10τ³ − 15τ⁴ + 6τ⁵``; ramped: cycloidal speed ramps over
    the first and last fraction ``ramp`` of the window around a constant speed
    ``1/(1 − ramp)`` (``cranegen.codegen.drives.ramped_law``) — the laws of the
    generated ``drive_reference`` (docs/spec.md §7), with its half-open window.
    """
    tau = np.asarray(tau, dtype=float)
    x = np.clip(tau, 0.0, 1.0)
    if name == "cycloidal":
        w = 2 * math.pi
        s, sd, sdd = x - np.sin(w * x) / w, 1 - np.cos(w * x), w * np.sin(w * x)
    elif name == "harmonic":
        s, sd, sdd = (1 - np.cos(math.pi * x)) / 2, math.pi / 2 * np.sin(math.pi * x), \
            math.pi**2 / 2 * np.cos(math.pi * x)
    elif name == "ramped":
        v, k, u = 1 / (1 - ramp), math.pi / ramp, 1 - x
        rise, fall = x < ramp, x >= 1 - ramp
        s = np.where(rise, v * (x / 2 - np.sin(k * x) / (2 * k)),
                     np.where(fall, 1 - v * (u / 2 - np.sin(k * u) / (2 * k)), v * (ramp / 2 + x - ramp)))
        sd = np.where(rise, v * (1 - np.cos(k * x)) / 2, np.where(fall, v * (1 - np.cos(k * u)) / 2, v))
        sdd = np.where(rise, v * k / 2 * np.sin(k * x), np.where(fall, -v * k / 2 * np.sin(k * u), 0.0))
    elif name == "polynomial5":
        s, sd, sdd = 10 * x**3 - 15 * x**4 + 6 * x**5, 30 * x**2 - 60 * x**3 + 30 * x**4, \
            60 * x - 180 * x**2 + 120 * x**3
    else:
        raise ValueError(f"unknown law {name!r}")
    inside = (tau >= 0.0) & (tau < 1.0)
    s = np.where(tau < 0.0, 0.0, np.where(tau >= 1.0, 1.0, s))
    return s, np.where(inside, sd, 0.0), np.where(inside, sdd, 0.0)


# -- B-splines -------------------------------------------------------------------

def clamped_knots(n_coefficients: int, degree: int = DEGREE) -> np.ndarray:
    """Uniform clamped knots on [0, 1] for ``n_coefficients`` basis functions of ``degree``."""
    n_inner = n_coefficients - degree - 1
    if n_inner < 0:
        raise ValueError(f"a degree-{degree} B-spline needs at least {degree + 1} coefficients")
    inner = np.linspace(0.0, 1.0, n_inner + 2)[1:-1]
    return np.concatenate([np.zeros(degree + 1), inner, np.ones(degree + 1)])


def basis(knots: np.ndarray, degree: int, tau: np.ndarray, derivative: int = 0) -> np.ndarray:
    """B-spline basis ``N_j^(derivative)(τ)``, shape ``(len(τ), n)`` (Cox–de Boor).

    Derivatives by ``N'_{j,k} = k/(t_{j+k} − t_j) N_{j,k−1} − k/(t_{j+k+1} − t_{j+1}) N_{j+1,k−1}``.
    τ = 1 belongs to the last interval; outside [0, 1] the basis is 0.
    """
    t = np.asarray(knots, dtype=float)
    x = np.atleast_1d(np.asarray(tau, dtype=float))
    n_int = len(t) - 1
    last = max(i for i in range(n_int) if t[i] < t[i + 1])
    # degree 0: the indicator of [t_i, t_i+1), the last non-empty one closed
    N = np.zeros((x.size, n_int))
    for i in range(n_int):
        if t[i] < t[i + 1]:
            N[:, i] = (x >= t[i]) & ((x < t[i + 1]) | ((i == last) & (x == t[i + 1])))
    for k in range(1, degree + 1):
        d = degree - k < derivative  # differentiate at the top `derivative` levels
        M = np.zeros((x.size, n_int - k))
        for j in range(n_int - k):
            a, b = t[j + k] - t[j], t[j + k + 1] - t[j + 1]
            if d:
                left = k / a * N[:, j] if a > 0 else 0.0
                right = k / b * N[:, j + 1] if b > 0 else 0.0
            else:
                left = (x - t[j]) / a * N[:, j] if a > 0 else 0.0
                right = (t[j + k + 1] - x) / b * N[:, j + 1] if b > 0 else 0.0
            M[:, j] = left - right if d else left + right
        N = M
    return N


# -- profiles ----------------------------------------------------------------------

@dataclass
class Profile:
    """One drive's motion from ``start`` to ``end`` (SI) in ``[t_start, t_end)``.

    ``kind`` "spline": ``coefficients`` of ``s(τ)`` on ``knots`` (degree 5);
    "shaped": ``law``, ``base_duration`` (s) and ``impulses`` ``[(t_i, A_i)]`` (and ``ramp``, the
    fraction of the move accelerating, for the ramped law).
    """

    drive: str
    kind: str
    t_start: float
    start: float
    end: float
    t_end: float = math.nan
    knots: list = field(default_factory=list)
    coefficients: list = field(default_factory=list)
    law: str = "cycloidal"
    base_duration: float = math.nan
    impulses: list = field(default_factory=list)
    label: str = ""
    ramp: float = 0.5
    _pieces: tuple | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.kind == "shaped":
            self.t_end = self.t_start + self.base_duration + max(t for t, _ in self.impulses)

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def pieces(self) -> tuple[np.ndarray, np.ndarray]:
        """A spline's polynomial pieces: breakpoints ``b`` (τ, rising from 0 to 1) and ``(n_pieces, 6)``
        Taylor coefficients ``a_m = s^(m)(b_i)/m!`` at each piece's left end, from :func:`basis`.

        On ``[b_i, b_{i+1})`` the spline is ``Σ a_m (τ − b_i)^m`` (degree 5): the same function, and
        Horner's rule evaluates it in a few operations per time instead of Cox–de Boor's recursion
        over every knot (what makes the profiles of a driven run cheap next to its RK4 steps).
        """
        if self._pieces is None:
            knots, c = np.asarray(self.knots, dtype=float), np.asarray(self.coefficients, dtype=float)
            b = np.unique(knots)
            a = np.stack([basis(knots, DEGREE, b[:-1], m) @ c / math.factorial(m) for m in range(DEGREE + 1)],
                         axis=1)
            self._pieces = (b, a)
        return self._pieces

    def normalised(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``s``, ``ds/dt`` (1/s), ``d²s/dt²`` (1/s²) at times ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        if self.kind == "spline":
            T = self.duration
            tau = (t - self.t_start) / T
            s = np.where(tau < 0.0, 0.0, 1.0)
            sd, sdd = np.zeros_like(tau), np.zeros_like(tau)
            inside = (tau >= 0.0) & (tau < 1.0)  # the window is half-open, as the law's
            x = tau[inside]
            b, a = self.pieces()
            i = np.clip(np.searchsorted(b, x, side="right") - 1, 0, len(a) - 1)
            d = x - b[i]
            A = [a[:, m][i] for m in range(DEGREE + 1)]
            p, pd, pdd = A[5], 5 * A[5], 20 * A[5]
            for m in range(4, -1, -1):  # Horner for s, s', s''
                p = p * d + A[m]
                if m >= 1:
                    pd = pd * d + m * A[m]
                if m >= 2:
                    pdd = pdd * d + m * (m - 1) * A[m]
            s[inside], sd[inside], sdd[inside] = p, pd / T, pdd / T**2
            return s, sd, sdd
        Tb = self.base_duration
        s, sd, sdd = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
        for ti, A in self.impulses:
            a, ad, add = law(self.law, (t - self.t_start - ti) / Tb, self.ramp)
            s, sd, sdd = s + A * a, sd + A * ad / Tb, sdd + A * add / Tb**2
        return s, sd, sdd

    def derivatives(self, t: np.ndarray, order: int = DEGREE) -> np.ndarray:
        """``r, ṙ, …, r^(order)`` (SI) at times ``t`` (s), shape ``(order + 1, *t.shape)``; a spline only.

        Right-sided: at a breakpoint (the window's ends, the knots) the derivatives of the piece that
        starts there, so the Taylor polynomial of degree 5 at a time is the spline itself up to its
        next breakpoint — what an FMU's drive inputs and their derivatives carry through one
        communication interval (docs/fmu.md).  The window is half-open, as :meth:`normalised`.
        """
        if self.kind != "spline":
            raise ValueError(f"drive {self.drive}: derivatives past the acceleration of a {self.kind} profile "
                             f"are not implemented (a spline's are its polynomial pieces')")
        t = np.asarray(t, dtype=float)
        T = self.duration
        tau = np.atleast_1d((t - self.t_start) / T)
        out = np.zeros((order + 1, tau.size))
        out[0] = np.where(tau < 0.0, self.start, self.end)
        inside = (tau >= 0.0) & (tau < 1.0)
        b, a = self.pieces()
        x = tau[inside]
        i = np.clip(np.searchsorted(b, x, side="right") - 1, 0, len(a) - 1)
        d = x - b[i]
        delta = self.end - self.start
        for m in range(order + 1):
            # d^m/dτ^m Σ a_k d^k = Σ_{k ≥ m} a_k k!/(k − m)! d^(k − m), by Horner from the top term
            v = np.zeros_like(d)
            for k in range(DEGREE, m - 1, -1):
                v = v * d + a[i, k] * (math.factorial(k) // math.factorial(k - m))
            out[m, inside] = (self.start if m == 0 else 0.0) + delta * v / T**m
        return out.reshape((order + 1, *t.shape))

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``r``, ``ṙ``, ``r̈`` (SI) at times ``t`` (s)."""
        s, sd, sdd = self.normalised(t)
        delta = self.end - self.start
        return self.start + delta * s, delta * sd, delta * sdd

    def to_dict(self) -> dict:
        out = {"kind": self.kind, "t_start": self.t_start, "t_end": self.t_end, "start": self.start,
               "end": self.end}
        if self.kind == "spline":
            out.update(degree=DEGREE, knots=list(map(float, self.knots)),
                       coefficients=list(map(float, self.coefficients)))
        else:
            out.update(law=self.law, base_duration=self.base_duration,
                       impulses=[[float(t), float(a)] for t, a in self.impulses])
            if self.law == "ramped":
                out["ramp"] = float(self.ramp)
        if self.label:
            out["label"] = self.label
        return out


def law_profile(drive: str, law_name: str, t_start: float, t_end: float, start: float, end: float,
                ramp: float = 0.5) -> Profile:
    """The plain law over a window: a shaped profile with the single impulse (0, 1)."""
    return Profile(drive, "shaped", t_start, start, end, law=law_name, base_duration=t_end - t_start,
                   impulses=[(0.0, 1.0)], label=law_name, ramp=ramp)


def parameter_profiles(module, p) -> list[Profile]:
    """Every drive's motion in the parameter vector ``p`` of ``module`` as a profile: a file of them run
    with ``simulate --drives`` is the run of the law itself (the same reference to rounding).

    The law of drive ``d`` is ``d_law`` if the model gives it one, else ``drive_law`` (indices into
    ``module.DRIVE_LAWS``, rounded as the generated code rounds them), its ramp ``d_ramp``.
    """
    names = list(module.PARAMETERS)
    value = dict(zip(names, map(float, p)))
    out = []
    for d in module.DRIVE_RECORDS:
        index = value.get(f"{d}_law", value["drive_law"])
        lname = module.DRIVE_LAWS[min(len(module.DRIVE_LAWS) - 1, max(0, int(math.floor(index + 0.5))))]
        if lname not in LAWS:
            raise ValueError(f"drive {d}: law {lname!r} has no profile form (allowed: {', '.join(LAWS)})")
        out.append(law_profile(d, lname, value[f"{d}_t_start"], value[f"{d}_t_end"], value[f"{d}_start"],
                               value[f"{d}_end"], value.get(f"{d}_ramp", 0.5)))
    return out


def spline_profile(drive: str, t_start: float, t_end: float, start: float, end: float,
                   free: np.ndarray, label: str = "optimized") -> Profile:
    """A spline profile from its free coefficients (the middle ones; three 0 before, three 1 after)."""
    c = np.concatenate([np.zeros(3), np.asarray(free, dtype=float), np.ones(3)])
    return Profile(drive, "spline", t_start, start, end, t_end=t_end, knots=list(clamped_knots(c.size)),
                   coefficients=list(c), label=label)


# -- files -------------------------------------------------------------------------

def write_profiles(path: Path, profiles: list[Profile], **meta) -> Path:
    """A profile file: ``{"format", "drives": {name: profile}, ...meta}`` (sorted keys, SI)."""
    data = {"format": FORMAT, **meta, "drives": {p.drive: p.to_dict() for p in profiles}}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    return path


def _number(d: dict, key: str, where: str) -> float:
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise UserError(f"{where}: '{key}' must be a finite number (SI), got {v!r}")
    return float(v)


def read_profiles(path: str | Path, drives: dict) -> dict[str, Profile]:
    """Read and check a profile file; ``drives`` is the module's ``DRIVE_RECORDS``.

    Raises
    ------
    UserError
        One line naming the file, the drive and the field: unknown drive,
        missing or non-numeric field, a window that ends before it starts, a
        spline whose coefficients do not fit its knots or do not start at 0
        and end at 1 (three each), shaper amplitudes that do not sum to 1, or
        a stroke outside the drive's limits.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise UserError(f"{path}: no such drive profile file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise UserError(f"{path}: not a JSON drive profile file ({err})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise UserError(f"{path}: 'format' must be {FORMAT!r} (a file written by `cranegen optimize`)")
    entries = data.get("drives")
    if not isinstance(entries, dict) or not entries:
        raise UserError(f"{path}: 'drives' must map drive names ({', '.join(drives)}) to profiles")
    out = {}
    for name, d in entries.items():
        where = f"{path}: drives.{name}"
        if name not in drives:
            raise UserError(f"{where}: unknown drive; the model's drives are {', '.join(drives)}")
        if not isinstance(d, dict):
            raise UserError(f"{where}: must be a table of fields")
        kind = d.get("kind")
        t0, r0, r1 = (_number(d, k, where) for k in ("t_start", "start", "end"))
        lo, hi = (drives[name].get("limits") or (None, None))
        for key, v in (("start", r0), ("end", r1)):
            if lo is not None and not lo - 1e-12 <= v <= hi + 1e-12:
                raise UserError(f"{where}: '{key}' = {v:g} is outside the drive's limits [{lo:g}, {hi:g}]")
        if kind == "spline":
            t1 = _number(d, "t_end", where)
            if not t1 > t0:
                raise UserError(f"{where}: 't_end' = {t1:g} must be after 't_start' = {t0:g}")
            c, knots = d.get("coefficients"), d.get("knots")
            if not isinstance(c, list) or not isinstance(knots, list) or len(knots) != len(c) + DEGREE + 1:
                raise UserError(f"{where}: a degree-{DEGREE} spline needs 'knots' with len(coefficients) + "
                                f"{DEGREE + 1} entries")
            c = [_number({"c": v}, "c", f"{where}.coefficients") for v in c]
            knots = [_number({"k": v}, "k", f"{where}.knots") for v in knots]
            if np.any(np.diff(knots) < 0) or knots[0] != 0.0 or knots[-1] != 1.0:
                raise UserError(f"{where}: 'knots' must rise from 0 to 1")
            if c[:3] != [0.0] * 3 or c[-3:] != [1.0] * 3:
                raise UserError(f"{where}: the first three coefficients must be 0 and the last three 1 "
                                f"(zero velocity and acceleration at both ends)")
            out[name] = Profile(name, "spline", t0, r0, r1, t_end=t1, knots=knots, coefficients=c,
                                label=str(d.get("label", "")))
        elif kind == "shaped":
            lname = d.get("law")
            if lname not in LAWS:
                raise UserError(f"{where}: 'law' must be one of {', '.join(LAWS)}, got {lname!r}")
            Tb = _number(d, "base_duration", where)
            imp = d.get("impulses")
            if Tb <= 0 or not isinstance(imp, list) or not imp or not all(
                    isinstance(i, list) and len(i) == 2 for i in imp):
                raise UserError(f"{where}: needs 'base_duration' > 0 s and 'impulses' [[t_i, A_i], ...]")
            imp = [(_number({"t": t}, "t", f"{where}.impulses"), _number({"A": a}, "A", f"{where}.impulses"))
                   for t, a in imp]
            if abs(sum(a for _, a in imp) - 1.0) > 1e-9 or min(t for t, _ in imp) < 0:
                raise UserError(f"{where}: the impulse amplitudes must sum to 1 and their times be >= 0")
            ramp = 0.5
            if lname == "ramped":
                ramp = _number(d, "ramp", where)
                if not 0 < ramp <= 0.5:
                    raise UserError(f"{where}: 'ramp' = {ramp:g} must be in (0, 0.5] (the fraction of the move "
                                    f"accelerating)")
            out[name] = Profile(name, "shaped", t0, r0, r1, law=lname, base_duration=Tb, impulses=imp,
                                label=str(d.get("label", "")), ramp=ramp)
        else:
            raise UserError(f"{where}: 'kind' must be 'spline' or 'shaped', got {kind!r}")
    return out


def profile_reference(profiles: dict[str, Profile], drive_names: list[str], law_reference):
    """``u = [r; ṙ; r̈]`` at times ``t``: each profiled drive from its profile, the others from the law.

    ``law_reference`` is :func:`cranegen.engine.driven.law_reference` of the
    run's module and parameters.
    """
    nd = len(drive_names)
    cols = {name: k for k, name in enumerate(drive_names)}

    def reference(times: np.ndarray) -> np.ndarray:
        u = law_reference(times)
        for name, prof in profiles.items():
            r, rd, rdd = prof.evaluate(np.asarray(times, dtype=float))
            k = cols[name]
            u[..., k], u[..., nd + k], u[..., 2 * nd + k] = r, rd, rdd
        return u

    return reference


def drive_inputs(drives, module, p: np.ndarray) -> tuple[np.ndarray, object, float, str]:
    """What a run of ``module`` along the profiles ``drives`` takes: ``(p, reference, t_end, label)``.

    ``drives`` is a profile file (:func:`read_profiles`) or its profiles already read
    (``{drive: Profile}``, as the anti-sway study's whole-cycle check has them).  ``p`` comes back
    as a copy with each profiled drive's ``<drive>_start`` and ``<drive>_end`` set to its profile's
    strokes (the statics and the held values follow them); ``reference`` is
    :func:`profile_reference` over the law of that ``p``; ``t_end`` the last profile's end (s);
    ``label`` what the run's summary names the file by.
    """
    from ...engine.driven import law_reference

    profiles = dict(drives) if isinstance(drives, dict) else read_profiles(drives, module.DRIVE_RECORDS)
    p = np.array(p, dtype=float)
    names = list(module.PARAMETERS)
    for name, prof in profiles.items():
        p[names.index(f"{name}_start")], p[names.index(f"{name}_end")] = prof.start, prof.end
    reference = profile_reference(profiles, list(module.DRIVE_RECORDS), law_reference(module, p))
    label = "(profiles)" if isinstance(drives, dict) else Path(drives).name
    return p, reference, max(prof.t_end for prof in profiles.values()), label
