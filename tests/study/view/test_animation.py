"""What ``cranegen animate`` draws, read back from the plotly figure: traces, their colours, the load paths.

Runs of one cycle whose machines coincide share one grey machine, each load
in its run's colour (the legend's), with the path of its centre; runs whose
machines differ each draw theirs in the run's colour.  No compiling: the
tracks are poses made here from the generated modules' initial guesses.
"""

from __future__ import annotations

import numpy as np
import pytest

from cranegen.model.drawing import drawing
from cranegen.study.view.animation import MACHINE_GREY, SAME_MACHINE_M, TRACK_COLOURS, Track, figure

FRAMES = 4


def _track(variant: str, slew: float = 0.0) -> Track:
    """``variant`` at its initial guess over FRAMES frames, its load moving 0.1 m along x per frame."""
    from cranegen.engine.variant import load_variant

    module = load_variant(variant)
    d = drawing(None, variant)
    q = np.tile(np.array(module.INITIAL_GUESS, dtype=float), (FRAMES, 1))
    q[:, module.COORDINATES.index("load_x")] += 0.1 * np.arange(FRAMES)
    q[:, module.COORDINATES.index("psi1")] += slew
    return Track(f"{variant} 1000 kg", d, q)


def _colour(trace) -> str:
    return trace.color if trace.type == "mesh3d" else (trace.line.color if trace.mode == "lines" else trace.marker.color)


def _by_role(fig, role):
    return [t for t in fig.data if t.meta and t.meta["role"] == role]


def _figure(tracks):
    return figure(tracks, np.arange(FRAMES) * 0.1, [f"frame {f}" for f in range(FRAMES)], "test")


def test_coinciding_machines_are_drawn_once_and_the_loads_in_their_colours():
    tracks = [_track("lumped"), _track("sphere"), _track("box")]
    fig = _figure(tracks)
    bodies = _by_role(fig, "bodies")
    machines = [t for t in bodies if t.meta["track"] == "machine"]
    assert len(machines) == 1 and _colour(machines[0]) == MACHINE_GREY and "boom1" in machines[0].meta["bodies"]
    for k, track in enumerate(tracks):
        loads = [t for t in bodies if t.meta["track"] == track.label]
        assert [t.meta["bodies"] for t in loads] == [["load"]]
        assert _colour(loads[0]) == TRACK_COLOURS[k]
        (rope,) = [t for t in _by_role(fig, "ropes") if t.meta["track"] == track.label]
        assert _colour(rope) == TRACK_COLOURS[k]
    # the legend: the machine in grey, then each run under its load's colour
    legend = [(t.name, _colour(t)) for t in fig.data if t.showlegend]
    assert legend == [("machine", MACHINE_GREY)] + [(t.label, TRACK_COLOURS[k]) for k, t in enumerate(tracks)]


@pytest.mark.parametrize("variant", ["lumped", "box"])
def test_each_load_leaves_the_path_of_its_centre(variant):
    from cranegen.engine.variant import load_variant

    module = load_variant(variant)
    tracks = [_track("sphere"), _track(variant)]
    fig = _figure(tracks)
    (path,) = [t for t in _by_role(fig, "path") if t.meta["track"] == tracks[1].label]
    assert _colour(path) == TRACK_COLOURS[1]
    centre = tracks[1].q[:, [module.COORDINATES.index(c) for c in ("load_x", "load_y", "load_z")]]
    drawn = np.column_stack([path.x, path.y, path.z])
    np.testing.assert_allclose(drawn, centre, rtol=0, atol=1e-5)  # float32 of metres
    assert np.allclose(np.diff(drawn[:, 0]), 0.1, atol=1e-5)
    # the path is drawn once: no frame moves it, every frame moves the machine and the loads
    index = list(fig.data).index(path)
    for frame in fig.frames:
        assert index not in frame.traces and 0 in frame.traces


def test_machines_that_differ_are_each_drawn_in_their_runs_colour():
    tracks = [_track("lumped"), _track("box", slew=20 * SAME_MACHINE_M)]  # the second slewed 0.2 rad: booms a metre apart
    fig = _figure(tracks)
    machines = [t for t in _by_role(fig, "bodies") if "boom1" in t.meta["bodies"]]
    assert [(t.meta["track"], _colour(t)) for t in machines] == [(t.label, TRACK_COLOURS[k])
                                                                 for k, t in enumerate(tracks)]
    legend = [(t.name, _colour(t)) for t in fig.data if t.showlegend]
    assert legend == [(t.label, TRACK_COLOURS[k]) for k, t in enumerate(tracks)]
