"""The δ figure draws what Tables 2–4 hold: every rigid load's δ per phase and mass, the reference left out."""

from __future__ import annotations

import math

from cranegen.study.paper.delta_figures import INDICATORS, delta_bars, delta_figure, plot_delta


def _records():
    out = []
    for mass in (1000.0, 2000.0):
        for v, d in (("lumped", None), ("sphere", 1.0), ("box", 2.0)):
            for ph, name in ((1, "lifting"), (2, "telescoping")):
                delta = None if d is None else d * ph + mass / 1000
                out.append({"mass_kg": mass, "variant": v, "phase": ph, "name": name, "delta_E_max": delta,
                            "delta_E_mean": None if d is None else -delta, "delta_E_dev": delta})
    return out


def test_bars_are_the_tables_deltas_in_their_order(tmp_path):
    phases, groups, values = delta_bars(_records())
    assert phases == [(1, "lifting"), (2, "telescoping")]
    assert groups == [(1000.0, "sphere"), (1000.0, "box"), (2000.0, "sphere"), (2000.0, "box")]
    assert values["delta_E_max"][(2000.0, "box")] == [4.0, 6.0]
    assert values["delta_E_mean"][(1000.0, "sphere")] == [-2.0, -3.0]
    partial = [r for r in _records() if not (r["variant"] == "box" and r["phase"] == 2)]
    assert math.isnan(delta_bars(partial)[2]["delta_E_dev"][(1000.0, "box")][1])
    out = plot_delta(_records(), tmp_path / "fig9_delta.png", {"sphere": "sphere", "box": "box"})
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_figure_draws_each_groups_deltas_as_its_bars():
    """Read back from the Figure: a panel per indicator, a bar per (group, phase) at its δ, the legend's names."""
    import matplotlib.pyplot as plt

    phases, groups, values = delta_bars(_records())
    fig = delta_figure(_records(), {"sphere": "Sphere", "box": "Box"})
    try:
        assert len(fig.axes) == len(INDICATORS)
        for ax, (key, _title) in zip(fig.axes, INDICATORS):
            bars = ax.containers
            assert len(bars) == len(groups)
            for container, group in zip(bars, groups):
                assert [b.get_height() for b in container] == values[key][group]
                assert len(container) == len(phases)
            # the two masses of one load share its colour; the second mass is hatched
            colour = {g: bars[k][0].get_facecolor()[:3] for k, g in enumerate(groups)}
            assert colour[(1000.0, "box")] == colour[(2000.0, "box")] != colour[(1000.0, "sphere")]
            assert bars[groups.index((2000.0, "box"))][0].get_hatch() == "//"
        names = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert names == ["Sphere, 1000 kg", "Box, 1000 kg", "Sphere, 2000 kg", "Box, 2000 kg"]
        assert [t.get_text() for t in fig.axes[-1].get_xticklabels()] == ["1 lifting", "2 telescoping"]
    finally:
        plt.close(fig)


def test_figures_5_and_6_name_the_run_they_read(tmp_path, monkeypatch):
    import numpy as np
    from matplotlib.axes import Axes

    from cranegen.study.cycle.indicators import phase_indicators
    from cranegen.study.paper import figures as plots

    titles, original = [], Axes.set_title
    monkeypatch.setattr(Axes, "set_title", lambda self, text, *a, **k: (titles.append(text), original(self, text, *a, **k))[1])
    t = np.linspace(0.0, 2.0, 201)
    energy = 1e3 * np.sin(np.pi * t) ** 2
    windows = [("lifting", 0.0, 1.0), ("telescoping", 1.0, 2.0)]
    rows = phase_indicators(t, energy, windows)
    plots.plot_mean_illustration(t, energy, windows, rows, tmp_path / "fig5.png", case="lumped mass, 1000 kg")
    plots.plot_deviation_illustration(t, energy, windows, rows, tmp_path / "fig6.png", case="lumped mass, 1000 kg")
    assert len(titles) == 2 and all(title.endswith("\nlumped mass, 1000 kg") for title in titles)
