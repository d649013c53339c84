"""Analytic checks of the per-phase kinetic-energy indicators (docs/spec.md §8)."""

import math

import numpy as np
import pytest

from cranegen.study.cycle.indicators import (
    compare_to_reference,
    phase_indicators,
    relative_deviation,
    window_samples,
)

DT = 1e-3


def grid(t_end, dt=DT):
    """A uniform grid 0, dt, ..., t_end built as k*dt, like a recorded run."""
    return np.arange(round(t_end / dt) + 1) * dt


def only_phase(t, energy, t_start, t_end):
    (result,) = phase_indicators(t, energy, [("phase", t_start, t_end)])
    return result


# --- the indicators on curves with known answers ---------------------------


def test_constant_energy_has_mean_equal_to_the_constant_and_no_deviation():
    t = grid(3.0)
    energy = np.full_like(t, 1234.5)
    result = only_phase(t, energy, 0.5, 2.5)
    assert result["E_mean"] == pytest.approx(1234.5, rel=1e-12)
    assert result["E_max"] == pytest.approx(1234.5, rel=1e-12)
    assert result["E_dev"] == pytest.approx(0.0, abs=1e-9)


def test_linear_ramp_gives_half_the_peak_as_mean_and_a_quarter_as_deviation():
    # E = a t on [0, T]: mean aT/2 (exact under the trapezoidal rule),
    # max aT, and (1/T)∫|at - aT/2| dt = aT/4.
    a, T = 800.0, 2.0
    t = grid(T)
    result = only_phase(t, a * t, 0.0, T)
    assert result["E_mean"] == pytest.approx(a * T / 2, rel=1e-12)
    assert result["E_max"] == pytest.approx(a * T, rel=1e-12)
    assert result["E_dev"] == pytest.approx(a * T / 4, rel=1e-3)
    assert result["n_samples"] == 2001


def test_sin_squared_has_mean_half_amplitude_and_deviation_amplitude_over_pi():
    # E = A sin²(ωt) over whole periods: mean A/2; |E - A/2| = (A/2)|cos 2ωt|
    # whose mean is (A/2)(2/π) = A/π.
    amplitude, period = 2500.0, 1.6
    t = grid(4 * period)
    energy = amplitude * np.sin(np.pi * t / period) ** 2
    result = only_phase(t, energy, 0.0, 4 * period)
    assert result["E_mean"] == pytest.approx(amplitude / 2, rel=1e-9)
    assert result["E_dev"] == pytest.approx(amplitude / np.pi, rel=1e-3)
    assert result["E_max"] == pytest.approx(amplitude, rel=1e-6)


def test_mean_is_the_trapezoidal_integral_mean_not_the_sample_average():
    # ∫ over [0, 2] of the piecewise-linear curve through (0,0),(1,0),(2,3)
    # is 1.5, so Ē = 0.75, while the plain sample average would be 1.
    t = np.array([0.0, 1.0, 2.0])
    energy = np.array([0.0, 0.0, 3.0])
    result = only_phase(t, energy, 0.0, 2.0)
    assert result["E_mean"] == pytest.approx(0.75)
    # Ê = (|0-0.75| + |0-0.75| + |3-0.75|)/3 = 1.25
    assert result["E_dev"] == pytest.approx(1.25)


def test_mean_over_a_window_off_the_grid_is_the_integral_over_the_window_itself():
    # E = a t is linear, so the trapezoidal rule with E interpolated at the ends is exact:
    # Ē over [t_i, t_f] = a (t_i + t_f)/2 for window ends between samples (eq. (5) over the window).
    # Over the samples' own span [0.501, 1.999] it would be a·1.25 too, but with E = a t², the
    # span matters: compare with the exact (1/T)∫ a t² dt to the trapezoidal rule's O(dt²).
    a = 800.0
    t = grid(3.0)
    result = only_phase(t, a * t, 0.5004, 1.9993)
    assert result["E_mean"] == pytest.approx(a * (0.5004 + 1.9993) / 2, rel=1e-12)
    t_i, t_f = 0.2507, 2.7431
    result = only_phase(t, a * t**2, t_i, t_f)
    exact = a * (t_f**3 - t_i**3) / 3 / (t_f - t_i)
    assert result["E_mean"] == pytest.approx(exact, rel=1e-6)
    span_of_samples = a * (2.743**3 - 0.251**3) / 3 / (2.743 - 0.251)
    assert abs(span_of_samples / exact - 1) > 1e-5  # the samples' span (the old reading) misses by 4.8e-5


def test_peak_outside_the_window_does_not_count():
    t = grid(2.0)
    energy = np.where(t > 1.5, 999.0, 10.0)
    result = only_phase(t, energy, 0.0, 1.5)
    assert result["E_max"] == 10.0


def test_each_phase_sees_only_its_own_samples():
    t = grid(3.0)
    energy = np.where(t < 1.0, 100.0, 0.0) + np.where(t > 2.0, 300.0, 0.0)
    windows = [("a", 0.0, 0.9), ("b", 1.1, 1.9), ("c", 2.1, 3.0)]
    results = phase_indicators(t, energy, windows)
    assert [r["E_mean"] for r in results] == pytest.approx([100.0, 0.0, 300.0])
    assert [r["phase"] for r in results] == [1, 2, 3]
    assert [r["name"] for r in results] == ["a", "b", "c"]
    assert [(r["t_start"], r["t_end"]) for r in results] == [(0.0, 0.9), (1.1, 1.9), (2.1, 3.0)]


# --- sample selection on floating-point grids ------------------------------


