"""Kinetic-energy indicators of the work-cycle phases (docs/spec.md §8).

For every phase of the work cycle the load kinetic energy ``E(t)`` recorded
on a time grid is condensed into three numbers, as in the paper's Tables 2-4:

* the maximum ``E_max``,
* the integral mean ``Ē = (1/(t_f - t_i)) ∫ E dt``,
* the arithmetic average deviation from the integral mean
  ``Ê = (1/n) Σ_j |E(t_j) - Ē|``,

and each load variant is compared with the lumped-mass reference through the
paper's equation (7), ``δX = (X_variant - X_lumped) / X_variant · 100 %``.

Everything here is plain numpy on already-recorded arrays; the module knows
nothing about how the energy was computed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = [
    "INDICATOR_KEYS",
    "window_samples",
    "phase_indicators",
    "relative_deviation",
    "compare_to_reference",
]

#: The three indicators, in the order of the paper's Tables 2, 3 and 4.
INDICATOR_KEYS: tuple[str, ...] = ("E_max", "E_mean", "E_dev")

# A sample belongs to a window if it lies within this fraction of the grid
# spacing outside the window. Times accumulated as k*dt or read back from a
# file can miss 2.1 s by a few ulp (2.0999999999); a thousandth of a step
# absorbs that while staying far from the neighbouring sample.
_GRID_TOLERANCE = 1e-3


def _validated_series(t, energy) -> tuple[np.ndarray, np.ndarray]:
    """Return ``t`` and ``energy`` as float arrays, or raise ValueError."""
    t = np.asarray(t, dtype=float)
    energy = np.asarray(energy, dtype=float)
    if t.ndim != 1 or energy.ndim != 1:
        raise ValueError(
            f"t and energy must be 1-D arrays, got shapes {t.shape} and "
            f"{energy.shape}"
        )
    if t.size != energy.size:
        raise ValueError(
            f"length mismatch: t has {t.size} samples but energy has "
            f"{energy.size}"
        )
    if t.size < 2:
        raise ValueError(f"need at least 2 samples, got {t.size}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t contains NaN or infinite values")
    if not np.all(np.isfinite(energy)):
        # A diverged simulation shows up here; silently propagating NaN into
        # the tables would hide it.
        raise ValueError("energy contains NaN or infinite values")
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        first_bad = int(np.argmax(steps <= 0.0))
        raise ValueError(
            "t must be strictly increasing; it is not between samples "
            f"{first_bad} (t={t[first_bad]!r}) and {first_bad + 1} "
            f"(t={t[first_bad + 1]!r})"
        )
    return t, energy


def _tolerance(t: np.ndarray) -> float:
    return _GRID_TOLERANCE * float(np.min(np.diff(t)))


def window_samples(t, t_start: float, t_end: float) -> slice:
    """Index range of the samples of ``t`` inside ``[t_start, t_end]``.

    Both ends are included, with a tolerance of 1e-3 of the smallest grid
    spacing, so that a sample stored as 2.0999999999 counts as t = 2.1 s.

    Parameters
    ----------
    t : array_like, shape (N,)
        Strictly increasing times in s.
    t_start, t_end : float
        Window bounds in s.

    Returns
    -------
    slice
        ``t[result]`` are the samples inside the window (possibly none).
    """
    t = np.asarray(t, dtype=float)
    tolerance = _tolerance(t)
    # t is sorted, so the inside samples are one contiguous run.
    first = int(np.searchsorted(t, t_start - tolerance, side="left"))
    stop = int(np.searchsorted(t, t_end + tolerance, side="right"))
    return slice(first, max(first, stop))


def phase_indicators(t, energy, windows) -> list[dict]:
    """Compute E_max, Ē and Ê of the load kinetic energy for each phase.

    For phase α with window ``[t_i, t_f]`` and recorded samples
    ``t_1 … t_n`` inside it (both ends included):

    * ``E_max = max_j E(t_j)``
    * ``E_mean = Ē = 1/(t_f - t_i) · ∫_{t_i}^{t_f} E dt`` (trapezoidal rule, E linear between samples)
    * ``E_dev = Ê = (1/n) Σ_j |E(t_j) - Ē|``

    Parameters
    ----------
    t : array_like, shape (N,)
        Recorded times in s, strictly increasing (typically a uniform 1 ms
        grid).
    energy : array_like, shape (N,)
        Load kinetic energy in J at the times ``t``.
    windows : sequence of (str, float, float)
        ``(name, t_start, t_end)`` of each phase in s, in the order of the
        work cycle. Consecutive windows may share their boundary sample.

    Returns
    -------
    list of dict
        One dict per window with keys ``phase`` (1-based int), ``name``,
        ``t_start`` and ``t_end`` (s, as given), ``n_samples`` (int),
        ``E_max``, ``E_mean`` and ``E_dev`` (J).

    Raises
    ------
    ValueError
        If ``t`` and ``energy`` differ in length, are not 1-D, contain
        non-finite values or ``t`` is not strictly increasing; if there are no
        windows, a window is empty (``t_end <= t_start``), reaches outside the
        recorded data, holds fewer than two samples, or the windows are out of
        order or overlap.

    Notes
    -----
    A sample is taken as inside the window if it lies within 1e-3 of the
    smallest grid spacing of the window bounds, so that floating-point noise
    in the stored times (2.0999999999 for 2.1) does not drop the end samples.

    The mean is taken over the window itself, eq. (5): where a window end
    lies off the grid (by more than that tolerance), the piece between it and
    the first (last) sample inside is added with E interpolated linearly at
    the end, and the span is ``t_f - t_i``.  Where both ends lie on the grid
    the span is the samples' own ``t_n - t_1``, so a stored 2.0999999999 s
    changes nothing, and the mean of a constant is that constant either way.
    """
    t, energy = _validated_series(t, energy)
    windows = list(windows)
    if not windows:
        raise ValueError("windows is empty: give at least one (name, t_start, t_end)")

    tolerance = _tolerance(t)
    results: list[dict] = []
    previous_end = -np.inf
    for phase, window in enumerate(windows, start=1):
        name, t_start, t_end = _checked_window(phase, window, previous_end, t, tolerance)
        results.append(_window_indicators(phase, name, t_start, t_end, t, energy, tolerance))
        previous_end = t_end
    return results


def _window_indicators(phase: int, name, t_start: float, t_end: float, t: np.ndarray, energy: np.ndarray,
                       tolerance: float) -> dict:
    """The row of window number ``phase``, ``[t_start, t_end]`` (s): its samples of ``energy`` (J) at the
    times ``t``, E_max, Ē (:func:`_window_mean`) and Ê; at least two samples, else a ValueError."""
    inside = window_samples(t, t_start, t_end)
    t_phase = t[inside]
    e_phase = energy[inside]
    if t_phase.size < 2:
        raise ValueError(
            f"{_window_label(phase, name, t_start, t_end)} holds {t_phase.size} sample(s); at least 2 are "
            "needed for the integral mean"
        )
    e_mean = _window_mean(t, energy, t_phase, e_phase, t_start, t_end, tolerance)
    e_dev = float(np.mean(np.abs(e_phase - e_mean)))
    return {
        "phase": phase,
        "name": str(name),
        "t_start": t_start,
        "t_end": t_end,
        "n_samples": int(t_phase.size),
        "E_max": float(np.max(e_phase)),
        "E_mean": e_mean,
        "E_dev": e_dev,
    }


def _window_label(phase: int, name, t_start: float, t_end: float) -> str:
    """How an error names a window: its number, name and bounds (s)."""
    return f"window {phase} ({name!r}, {t_start} s to {t_end} s)"


def _checked_window(phase: int, window, previous_end: float, t: np.ndarray,
                    tolerance: float) -> tuple[object, float, float]:
    """``(name, t_start, t_end)`` of window number ``phase``: not empty, after the previous one (which ends
    at ``previous_end``, s) and within the recorded times ``t``, to ``tolerance`` (s); else a ValueError."""
    try:
        name, t_start, t_end = window
    except (TypeError, ValueError):
        raise ValueError(
            f"window {phase} must be a (name, t_start, t_end) tuple, got "
            f"{window!r}"
        ) from None
    t_start, t_end = float(t_start), float(t_end)
    label = _window_label(phase, name, t_start, t_end)

    if not t_end > t_start:
        raise ValueError(f"{label} is empty: t_end must be greater than t_start")
    if t_start < previous_end - tolerance:
        raise ValueError(
            f"{label} starts before the previous window ends at "
            f"{previous_end} s; windows must be in order and not overlap"
        )
    if t_start < t[0] - tolerance or t_end > t[-1] + tolerance:
        raise ValueError(
            f"{label} lies outside the recorded data, which spans "
            f"{t[0]} s to {t[-1]} s"
        )
    return name, t_start, t_end


def _window_mean(t: np.ndarray, energy: np.ndarray, t_phase: np.ndarray, e_phase: np.ndarray, t_start: float,
                 t_end: float, tolerance: float) -> float:
    """Ē = 1/(t_f - t_i) ∫ E dt (J) over the window ``[t_start, t_end]`` (s), eq. (5), from its samples
    ``t_phase``, ``e_phase`` (E linear between samples; an end off the grid by more than ``tolerance`` adds
    the piece between it and the nearest sample inside, E interpolated there from ``t``, ``energy``)."""
    # Trapezoidal rule written out, so the result does not depend on the
    # numpy version's name for it (trapz / trapezoid).
    integral = float(np.sum(0.5 * (e_phase[1:] + e_phase[:-1]) * np.diff(t_phase)))
    # A window end off the grid: the piece between it and the nearest sample inside, with E there
    # interpolated linearly between the samples around it (the trapezoidal rule's own assumption),
    # so that the mean is eq. (5)'s, over exactly [t_i, t_f].
    span = float(t_phase[-1] - t_phase[0])
    for edge, sample, e_sample in ((t_start, t_phase[0], e_phase[0]), (t_end, t_phase[-1], e_phase[-1])):
        gap = abs(float(sample) - edge)
        if gap > tolerance:
            e_edge = float(np.interp(edge, t, energy))
            integral += 0.5 * (e_edge + float(e_sample)) * gap
            span += gap
    return integral / span


def relative_deviation(x_variant, x_lumped):
    """Relative deviation of a load variant from the lumped mass, eq. (7).

    ``δX = (X_variant - X_lumped) / X_variant · 100 %``

    The compared variant's value, not the reference, is the denominator, as in
    the paper. So ``relative_deviation(2, 1) == 50`` and
    ``relative_deviation(1, 2) == -100``.

    Parameters
    ----------
    x_variant : float or array_like
        Indicator of the compared variant (sphere or box), any unit.
    x_lumped : float or array_like
        The same indicator of the lumped-mass reference, same unit.

    Returns
    -------
    float or numpy.ndarray
        δX in %; NaN where ``x_variant == 0`` (the deviation is undefined
        there, and one such phase should not abort a whole table). A float for
        scalar input, an array otherwise.
    """
    x_variant = np.asarray(x_variant, dtype=float)
    x_lumped = np.asarray(x_lumped, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.where(
            x_variant == 0.0,
            np.nan,
            (x_variant - x_lumped) / x_variant * 100.0,
        )
    return float(delta) if delta.ndim == 0 else delta


def compare_to_reference(
    indicators_by_variant: Mapping[str, Sequence[Mapping]],
    reference: str = "lumped",
) -> dict[str, list[dict]]:
    """Relative deviations of every variant from the reference, per phase.

    For each variant, phase and indicator X in {E_max, E_mean, E_dev},
    ``δX = (X_variant - X_reference) / X_variant · 100 %`` (eq. (7), see
    :func:`relative_deviation`).

    Parameters
    ----------
    indicators_by_variant : mapping of str to list of dict
        Variant name -> the output of :func:`phase_indicators` for that
        variant. All variants must have the same phases, in the same order.
    reference : str, optional
        The reference variant, by default ``"lumped"``.

    Returns
    -------
    dict of str to list of dict
        Variant name -> one dict per phase: a copy of the input dict (phase,
        name, E_max, ...) with ``delta_E_max``, ``delta_E_mean`` and
        ``delta_E_dev`` added, in %. They are None for the reference variant
        and NaN where the variant's indicator is zero.

    Raises
    ------
    ValueError
        If the reference variant is missing, or a variant's phases do not
        match the reference's.
    """
    if reference not in indicators_by_variant:
        raise ValueError(
            f"reference variant {reference!r} is missing; variants given: "
            f"{sorted(indicators_by_variant)}"
        )
    reference_phases = list(indicators_by_variant[reference])
    reference_keys = [(row["phase"], row["name"]) for row in reference_phases]

    compared: dict[str, list[dict]] = {}
    for variant, phases in indicators_by_variant.items():
        phases = list(phases)
        keys = [(row["phase"], row["name"]) for row in phases]
        if keys != reference_keys:
            # Comparing phase 3 of one run with phase 4 of another would give
            # plausible-looking but meaningless percentages.
            raise ValueError(
                f"variant {variant!r} has phases {keys}, but the reference "
                f"{reference!r} has {reference_keys}"
            )
        rows = []
        for row, ref_row in zip(phases, reference_phases):
            out = dict(row)
            for key in INDICATOR_KEYS:
                out[f"delta_{key}"] = (
                    None
                    if variant == reference
                    else relative_deviation(row[key], ref_row[key])
                )
            rows.append(out)
        compared[variant] = rows
    return compared
