"""Each figure function writes a PNG with a real picture in it and leaves no figure open."""

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np
import pytest

from cranegen.study.cycle.machine import builtin_machine
from cranegen.study.paper import figures as plots
from cranegen.study.cycle.indicators import phase_indicators

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
WINDOWS = [("lifting", 0.0, 0.2), ("telescoping", 0.2, 0.4), ("lowering", 0.4, 0.6),
           ("rotation", 0.6, 0.8), ("swinging", 0.8, 1.0)]
T = np.linspace(0.0, 1.0, 201)
ENERGY = 1500.0 * np.sin(np.pi * T / 0.2) ** 2 + 100.0  # J


def image_problems(path) -> list[str]:
    """What makes the PNG at ``path`` not a drawn figure (empty list: it is one).

    The picture is decoded (``matplotlib.image.imread``), not just its header:
    a real figure is hundreds of pixels each way, has many distinct colours
    (anti-aliased curves and text), dark ink — curves, bars, labels — in the
    middle of the picture where the axes are, and some strongly coloured
    pixels (the variants' and phases' colours).  A blank canvas or an empty
    pair of axes fails.
    """
    img = mpimg.imread(path)
    problems = []
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        return [f"not an RGB(A) image: shape {img.shape}"]
    height, width = img.shape[:2]
    if not (width > 300 and height > 200):
        problems.append(f"{width}×{height} px is too small for a figure")
    rgb = np.round(img[..., :3] * 255).astype(np.uint8)
    colours = len(np.unique(rgb.reshape(-1, 3), axis=0))
    if colours < 50:
        problems.append(f"only {colours} distinct colours")
    luminance = rgb.mean(axis=2) / 255.0
    middle = luminance[int(0.2 * height):int(0.8 * height), int(0.2 * width):int(0.8 * width)]
    ink = float((middle < 0.5).mean())
    if ink < 2e-3:
        problems.append(f"nothing drawn in the plot area: {ink:.2%} dark pixels in its middle")
    chroma = rgb.max(axis=2).astype(int) - rgb.min(axis=2)
    coloured = float((chroma > 40).mean())
    if coloured < 1e-3:
        problems.append(f"no colour: {coloured:.3%} strongly coloured pixels")
    return problems


def assert_png(path, returned):
    assert returned == path
    assert path.read_bytes().startswith(PNG_SIGNATURE)
    problems = image_problems(path)
    assert not problems, f"{path.name}: " + "; ".join(problems)
    assert plt.get_fignums() == [], "the figure was not closed"


@pytest.mark.parametrize("axes", [False, True], ids=["blank canvas", "empty axes"])
def test_image_check_rejects_an_empty_figure(tmp_path, axes):
    fig = plt.figure(figsize=(10, 4.8))
    if axes:
        fig.add_subplot().set(xlabel="t (s)", ylabel="E (kJ)", title="nothing plotted")
    fig.savefig(tmp_path / "empty.png", dpi=plots.DPI)
    plt.close(fig)
    problems = image_problems(tmp_path / "empty.png")
    assert any("nothing drawn" in p for p in problems), problems
    assert any("no colour" in p for p in problems), problems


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
    assert_png(path, plots.plot_kinetic_energy(T, energies, WINDOWS, path, title="Load, 1000 kg", machine=builtin_machine()))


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
    assert_png(path, plots.plot_per_phase(records(), quantity, path, f"{quantity} per phase", machine=builtin_machine()))


def test_plot_per_phase_rejects_unknown_quantity(tmp_path):
    with pytest.raises(ValueError, match="quantity"):
        plots.plot_per_phase(records(), "E_min", tmp_path / "x.png", "x", machine=builtin_machine())


def test_bad_input_raises_and_leaves_no_figure_open(tmp_path):
    with pytest.raises(ValueError, match="shape"):
        energies = {"lumped": ENERGY, "box": ENERGY[:-1]}
        plots.plot_kinetic_energy(T, energies, WINDOWS, tmp_path / "x.png", machine=builtin_machine())
    assert plt.get_fignums() == []
    assert not (tmp_path / "x.png").exists()
