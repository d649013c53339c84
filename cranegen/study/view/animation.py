"""The crane in a browser: one self-contained HTML file, drawn with plotly.

Why plotly: it is a maintained Python package that ships its JavaScript
(plotly.js, WebGL 3-D scenes) inside the wheel, so ``include_plotlyjs=True``
writes the whole library into the page — the file opens offline, in any
browser, with nothing to fetch and no JavaScript of ours.  Its figures carry
frames, a slider and buttons as data: play, pause, speeds, the time slider and
a camera that orbits with the mouse come with it.  (meshcat needs a running
server for its viewer; pythreejs a Jupyter kernel.)

Each run is a *track* of the figure: every drawn body of its crane a
``Mesh3d`` (a point mass a marker), its ropes, its support legs and its named
points ``Scatter3d`` lines and markers, and the path of its load's centre over
the whole run (one line, drawn once), in the run's colour.  Runs whose
machines coincide (the load models of one cycle: their cranes differ by less
than :data:`SAME_MACHINE_M`) share one machine, drawn once in grey, so that
the legend's colours are the loads' — one machine over another would show
only the last one's colour.  A frame
holds the world coordinates of every vertex at one time; frames are taken at
``fps`` per simulated second (the recorded samples are 1 ms apart: the frames
are a decimation of them, each the last sample at or before the frame's
time), stored as float32 (0.1 µm at 10 m) so that plotly writes them as
base64 typed arrays.  The title of each frame names its time and phase.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .kinematics import body_poses, point_positions, transform_points
from .meshes import solid_mesh

#: one colour per overlaid run, in order (colour-blind safe: Okabe–Ito)
TRACK_COLOURS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
MACHINE_OPACITY, LOAD_OPACITY = 0.55, 0.7  # loads of overlaid runs show through each other
#: the colour of a machine the tracks share
MACHINE_GREY = "#9a9a9a"
#: two tracks' machines are drawn as one when none of their vertices is further apart than this in any
#: frame (m): under a pixel of a picture of the whole crane, where one drawn over the other hides it
SAME_MACHINE_M = 0.01
DEFAULT_FPS = 10.0
SPEEDS = (0.25, 0.5, 1.0, 2.0)


@dataclass
class Track:
    """One run (or one pose) to draw: its label, the model's drawing, and ``q`` at every frame ``(F, n)``."""

    label: str
    drawing: dict
    q: np.ndarray


def frame_times(t_end: float, fps: float) -> np.ndarray:
    """Frame times ``0, 1/fps, …`` up to and including ``t_end`` (s)."""
    n = int(np.floor(t_end * fps + 1e-9)) + 1
    times = np.arange(n) / fps
    return times if times[-1] >= t_end - 1e-12 else np.append(times, t_end)


