"""``cranegen compare``: Tables 2–4 between any runs, the reference named by the user.

Fast cases use small run folders written here (a ``summary.json`` each,
the keys ``cranegen simulate`` writes): δ by eq. (7) against the named
reference, per load-mass group; bad inputs end in exit 2 and one line.
The slow case runs ``cranegen report`` and checks that ``compare`` on its
six runs, reference ``lumped``, writes the report's Tables 2–4 byte for byte.
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cranegen import cli

REPO = Path(__file__).resolve().parents[2]
CYCLE = {"law": "harmonic", "lifting": [0.0, 1.649], "telescoping": [1.777, 3.487]}
STROKES = {"d2_cylinder1_m": [0.38, 0.68]}


def _run(folder: Path, variant: str, mass: float, values, cycle=CYCLE) -> Path:
    phases = [{"phase": k + 1, "name": name, "E_max": e, "E_mean": e / 2, "E_dev": e / 4}
              for k, (name, e) in enumerate(zip(("lifting", "telescoping"), values))]
    folder.mkdir(parents=True)
    summary = {"variant": variant, "mass_kg": mass, "complete": True, "failure": None, "phases": phases,
               "scenario": {"cycle": cycle, "strokes": STROKES}}
    (folder / "summary.json").write_text(json.dumps(summary))
    return folder


def _cli(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    return code, cap.out, cap.err


def test_deviations_against_the_named_reference(tmp_path, capsys):
    rigid = _run(tmp_path / "rigid", "box", 1000.0, [1000.0, 200.0])
    flex = _run(tmp_path / "flex", "box", 1000.0, [1100.0, 150.0])
    code, out, err = _cli(capsys, "compare", f"rigid={rigid}", f"flexible={flex}", "--reference", "rigid",
                          "--json", "-o", tmp_path / "tables")
    assert code == 0, err
    records = {(r["variant"], r["phase"]): r for r in json.loads(out)["records"]}
    # eq. (7): (X_run − X_ref)/X_run · 100 %, the compared run's value as the denominator
    assert records[("flexible", 1)]["delta_E_max"] == pytest.approx((1100 - 1000) / 1100 * 100, rel=1e-14)
    assert records[("flexible", 2)]["delta_E_dev"] == pytest.approx((37.5 - 50) / 37.5 * 100, rel=1e-14)
    assert records[("rigid", 1)]["delta_E_max"] is None
    md = (tmp_path / "tables" / "tables.md").read_text()
    assert "from 'rigid' of the same load mass" in md and "1.100 (9.09 %)" in md
    csv = (tmp_path / "tables" / "table2.csv").read_text().splitlines()
    assert "1000,flexible,1,1.1000,9.09" in csv and "1000,rigid,1,1.0000," in csv


def _bad(tmp_path):
    a = _run(tmp_path / "a", "lumped", 1000.0, [1.0, 2.0])
    other = copy.deepcopy(CYCLE)
    other["telescoping"] = [1.8, 3.5]
    b = _run(tmp_path / "b", "box", 1000.0, [1.0, 2.0], cycle=other)
    c = _run(tmp_path / "c", "box", 1000.0, [1.5, 2.0])
    (tmp_path / "empty").mkdir()
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "summary.json").write_text("{not json")
    return a, b, c


BAD = {
    "different cycles": (lambda a, b, c, t: [a, b, "--reference", "lumped"],
                         ["is of another cycle", "[cycle] differs", "--any-cycle"]),
    "no such reference": (lambda a, b, c, t: [a, c, "--reference", "sphere"],
                          ["no run 'sphere' at 1000 kg", "runs there: lumped, box"]),
    "two runs of one label": (lambda a, b, c, t: [a, c, f"box={a}", "--reference", "lumped"],
                              ["are both 'box' at 1000 kg", "LABEL=DIR"]),
    "not a run folder": (lambda a, b, c, t: [a, t / "empty", "--reference", "lumped"], ["no summary.json"]),
    "unreadable summary": (lambda a, b, c, t: [a, t / "broken", "--reference", "lumped"],
                           ["not a readable run summary"]),
    "empty label": (lambda a, b, c, t: [a, f"={c}", "--reference", "lumped"], ["empty label"]),
}


@pytest.mark.parametrize("args, fragments", list(BAD.values()), ids=list(BAD))
def test_bad_compare(tmp_path, capsys, args, fragments):
    a, b, c = _bad(tmp_path)
    code, _out, err = _cli(capsys, "compare", *args(a, b, c, tmp_path))
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for f in fragments:
        assert f in lines[0], lines[0]


def test_any_cycle_compares_anyway(tmp_path, capsys):
    a, b, _c = _bad(tmp_path)
    code, out, err = _cli(capsys, "compare", a, b, "--reference", "lumped", "--any-cycle")
    assert code == 0 and "Table 2." in out, err


@pytest.mark.slow
@pytest.mark.audit
def test_compare_on_the_reports_runs_is_the_report(tmp_path):
    env = dict(os.environ)
    report = tmp_path / "report"
    res = subprocess.run([sys.executable, "-m", "cranegen", "report", "-q", "-o", str(report)], capture_output=True,
                         text=True, env=env, cwd=REPO, timeout=1800)
    assert res.returncode == 0, res.stderr[-2000:]
    runs = sorted((report / "runs").iterdir())
    assert len(runs) == 6
    res = subprocess.run([sys.executable, "-m", "cranegen", "compare", *map(str, runs), "--reference", "lumped",
                          "-q", "-o", str(tmp_path / "compare")], capture_output=True, text=True, env=env, cwd=REPO)
    assert res.returncode == 0, res.stderr
    for name in ("table2.csv", "table3.csv", "table4.csv", "tables.md"):
        assert (tmp_path / "compare" / name).read_bytes() == (report / name).read_bytes(), name


# -- figures (-o DIR): drawn by the report's functions, checked on what they draw ---------------------------

def _run_with_series(folder: Path, variant: str, mass: float, amplitude: float) -> tuple[Path, np.ndarray]:
    """A run folder with indicators and a timeseries.npz whose E_load is a made-up curve (J)."""
    from cranegen.study.cycle.results import write_npz

    t = np.linspace(0.0, 3.5, 351)
    energy = amplitude * np.sin(np.pi * t / 3.5) ** 2
    _run(folder, variant, mass, [amplitude, amplitude / 3])
    write_npz(folder / "timeseries.npz", ["t", "E_load", "phase"], ["s", "J", "-"],
              np.column_stack([t, energy, np.zeros_like(t)]))
    return folder, energy


def test_compare_figures_show_the_runs_under_their_labels(tmp_path, capsys, monkeypatch):
    from cranegen.study.paper import figures as plots

    drawn = {}
    real_save = plots._save

    def capture(fig, path):
        # what each figure draws, read off its axes before it is written
        axes = fig.axes[0]
        drawn[Path(path).name] = {
            "lines": {ln.get_label(): ln.get_ydata() for ln in axes.get_lines() if not ln.get_label().startswith("_")},
            "bars": [[rect.get_height() for rect in c] for c in axes.containers],
            "legend": [t.get_text() for leg in fig.legends + [axes.get_legend()] if leg for t in leg.get_texts()],
        }
        return real_save(fig, path)

    monkeypatch.setattr(plots, "_save", capture)
    calm, e_calm = _run_with_series(tmp_path / "calm", "box", 1000.0, 800.0)
    windy, e_windy = _run_with_series(tmp_path / "windy", "box", 1000.0, 1000.0)
    heavy, _ = _run_with_series(tmp_path / "heavy", "box", 2000.0, 1500.0)
    heavy_windy = _run(tmp_path / "heavy_windy", "box", 2000.0, [1600.0, 400.0])  # no time series
    out = tmp_path / "figs"
    code, stdout, err = _cli(capsys, "compare", f"calm={calm}", f"windy={windy}", f"calm={heavy}",
                             f"windy={heavy_windy}", "--reference", "calm", "-o", out)
    assert code == 0, err
    for name in ("fig4_kinetic_energy_1000kg.png", "max_per_phase.png", "fig7_mean_per_phase.png",
                 "fig8_deviation_per_phase.png", "fig9_delta.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert (out / "table2.csv").is_file()  # beside the tables
    # a group with a run without time series has no Fig. 4, and the output says why
    assert not (out / "fig4_kinetic_energy_2000kg.png").exists()
    assert "no Fig. 4 at 2000 kg: run windy kept no time series" in stdout
    # Fig. 4: the curves are the runs' E_load in kJ, named by the user's labels
    lines = drawn["fig4_kinetic_energy_1000kg.png"]["lines"]
    assert set(lines) == {"calm", "windy"}
    assert np.array_equal(lines["calm"], e_calm / 1000.0) and np.array_equal(lines["windy"], e_windy / 1000.0)
    # the bars: E_max per phase (kJ) of (1000 kg: calm, windy), (2000 kg: calm, windy), as the summaries say
    bars = drawn["max_per_phase.png"]
    assert bars["bars"] == [[0.8, 800.0 / 3 / 1000], [1.0, 1000.0 / 3 / 1000], [1.5, 0.5], [1.6, 0.4]]
    assert {"calm", "windy", "1000 kg", "2000 kg"} <= set(bars["legend"])
    assert drawn["fig8_deviation_per_phase.png"]["bars"][1] == [pytest.approx(0.25), pytest.approx(1 / 12)]


def test_compare_delta_figure_draws_eq7(tmp_path, capsys, monkeypatch):
    from cranegen.study.paper import delta_figures

    seen = {}
    real = delta_figures.delta_bars

    def spy(records):
        seen["bars"] = real(records)
        return seen["bars"]

    monkeypatch.setattr(delta_figures, "delta_bars", spy)
    import matplotlib.figure

    real_savefig = matplotlib.figure.Figure.savefig

    def savefig(fig, *args, **kwargs):
        legend = fig.axes[0].get_legend()
        seen.setdefault("figures", []).append((fig.axes[0].get_title(),
                                               [t.get_text() for t in legend.get_texts()] if legend else []))
        return real_savefig(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    calm, _ = _run_with_series(tmp_path / "calm", "box", 1000.0, 800.0)
    windy, _ = _run_with_series(tmp_path / "windy", "box", 1000.0, 1000.0)
    code, _out, err = _cli(capsys, "compare", f"calm={calm}", f"windy={windy}", "--reference", "calm", "-o",
                           tmp_path / "figs")
    assert code == 0, err
    phases, groups, values = seen["bars"]
    assert phases == [(1, "lifting"), (2, "telescoping")] and groups == [(1000.0, "windy")]  # the reference: no bar
    assert values["delta_E_max"][(1000.0, "windy")] == pytest.approx([20.0, 20.0], rel=1e-14)  # (1000-800)/1000
    assert (tmp_path / "figs" / "fig9_delta.png").is_file()
    # the δ chart names the user's reference and labels
    (legend,) = [leg for title, leg in seen["figures"] if title == "Deviation δ from 'calm' of the same load mass, eq. (7)"]
    assert legend == ["windy, 1000 kg"]


@pytest.mark.parametrize("variants, expected", [(("box", "lumped", "sphere"), "lumped"), (("box", "sphere"), "box")])
def test_reference_defaults_to_the_lumped_mass_else_the_first_run(tmp_path, capsys, variants, expected):
    folders = [_run(tmp_path / v, v, 1000.0, [1000.0 + 100 * k, 200.0]) for k, v in enumerate(variants)]
    code, out, err = _cli(capsys, "compare", *folders, "--json")
    assert code == 0, err
    records = {(r["variant"], r["phase"]): r for r in json.loads(out)["records"]}
    assert records[(expected, 1)]["delta_E_max"] is None  # the reference: no deviation of its own
    ref = 1000.0 + 100 * variants.index(expected)
    for k, v in enumerate(variants):
        if v != expected:
            run = 1000.0 + 100 * k
            assert records[(v, 1)]["delta_E_max"] == pytest.approx((run - ref) / run * 100, rel=1e-14)
    code, out, err = _cli(capsys, "compare", *folders)
    assert code == 0 and f"reference: {expected!r}" in out, err
