"""Each figure function writes a PNG and leaves no figure open."""

import struct

import matplotlib.pyplot as plt
import numpy as np
import pytest

from cranegen.study import plots
from cranegen.study.indicators import phase_indicators

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
WINDOWS = [("lifting", 0.0, 0.2), ("telescoping", 0.2, 0.4), ("lowering", 0.4, 0.6),
           ("rotation", 0.6, 0.8), ("swinging", 0.8, 1.0)]
T = np.linspace(0.0, 1.0, 201)
ENERGY = 1500.0 * np.sin(np.pi * T / 0.2) ** 2 + 100.0  # J


def assert_png(path, returned):
    assert returned == path
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE)
    # IHDR holds the pixel size; a real figure is hundreds of pixels wide.
    width, height = struct.unpack(">II", data[16:24])
    assert width > 300 and height > 200
    assert plt.get_fignums() == [], "the figure was not closed"


def records():
    rows = []
    for mass in (1000.0, 2000.0):
        for scale, variant in ((1.0, "lumped"), (1.03, "sphere"), (0.97, "box")):
            for row in phase_indicators(T, scale * mass / 1000.0 * ENERGY, WINDOWS):
                rows.append({"mass_kg": mass, "variant": variant, **row})
    return rows


def test_plot_drives(tmp_path):
    path = tmp_path / "drives.png"
    drives = {
        "d1": (90.0 * (1.0 - T), "deg", "column angle ψ1"),
        "d2": (0.38 + 0.3 * T, "m", "cylinder 1 stroke z6"),
        "d3": (1.12 - 0.7 * T, "m", "cylinder 2 stroke z8"),
        "d4": (1.42 - 0.5 * T, "m", "telescope z4"),
    }
    assert_png(path, plots.plot_drives(T, drives, WINDOWS, path))


def test_plot_kinetic_energy(tmp_path):
    path = tmp_path / "sub" / "energy.png"  # missing folders are created
    energies = {"lumped": ENERGY, "sphere": 1.02 * ENERGY, "box": 0.98 * ENERGY}
    assert_png(path, plots.plot_kinetic_energy(T, energies, WINDOWS, path, title="Load, 1000 kg"))


def test_plot_mean_illustration(tmp_path):
    path = tmp_path / "mean.png"
    indicators = phase_indicators(T, ENERGY, WINDOWS)
    assert_png(path, plots.plot_mean_illustration(T, ENERGY, WINDOWS, indicators, path))


def test_plot_deviation_illustration(tmp_path):
    path = tmp_path / "deviation.png"
    indicators = phase_indicators(T, ENERGY, WINDOWS)
    assert_png(path, plots.plot_deviation_illustration(T, ENERGY, WINDOWS, indicators, path))


@pytest.mark.parametrize("quantity", ["E_mean", "E_dev", "E_max"])
def test_plot_per_phase(tmp_path, quantity):
    path = tmp_path / f"{quantity}.png"
    assert_png(path, plots.plot_per_phase(records(), quantity, path, f"{quantity} per phase"))


def test_plot_per_phase_rejects_unknown_quantity(tmp_path):
    with pytest.raises(ValueError, match="quantity"):
        plots.plot_per_phase(records(), "E_min", tmp_path / "x.png", "x")


def test_bad_input_raises_and_leaves_no_figure_open(tmp_path):
    with pytest.raises(ValueError, match="shape"):
        energies = {"lumped": ENERGY, "box": ENERGY[:-1]}
        plots.plot_kinetic_energy(T, energies, WINDOWS, tmp_path / "x.png")
    assert plt.get_fignums() == []
    assert not (tmp_path / "x.png").exists()