def sample_at(t: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Rows of ``values`` at ``times``: the last recorded sample at or before each time (the last one after the end)."""
    index = np.clip(np.searchsorted(t, times + 1e-9, side="right") - 1, 0, len(t) - 1)
    return values[index]


def _lines(segments: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """``(3 S, 3)`` float32 points of ``S`` line segments for one frame, each followed by NaN (a gap in plotly)."""
    out = np.full((3 * len(segments), 3), np.nan, dtype=np.float32)
    for k, (a, b) in enumerate(segments):
        out[3 * k], out[3 * k + 1] = a, b
    return out


def _merged(parts: list[tuple[dict, np.ndarray, np.ndarray]], label: str, is_load: bool) -> dict:
    """One mesh element of several bodies: vertices stacked, triangles renumbered, a hover text per vertex."""
    xyz, triangles, hover, offset = [], [], [], 0
    for body, world, tri in parts:
        xyz.append(world)
        triangles.append(tri + offset)
        offset += world.shape[1]
        hover += [f"{label}: {body['name']} — {body['label']}"] * world.shape[1]
    return {"kind": "mesh", "load": is_load, "bodies": [b["name"] for b, _w, _t in parts],
            "xyz": np.concatenate(xyz, axis=1), "triangles": np.concatenate(triangles), "hover": hover}


def _track_geometry(track: Track) -> list[dict]:
    """Every drawn element of a track, with its world coordinates for every frame.

    The machine's solids are one mesh and the load's another (one trace each:
    every trace costs its own bytes in every frame); the hover text names the
    body of each vertex.
    """
    d = track.drawing
    poses = body_poses(d, track.q)
    points = point_positions(d, poses)
    elements, machine, load = [], [], []
    for body in d["bodies"]:
        shape = body["shape"]
        if shape is None:
            continue
        is_load = body["name"] == d["load_body"]
        mesh = solid_mesh(shape)
        if mesh is None:  # a point mass: a marker at its centre
            centre = np.asarray(shape["frame"], dtype=float)[:3, 3]
            elements.append({"kind": "point_mass", "body": body, "load": is_load,
                             "xyz": transform_points(poses[body["name"]], centre)})
        else:
            vertices, triangles = mesh
            (load if is_load else machine).append((body, transform_points(poses[body["name"]], vertices), triangles))
    for parts, is_load in ((machine, False), (load, True)):
        if parts:
            elements.insert(len(elements) if is_load else 0, _merged(parts, track.label, is_load))
    if d["ropes"]:
        elements.append({"kind": "lines", "name": "ropes", "width": 3,
                         "segments": [[(points[r["a"]][f], points[r["b"]][f]) for r in d["ropes"]]
                                      for f in range(len(track.q))]})
    if d["supports"]:
        legs = [transform_points(poses[s["body"]], np.array(s["leg"])) for s in d["supports"]]
        elements.append({"kind": "lines", "name": "supports", "width": 5,
                         "segments": [[(e[f, k], e[f, k + 1]) for e in legs for k in range(len(e[f]) - 1)]
                                      for f in range(len(track.q))]})
    names = [p["name"] for p in d["points"]]
    if names:
        elements.append({"kind": "points", "names": names,
                         "xyz": np.stack([points[n] for n in names], axis=1)})
    elements.append({"kind": "path", "xyz": poses[d["load_body"]][:, :3, 3]})
    return elements


def is_machine(element: dict) -> bool:
    """Whether a drawn element is the machine's (its solids, its support legs), not the load's.

    The named points stay with each track: a load's own (the box's sling corners) are among them, and
    they are drawn in one dark grey for every track, so overlaid they hide no colour."""
    return (element["kind"] in ("mesh", "point_mass") and not element["load"]) or element.get("name") == "supports"


def machines_coincide(geometry: list[list[dict]]) -> bool:
    """Whether every track's machine is the first's to :data:`SAME_MACHINE_M` in every frame."""
    def machine(elements):
        return [e for e in elements if is_machine(e) and "xyz" in e]

    first = machine(geometry[0])
    for elements in geometry[1:]:
        other = machine(elements)
        if len(other) != len(first):
            return False
        for a, b in zip(first, other):
            if a["xyz"].shape[1:] != b["xyz"].shape[1:]:
                return False
            n = min(len(a["xyz"]), len(b["xyz"]))  # a shorter run stays at its last sample: frames are equal in count
            if n == 0 or np.max(np.abs(a["xyz"][:n] - b["xyz"][:n])) > SAME_MACHINE_M:
                return False
    return True


def _trace(element: dict, frame: int, colour: str, label: str, first: bool) -> dict:
    """The plotly trace of one element at one frame (the full trace for frame 0, coordinates after)."""
    import plotly.graph_objects as go

    if element["kind"] == "path":  # drawn once, the whole run: no frame moves it
        xyz = element["xyz"].astype(np.float32)
        return go.Scatter3d(x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2], mode="lines", line={"width": 2, "color": colour},
                            opacity=0.8, hovertext=f"{label}: path of the load", hoverinfo="text",
                            meta={"role": "path", "track": label}, legendgroup=label, name=label, showlegend=False)
    if element["kind"] in ("mesh", "point_mass", "points"):
        xyz = element["xyz"][frame].astype(np.float32)
    else:
        xyz = _lines(element["segments"][frame])
    coords = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}
    if not first:  # a frame names the trace type, else plotly validates it as a 2-D scatter
        return coords | {"type": "mesh3d" if element["kind"] == "mesh" else "scatter3d"}
    common = {"legendgroup": label, "name": label, "showlegend": False}
    if element["kind"] == "mesh":
        tri = element["triangles"]
        return go.Mesh3d(**coords, i=tri[:, 0], j=tri[:, 1], k=tri[:, 2], color=colour, flatshading=True,
                         opacity=LOAD_OPACITY if element["load"] else MACHINE_OPACITY,
                         hovertext=element["hover"], hoverinfo="text",
                         meta={"role": "bodies", "bodies": element["bodies"], "track": label}, **common)
    if element["kind"] == "point_mass":
        body = element["body"]
        return go.Scatter3d(**coords, mode="markers", marker={"size": 9, "color": colour},
                            hovertext=f"{label}: {body['name']} — {body['label']} (point mass)", hoverinfo="text",
                            meta={"role": "bodies", "bodies": [body["name"]], "track": label}, **common)
    if element["kind"] == "points":
        return go.Scatter3d(**coords, mode="markers", marker={"size": 2.5, "color": "#333333"},
                            hovertext=[f"{label}: point {n}" for n in element["names"]], hoverinfo="text",
                            meta={"role": "points", "track": label}, **common)
    return go.Scatter3d(**coords, mode="lines", line={"width": element["width"], "color": colour},
                        hoverinfo="skip", meta={"role": element["name"], "track": label}, **common)


def _bounds(tracks_elements: list[list[dict]]) -> tuple[np.ndarray, np.ndarray]:
    low, high = np.full(3, np.inf), np.full(3, -np.inf)
    for elements in tracks_elements:
        for e in elements:
            if "xyz" in e:
                low = np.minimum(low, e["xyz"].reshape(-1, 3).min(axis=0))
                high = np.maximum(high, e["xyz"].reshape(-1, 3).max(axis=0))
    low[2] = min(low[2], 0.0)  # the ground is in the picture
    pad = 0.05 * float(np.max(high - low))
    return low - pad, high + pad


def figure(tracks: list[Track], times: np.ndarray, captions: list[str], title: str, fps: float = DEFAULT_FPS):
    """The plotly figure of ``tracks`` overlaid: one frame per time, captions as frame titles.

    Every track's load, ropes and load path are drawn in its colour (:data:`TRACK_COLOURS`, the legend's);
    its machine too, unless the machines coincide (:func:`machines_coincide`): then the first track's is
    drawn once, in :data:`MACHINE_GREY`, as the legend's "machine".

    Parameters
    ----------
    tracks : runs (or poses) to draw; each ``q`` has one row per time
    times : frame times (s); one frame, no player, when there is one
    captions : what each frame's title says (time and phase)
    title : the first line of every title
    fps : frames per simulated second, for the player's speeds
    """
    import plotly.graph_objects as go

    geometry = [_track_geometry(track) for track in tracks]
    moving, paths = _coloured_elements(tracks, geometry)
    data = [_trace(e, 0, colour, label, True) for e, colour, label in moving]
    # one legend entry per track, on its load (in the track's colour), and one for a shared machine
    for label in dict.fromkeys(label for _e, _c, label in moving):
        entry = next((k for k, (e, _c, lab) in enumerate(moving) if lab == label and e.get("load")),
                     next(k for k, (_e, _c, lab) in enumerate(moving) if lab == label))
        data[entry].showlegend = True
    statics = [_trace(e, 0, colour, label, True) for e, colour, label in paths]
    low, high = _bounds(geometry)
    layout = go.Layout(title={"text": f"{title}<br><sub>{captions[0]}</sub>"}, scene=_scene(low, high),
                       legend={"x": 0.01, "y": 0.98}, margin={"l": 0, "r": 0, "t": 60, "b": 0},
                       uirevision="keep")  # the camera stays where the user turned it
    fig = go.Figure(data=data + statics + [_ground(low, high)], layout=layout)
    if len(times) == 1:
        return fig
    traces = list(range(len(data)))
    frames = []
    for f in range(len(times)):
        frame_data = [_trace(e, f, "", "", False) for e, _colour, _label in moving]
        frames.append(go.Frame(name=f"{f}", data=frame_data, traces=traces,
                               layout={"title": {"text": f"{title}<br><sub>{captions[f]}</sub>"}}))
    fig.frames = frames
    _add_player(fig, times, fps)
    return fig


def _coloured_elements(tracks: list[Track], geometry: list[list[dict]]) -> tuple[list, list]:
    """``(moving, paths)``: ``(element, colour, label)`` of every trace that moves, in the frames' order
    (a shared machine first, grey, as "machine"), and of the load paths, which stay put."""
    shared = len(tracks) > 1 and machines_coincide(geometry)
    moving, paths = [], []
    if shared:
        moving += [(e, MACHINE_GREY, "machine") for e in geometry[0] if is_machine(e)]
    for k, (track, elements) in enumerate(zip(tracks, geometry)):
        colour = TRACK_COLOURS[k % len(TRACK_COLOURS)]
        for e in elements:
            if e["kind"] == "path":
                paths.append((e, colour, track.label))
            elif not (shared and is_machine(e)):
                moving.append((e, colour, track.label))
    return moving, paths


def _ground(low: np.ndarray, high: np.ndarray):
    """The ground plane z = 0 under the scene's box from ``low`` to ``high`` (m)."""
    import plotly.graph_objects as go

    return go.Mesh3d(x=[low[0], high[0], high[0], low[0]], y=[low[1], low[1], high[1], high[1]], z=[0, 0, 0, 0],
                     i=[0, 0], j=[1, 2], k=[2, 3], color="#dddddd", opacity=0.5, hoverinfo="skip",
                     showlegend=False, meta={"role": "ground"})


