"""`cranegen animate`, `view` and `plot` end to end, and the animation in a real browser.

The report's three 1000 kg runs are simulated once for the module.  The
browser test drives Debian's headless Chromium (``/usr/bin/chromium``, or
``$CRANEGEN_CHROMIUM``) with Playwright and is skipped, saying why, where
either is missing.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from cranegen.cli import main

pytestmark = pytest.mark.slow

MAX_BYTES = 8_000_000


#: the (Figure, file name) of every figure the module's runs drew (`simulate --plot`), read back by the tests
DRAWN = []


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from cranegen.study.view import figures

    root = tmp_path_factory.mktemp("see")
    folders = []
    draw = figures.runs_figure
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(figures, "runs_figure", lambda *a, **k: DRAWN.append(draw(*a, **k)) or DRAWN[-1])
        for v in ("lumped", "sphere", "box"):
            assert main(["simulate", v, "-q", "-o", str(root / f"{v}_1000kg")]
                        + (["--plot"] if v == "lumped" else [])) == 0
            folders.append(root / f"{v}_1000kg")
    return folders


def test_simulate_plot_draws_the_runs_signals(runs):
    """The figure `simulate --plot` saved, read back: each panel's lines are the run's recorded columns."""
    assert (runs[0] / "signals.png").is_file() and not (runs[1] / "signals.png").exists()
    ((fig, name),) = DRAWN
    assert name == "signals.png"
    with np.load(runs[0] / "timeseries.npz") as z:
        names, data = list(z["names"]), z["data"]
    t = data[:, 0]
    panels = {ax.get_ylabel(): ax for ax in fig.axes}
    assert list(panels) == ["E_load (kJ)", "sway angle (deg)", "rope tension (kN)", "support F_z (kN)",
                            "λ_d (kN·m | kN)"]
    for ylabel, columns in (("E_load (kJ)", ["E_load"]), ("rope tension (kN)", ["tension_rope"]),
                            ("λ_d (kN·m | kN)", ["lambda_d1", "lambda_d2", "lambda_d3", "lambda_d4"])):
        lines = panels[ylabel].get_lines()
        assert [line.get_label() for line in lines] == columns
        for line, column in zip(lines, columns):
            np.testing.assert_array_equal(line.get_xdata(), t)
            np.testing.assert_array_equal(line.get_ydata(), data[:, names.index(column)] / 1e3)
    sway = panels["sway angle (deg)"].get_lines()[0].get_ydata()
    assert np.all((sway >= 0) & (sway < 90)) and sway.max() > 0.1  # the load swings, hanging below the hook
    # at rest, at t = 0, the supports carry the weight of everything (the statics the run starts from)
    s = json.loads((runs[0] / "summary.json").read_text())
    weight = s["parameters"]["gravity"] * sum(v for k, v in s["parameters"].items() if k.endswith("_mass"))
    supports = [line.get_ydata()[0] for line in panels["support F_z (kN)"].get_lines()]
    from cranegen.model.drawing import drawing

    assert len(supports) == len(drawing(None, "lumped")["supports"])
    assert sum(supports) * 1e3 == pytest.approx(weight, rel=1e-6)


@pytest.fixture(scope="module")
def animation(runs, tmp_path_factory):
    out = tmp_path_factory.mktemp("html") / "three.html"
    assert main(["animate", *map(str, runs), "-o", str(out), "-q"]) == 0
    return out


def _one_line_error(capsys, argv, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("cranegen: error:"), err
    for n in needles:
        assert n in err, err


def test_summary_says_which_model_made_the_run_and_the_series_has_a_phase(runs):
    from cranegen.generated import box

    s = json.loads((runs[2] / "summary.json").read_text())
    assert s["model"] == {"name": "paper-crane-calibrated", "fingerprint": box.MODEL_FINGERPRINT}
    assert s["cranegen_version"] and s["parameters"]["box_size_x"] == 1.2
    with np.load(runs[2] / "timeseries.npz") as z:
        names, data = list(z["names"]), z["data"]
    phase = data[:, names.index("phase")]
    t = data[:, 0]
    for k, (name, (a, b)) in enumerate(((n, s["scenario"]["cycle"][n]) for n in
                                        ("lifting", "telescoping", "lowering", "rotation", "swinging")), 1):
        inside = (t > a + 1e-6) & (t < b - 1e-6)
        assert np.all(phase[inside] == k), name
    windows = [s["scenario"]["cycle"][n] for n in ("lifting", "telescoping", "lowering", "rotation", "swinging")]
    for (_a, b), (c, _d) in zip(windows, windows[1:]):  # between two phases (a gap, where a scenario has one): 0
        assert np.all(phase[(t > b + 1e-6) & (t < c - 1e-6)] == 0)


def test_animation_of_the_three_runs_is_one_offline_file_under_8_MB(animation):
    size = animation.stat().st_size
    assert size <= MAX_BYTES, size
    html = animation.read_text()
    scripts = re.findall(r"<script\b[^>]*>", html)
    assert all("src=" not in s for s in scripts), scripts  # the library is inside the page, not fetched
    # the library's own source names URLs (SVG namespaces, map tiles it never loads here); the page around it none
    library = max(re.findall(r"<script[^>]*>(.*?)</script>", html, flags=re.S), key=len)
    assert "http" not in html.replace(library, "")


def test_animate_and_plot_refuse_bad_input_in_one_line(capsys, runs, tmp_path):
    _one_line_error(capsys, ["animate", str(tmp_path / "none"), "-o", str(tmp_path / "a.html")], "does not exist")
    _one_line_error(capsys, ["animate", str(runs[0]), "-o", str(tmp_path / "a.png")], "ending .html")
    other = tmp_path / "other"
    shutil.copytree(runs[0], other)
    s = json.loads((other / "summary.json").read_text())
    s["model"] = {"name": "my-crane", "fingerprint": "0" * 64}
    (other / "summary.json").write_text(json.dumps(s))
    _one_line_error(capsys, ["animate", str(other), "-o", str(tmp_path / "a.html")], "my-crane", "--model")
    _one_line_error(capsys, ["plot", str(runs[0]), "--signal", "E_lod"], "did you mean E_load")


def test_plot_writes_the_default_panels_and_named_signals(runs, tmp_path):
    assert main(["plot", *map(str, runs), "-o", str(tmp_path), "-q"]) == 0
    assert main(["plot", str(runs[2]), "--signal", "tension_sling1", "-o", str(tmp_path), "-q"]) == 0
    from matplotlib.image import imread

    for name in ("signals.png", "signal_tension_sling1.png"):
        img = imread(tmp_path / name)
        assert img.shape[0] > 400 and img[..., :3].std() > 0.05, name


# a minutes-long cross-check under load: `make audit` (CI runs it too), so `make test` stays within 3 min
@pytest.mark.audit
def test_view_of_the_shipped_model_draws_every_variant(tmp_path, view_figures):
    from conftest import check_view_figure

    out = tmp_path / "view.html"
    assert main(["view", "paper-crane", "-o", str(out), "-q"]) == 0
    assert out.with_suffix(".png").is_file()
    ((tracks, fig),) = view_figures
    assert [t.drawing["variant"] for t in tracks] == ["lumped", "sphere", "box"]
    check_view_figure(tracks, fig)
    html = out.read_text()
    for body in ("boom1", "cyl2_rod", "telescope"):
        assert f"paper-crane" in html and body in html


def _chromium() -> str | None:
    path = os.environ.get("CRANEGEN_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    return path if path and Path(path).exists() else None


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (the test extra)")
    path = _chromium()
    if path is None:
        pytest.skip("no Chromium here (Debian: apt-get install -y chromium); the browser test did not run")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=path, args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                                                           "--ignore-gpu-blocklist"])
        yield b
        b.close()


def _scene_pixels(page) -> np.ndarray:
    from io import BytesIO

    from matplotlib.image import imread

    box = page.locator(".js-plotly-plot").first.bounding_box()  # the scene: the plot less the player below it
    png = page.screenshot(clip={"x": box["x"], "y": box["y"] + 80, "width": box["width"], "height": box["height"] - 200})
    return imread(BytesIO(png), format="png")[..., :3]


def test_animation_plays_in_headless_chromium(browser, animation):
    from cranegen.model.drawing import drawing

    page = browser.new_page(viewport={"width": 1100, "height": 760})
    errors, requests = [], []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: requests.append(r.url))
    page.goto(animation.as_uri())
    page.wait_for_function("() => { const g = document.querySelector('.js-plotly-plot');"
                           " return g && g._fullLayout && document.querySelector('.gl-container canvas'); }",
                           timeout=120_000)
    page.wait_for_timeout(1000)
    first = _scene_pixels(page)
    assert first.std() > 0.02  # not a blank canvas
    # moving the slider: a click at 80 % of its rail jumps to that frame
    rail = page.locator(".slider-rail-rect").first.bounding_box()
    page.mouse.click(rail["x"] + 0.8 * rail["width"], rail["y"] + rail["height"] / 2)
    page.wait_for_function("() => document.querySelector('.js-plotly-plot')._fullLayout.sliders[0].active > 100",
                           timeout=60_000)
    page.wait_for_timeout(1500)
    later = _scene_pixels(page)
    assert np.abs(later - first).max() > 0.2 and (np.abs(later - first).sum(axis=-1) > 0.1).mean() > 0.002
    title = page.evaluate("() => document.querySelector('.js-plotly-plot')._fullLayout.title.text")
    assert "phase: " in title and "t = " in title and "phase: lifting" not in title
    drawn = page.evaluate("() => document.querySelector('.js-plotly-plot').data"
                          ".filter(d => d.meta && d.meta.role === 'bodies').map(d => [d.meta.track, d.meta.bodies])")
    # the three runs' machines coincide: drawn once (track "machine"), each run's load under its own track
    machine = sorted(n for t, names in drawn if t == "machine" for n in names)
    for track, variant in zip(("lumped 1000 kg", "sphere 1000 kg", "box 1000 kg"), ("lumped", "sphere", "box")):
        expected = sorted(b["name"] for b in drawing(None, variant)["bodies"] if b["shape"] is not None)
        own = sorted(n for t, names in drawn if t == track for n in names)
        assert own == ["load"] and sorted(machine + own) == expected
    assert errors == []
    assert requests == [animation.as_uri()]
    page.close()


def test_report_runs_the_masses_and_variants_asked_and_refuses_a_scenario_mass_it_would_not_run(capsys, tmp_path):
    sc = tmp_path / "heavy.toml"
    sc.write_text("[load]\nmass_kg = 1500.0\n")
    _one_line_error(capsys, ["report", "--scenario", str(sc), "-o", str(tmp_path / "r")], "mass_kg = 1500",
                    "--masses 1500")
    _one_line_error(capsys, ["report", "--variants", "boxx", "-o", str(tmp_path / "r")], "did you mean 'box'")
    out = tmp_path / "r"
    capsys.readouterr()
    assert main(["report", "--scenario", str(sc), "--masses", "1500", "--variants", "lumped", "-o", str(out),
                 "--workers", "1"]) == 0
    said = capsys.readouterr().out
    lines = said.splitlines()
    assert lines[0] == "report: loading the built-in crane"  # at once, before the model is read
    assert lines[1].startswith("report: 1 runs (lumped × 1500 kg) on 1 worker")  # before the first run
    assert "run 1/1: lumped 1500 kg done" in lines[2]
    assert f"summary  {out / 'summary.json'}" in said and "figures  " in said and "tables   " in said
    s = json.loads((out / "summary.json").read_text())
    assert s["masses_kg"] == [1500.0] and s["variants"] == ["lumped"]
    run = json.loads((out / "runs" / "lumped_1500kg" / "summary.json").read_text())
    assert run["mass_kg"] == 1500.0 and run["parameters"]["load_mass"] == 1500.0


def test_default_output_folder_names_the_model(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "lumped", "--mass", "800", "-q"]) == 0
    s = json.loads((tmp_path / "results" / "paper-crane-calibrated" / "lumped_800kg" / "summary.json").read_text())
    assert s["model"]["name"] == "paper-crane-calibrated" and s["mass_kg"] == 800.0


def test_keep_and_no_timeseries_write_less(capsys, tmp_path):
    assert main(["simulate", "lumped", "-q", "--keep", "npz", "-o", str(tmp_path / "npz")]) == 0
    assert sorted(p.name for p in (tmp_path / "npz").iterdir()) == ["summary.json", "timeseries.npz"]
    with np.load(tmp_path / "npz" / "timeseries.npz") as z:  # the only copy: compressed
        assert z["data"].shape[0] > 16_000
    assert main(["simulate", "lumped", "-q", "--no-timeseries", "-o", str(tmp_path / "none")]) == 0
    assert [p.name for p in (tmp_path / "none").iterdir()] == ["summary.json"]
    _one_line_error(capsys, ["simulate", "lumped", "--plot", "--no-timeseries", "-o", str(tmp_path / "x")],
                    "--keep npz")
