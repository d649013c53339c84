"""What ``cranegen animate`` and ``cranegen view`` write: runs in motion, a model at rest.

:func:`animate` overlays recorded runs in one HTML page (:mod:`.animation`):
each run's load, ropes and load path in its colour, the machine once in grey
when the runs' machines coincide, else each in its run's colour; :func:`view` draws each load variant of a model at its
static equilibrium in one frame, as HTML (names on hover) and as a PNG drawn
with matplotlib from the same meshes — the check after writing a model file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .animation import DEFAULT_FPS, MACHINE_GREY, TRACK_COLOURS, Track, figure, frame_times, sample_at, write_html
from .kinematics import body_poses, point_positions, transform_points
from .meshes import solid_mesh
from .runs import RunFiles, phase_at


def animate(runs: list[RunFiles], drawings: list[dict], out: str | Path, fps: float = DEFAULT_FPS,
            title: str | None = None) -> dict:
    """Write the HTML animation of ``runs`` (each drawn with its drawing) to ``out``; return what was written.

    Frames are taken at ``fps`` per simulated second up to the end of the
    longest run; a shorter run stays at its last sample.  Each frame's title
    gives its time and the phase of the first run's cycle.
    """
    t_end = max(float(r.t[-1]) for r in runs)
    times = frame_times(t_end, fps)
    tracks = [Track(r.label, d, sample_at(r.t, r.coordinates(d["coordinates"]), times))
              for r, d in zip(runs, drawings)]
    windows = runs[0].phase_windows()
    captions = [f"t = {t:5.2f} s · phase: {phase_at(windows, t)}" for t in times]
    model = drawings[0]["model"]
    fig = figure(tracks, times, captions, title or f"{model}: " + ", ".join(r.label for r in runs), fps)
    path = write_html(fig, out)
    return {"html": str(path), "frames": len(times), "fps": fps, "bytes": path.stat().st_size,
            "tracks": [t.label for t in tracks]}


def view(drawings: list[dict], qs: list[np.ndarray], out_html: str | Path, out_png: str | Path | None,
         title: str) -> dict:
    """Write one frame of every drawing at its coordinates ``q`` (HTML, and a PNG unless ``out_png`` is None)."""
    tracks = [Track(d["variant_label"], d, np.atleast_2d(q)) for d, q in zip(drawings, qs)]
    # the variants' machines coincide at rest: figure draws one grey machine, each load in its colour
    fig = figure(tracks, np.zeros(1), ["static equilibrium at the parameter defaults"], title)
    written = {"html": str(write_html(fig, out_html))}
    if out_png is not None:
        written["png"] = str(_png(tracks, out_png, title))
    return written


def _png(tracks: list[Track], path, title: str) -> Path:
    """Write :func:`view_figure` to the PNG ``path``; return it."""
    import matplotlib.pyplot as plt

    from ...files import write_atomic

    fig = view_figure(tracks, title)
    out = write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return out


def view_figure(tracks: list[Track], title: str):
    """The same picture as the HTML's first frame, drawn by matplotlib (a fixed camera): a Figure.

    Each track's load, ropes and support legs in its colour of :data:`TRACK_COLOURS` (a legend entry
    per track), the machine's solids in :data:`MACHINE_GREY`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    low, high = np.full(3, np.inf), np.full(3, -np.inf)
    for k, track in enumerate(tracks):
        colour = TRACK_COLOURS[k % len(TRACK_COLOURS)]
        d = track.drawing
        poses = body_poses(d, track.q[:1])
        points = point_positions(d, poses)
        for body in d["bodies"]:
            if body["shape"] is None:
                continue
            mesh = solid_mesh(body["shape"])
            if mesh is None:
                c = transform_points(poses[body["name"]], np.asarray(body["shape"]["frame"])[:3, 3])[0, 0]
                ax.scatter(*c, color=colour, s=40)
                low, high = np.minimum(low, c), np.maximum(high, c)
                continue
            v = transform_points(poses[body["name"]], mesh[0])[0]
            is_load = body["name"] == d["load_body"]
            ax.add_collection3d(Poly3DCollection(v[mesh[1]], facecolor=colour if is_load else MACHINE_GREY,
                                                 edgecolor="0.3", linewidth=0.2, alpha=0.5 if is_load else 0.35))
            low, high = np.minimum(low, v.min(axis=0)), np.maximum(high, v.max(axis=0))
        for r in d["ropes"]:
            a, b = points[r["a"]][0], points[r["b"]][0]
            ax.plot(*zip(a, b), color=colour, linewidth=1.2)
        for s in d["supports"]:
            e = transform_points(poses[s["body"]], np.array(s["leg"]))[0]
            ax.plot(*e.T, color=colour, linewidth=2.0)
        ax.plot([], [], color=colour, linewidth=6, label=track.label)
    low[2] = min(low[2], 0.0)
    centre, half = (low + high) / 2, (high - low).max() / 2
    ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half),
           zlim=(max(0.0, centre[2] - half), max(0.0, centre[2] - half) + 2 * half),
           xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=-55)
    ax.legend(loc="upper left")
    ax.set_title(title)
    fig.tight_layout()
    return fig