def _scene(low: np.ndarray, high: np.ndarray) -> dict:
    """The 3-D scene: the box from ``low`` to ``high`` (m) at true proportions, seen from the front left."""
    span = high - low
    return {"xaxis": {"range": [low[0], high[0]], "title": {"text": "x (m)"}},
            "yaxis": {"range": [low[1], high[1]], "title": {"text": "y (m)"}},
            "zaxis": {"range": [low[2], high[2]], "title": {"text": "z (m)"}},
            "aspectmode": "manual",
            "aspectratio": {"x": span[0] / span.max() * 1.6, "y": span[1] / span.max() * 1.6,
                            "z": span[2] / span.max() * 1.6},
            "camera": {"eye": {"x": 1.5, "y": -1.6, "z": 0.9}}}


def _add_player(fig, times: np.ndarray, fps: float) -> None:
    """The player under the scene: play buttons at :data:`SPEEDS` (``fps`` frames per simulated second at
    1x), pause, and a slider over the frame ``times`` (s)."""
    period_ms = 1000.0 / fps

    def play(speed):
        return {"label": f"▶ {speed:g}×", "method": "animate",
                "args": [None, {"frame": {"duration": period_ms / speed, "redraw": True}, "fromcurrent": True,
                                "transition": {"duration": 0}, "mode": "immediate"}]}

    pause = {"label": "❚❚ pause", "method": "animate",
             "args": [[None], {"frame": {"duration": 0, "redraw": False}, "mode": "immediate",
                               "transition": {"duration": 0}}]}
    steps = [{"label": f"{t:.1f}", "method": "animate",
              "args": [[f"{f}"], {"frame": {"duration": 0, "redraw": True}, "mode": "immediate",
                                  "transition": {"duration": 0}}]} for f, t in enumerate(times)]
    fig.update_layout(
        updatemenus=[{"type": "buttons", "direction": "left", "x": 0.0, "y": 0.0, "xanchor": "left",
                      "yanchor": "top", "pad": {"t": 40}, "buttons": [play(s) for s in SPEEDS] + [pause]}],
        sliders=[{"active": 0, "steps": steps, "x": 0.33, "len": 0.66, "y": 0.0, "yanchor": "top",
                  "pad": {"t": 30}, "ticklen": 2, "minorticklen": 0, "font": {"size": 9},
                  "currentvalue": {"prefix": "t = ", "suffix": " s", "visible": True},
                  "transition": {"duration": 0}}])


def write_html(fig, path: str | Path) -> Path:
    """The figure as one self-contained HTML file: plotly.js inside, nothing fetched when it is opened."""
    from ...files import write_atomic

    config = {"displaylogo": False, "showSendToCloud": False, "scrollZoom": True, "responsive": True}

    def save(tmp):
        fig.write_html(tmp, include_plotlyjs=True, include_mathjax=False, full_html=True, auto_play=False,
                       config=config)

    return write_atomic(path, save)