@pytest.mark.parametrize("noise", [-1e-10, 1e-10, -4e-16, 4e-16])
def test_boundary_sample_off_by_rounding_belongs_to_both_phases(noise):
    t = grid(4.6)
    t[2100] = 2.1 + noise  # e.g. 2.0999999999 as read back from a file
    energy = np.zeros_like(t)
    energy[2100] = 500.0  # the peak sits exactly on the shared boundary
    first, second = phase_indicators(t, energy, [("lifting", 0.0, 2.1), ("telescoping", 2.1, 4.6)])
    assert first["n_samples"] == 2101
    assert first["E_max"] == 500.0
    # The boundary sample belongs to both phases, so phase 2 also starts on it.
    assert second["n_samples"] == 2501
    assert second["E_max"] == 500.0


def test_default_windows_on_a_cumulative_grid_take_every_boundary_sample():
    # Times accumulated by repeated addition drift by many ulp from k*dt.
    t = np.cumsum(np.full(24801, DT)) - DT
    energy = np.ones_like(t)
    windows = [("lifting", 0.0, 2.1), ("telescoping", 2.1, 4.6), ("lowering", 4.6, 8.5),
               ("rotation", 8.5, 16.8), ("swinging", 16.8, 24.8)]
    counts = [r["n_samples"] for r in phase_indicators(t, energy, windows)]
    assert counts == [2101, 2501, 3901, 8301, 8001]


def test_window_samples_is_contiguous_and_inclusive():
    t = grid(1.0)
    part = window_samples(t, 0.25, 0.5)
    assert t[part][0] == pytest.approx(0.25)
    assert t[part][-1] == pytest.approx(0.5)
    assert t[part].size == 251


# --- bad input --------------------------------------------------------------


@pytest.mark.parametrize(
    "windows, message",
    [
        ([], "windows is empty"),
        ([("p", 1.0, 1.0)], "is empty"),
        ([("p", 1.5, 1.0)], "is empty"),
        ([("p", 0.5, 2.5)], "outside the recorded data"),
        ([("p", -0.1, 1.0)], "outside the recorded data"),
        ([("p", 1.0, 1.0005)], "at least 2"),
        ([("a", 0.0, 1.0), ("b", 0.5, 1.5)], "in order"),
        ([("a", 0.0)], "tuple"),
    ],
)
def test_bad_windows_raise(windows, message):
    t = grid(2.0)
    with pytest.raises(ValueError, match=message):
        phase_indicators(t, np.ones_like(t), windows)


def test_length_mismatch_raises():
    t = grid(1.0)
    with pytest.raises(ValueError, match="length mismatch"):
        phase_indicators(t, np.ones(t.size - 1), [("p", 0.0, 1.0)])


@pytest.mark.parametrize("t", [np.array([0.0, 0.2, 0.1, 0.3]), np.array([0.0, 0.1, 0.1, 0.3])])
def test_non_monotonic_time_raises(t):
    with pytest.raises(ValueError, match="strictly increasing"):
        phase_indicators(t, np.ones_like(t), [("p", 0.0, 0.3)])


def test_non_finite_energy_raises():
    t = grid(1.0)
    energy = np.ones_like(t)
    energy[10] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        phase_indicators(t, energy, [("p", 0.0, 1.0)])


# --- eq. (7) ------------------------------------------------------------------


def test_relative_deviation_divides_by_the_compared_variant():
    assert relative_deviation(2.0, 1.0) == pytest.approx(50.0)
    assert relative_deviation(1.0, 2.0) == pytest.approx(-100.0)
    assert relative_deviation(1.702, 1.661) == pytest.approx(2.4089, abs=1e-4)
    assert relative_deviation(3.0, 3.0) == 0.0


def test_relative_deviation_is_nan_for_a_zero_variant_value():
    assert math.isnan(relative_deviation(0.0, 1.0))
    assert math.isnan(relative_deviation(0, 0))


def test_relative_deviation_works_elementwise():
    result = relative_deviation(np.array([2.0, 0.0, 4.0]), np.array([1.0, 1.0, 5.0]))
    assert result[0] == pytest.approx(50.0)
    assert math.isnan(result[1])
    assert result[2] == pytest.approx(-25.0)


def test_compare_to_reference_applies_eq7_per_phase_and_indicator():
    t = grid(2.0)
    windows = [("a", 0.0, 1.0), ("b", 1.0, 2.0)]
    lumped = phase_indicators(t, 100.0 * t, windows)
    sphere = phase_indicators(t, 125.0 * t, windows)  # everything 1.25 times
    compared = compare_to_reference({"lumped": lumped, "sphere": sphere})

    for row in compared["lumped"]:
        assert row["delta_E_max"] is None
        assert row["delta_E_mean"] is None
        assert row["delta_E_dev"] is None
    for row, source in zip(compared["sphere"], sphere):
        # (1.25 - 1)/1.25 = 20 % for every indicator of a scaled curve
        assert row["delta_E_max"] == pytest.approx(20.0)
        assert row["delta_E_mean"] == pytest.approx(20.0)
        assert row["delta_E_dev"] == pytest.approx(20.0)
        assert row["E_mean"] == source["E_mean"]  # the indicators are kept
    # The input lists are not modified.
    assert "delta_E_max" not in sphere[0]


def test_compare_to_reference_needs_the_reference_and_matching_phases():
    t = grid(2.0)
    one = phase_indicators(t, t, [("a", 0.0, 1.0), ("b", 1.0, 2.0)])
    other = phase_indicators(t, t, [("a", 0.0, 1.0)])
    with pytest.raises(ValueError, match="reference variant 'lumped' is missing"):
        compare_to_reference({"sphere": one})
    with pytest.raises(ValueError, match="has phases"):
        compare_to_reference({"lumped": one, "box": other})
    compared = compare_to_reference({"box": one, "sphere": one}, reference="box")
    assert compared["box"][0]["delta_E_max"] is None
    assert compared["sphere"][0]["delta_E_max"] == 0.0
