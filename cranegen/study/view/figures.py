"""Plots of recorded runs (``cranegen plot``, ``simulate --plot``): what a person looks at first.

The default figure, ``signals.png``, has five panels over time with the
phases shaded (the first run's windows):

1. the load's kinetic energy ``E_load`` (kJ), the paper's quantity;
2. the sway angle (deg): the angle between the downward vertical and the
   line from the first rope's upper point (the hook) to the load's centre,
   ``θ = atan2(√(Δx² + Δy²), −Δz)``, from the recorded coordinates by
   :mod:`.kinematics`;
3. the rope and sling tensions ``tension_*`` (kN);
4. the vertical force of every support on the base,
   ``F_z = −k_z (z − z_0) − c_z ż`` (kN), ``z`` the support point's height
   from the kinematics, ``z_0`` its rest height, ``ż`` by central
   differences of the recorded samples;
5. the drives' constraint multipliers ``lambda_d*`` (kN·m for the column's
   rotation, kN for the cylinders and the telescope).

``--signal NAME`` plots recorded columns by name instead, one panel each, in
their own units (``signal_<names>.png``).  Every run given is overlaid.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .kinematics import body_poses, point_positions, transform_points
from .runs import RunFiles

RUN_STYLES = ({"color": "black", "linestyle": "-"}, {"color": "tab:blue", "linestyle": "--"},
              {"color": "tab:red", "linestyle": ":"}, {"color": "tab:green", "linestyle": "-."})
PHASE_SHADES = ("#e8f0fa", "#faf0e6")


def sway_angle(drawing: dict, q: np.ndarray) -> np.ndarray:
    """The sway angle (rad) for coordinates ``q`` ``(F, n)``: the hook-to-load line against the downward vertical."""
    poses = body_poses(drawing, q)
    hook = point_positions(drawing, poses)[drawing["ropes"][0]["a"]]
    d = poses[drawing["load_body"]][:, :3, 3] - hook
    return np.arctan2(np.hypot(d[:, 0], d[:, 1]), -d[:, 2])


def support_forces(drawing: dict, q: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
    """Vertical force (N) of every support on its body for coordinates ``q`` ``(F, n)`` at times ``t`` (s)."""
    poses = body_poses(drawing, q)
    out = {}
    for s in drawing["supports"]:
        z = transform_points(poses[s["body"]], np.asarray(s["position"]))[:, 0, 2]
        zdot = np.gradient(z, t) if len(t) > 1 else np.zeros_like(z)
        out[s["name"]] = -s["stiffness"][2] * (z - s["position"][2]) - s["damping"][2] * zdot
    return out


def _shade(ax, windows) -> None:
    for k, (name, a, b) in enumerate(windows):
        ax.axvspan(a, b, color=PHASE_SHADES[k % 2], linewidth=0, zorder=0)


def _label_phases(ax, windows) -> None:
    for name, a, b in windows:
        ax.text((a + b) / 2, 1.02, name, transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=8)


def plot_runs(runs: list[RunFiles], out_dir: str | Path, signals: list[str] | None = None,
              drawings: list[dict] | None = None) -> list[Path]:
    """Write the figure(s) of ``runs`` (:func:`runs_figure`) into ``out_dir``; return the files.

    Parameters
    ----------
    runs : run folders read back
    out_dir : where the PNG goes
    signals : recorded column names to plot instead of the default panels
    drawings : each run's drawing (for the sway angle and the support forces;
        without them those two panels are left out)
    """
    import matplotlib.pyplot as plt

    from ...files import write_atomic

    fig, filename = runs_figure(runs, signals, drawings)
    path = write_atomic(Path(out_dir) / filename, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return [path]


def runs_figure(runs: list[RunFiles], signals: list[str] | None = None, drawings: list[dict] | None = None):
    """The matplotlib Figure of ``runs`` (the default panels, or one per name of ``signals``) and its file name.

    Every run is overlaid in its style of :data:`RUN_STYLES`, over the first run's phase windows; the
    parameters are :func:`plot_runs`'s.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    windows = runs[0].phase_windows()
    if signals:
        for name in signals:  # every name checked before anything is drawn
            for r in runs:
                r.column(name)
        panels = [(name, f"{name} ({runs[0].unit(name)})", lambda r, d, n=name: {n: r.column(n)}) for name in signals]
        filename = "signal_" + "_".join(signals)[:80] + ".png"
    else:
        panels = _default_panels(runs, drawings)
        filename = "signals.png"
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.0 + 1.9 * len(panels)), sharex=True, squeeze=False)
    for ax, (_key, ylabel, make) in zip(axes[:, 0], panels):
        _shade(ax, windows)
        for k, r in enumerate(runs):
            style = RUN_STYLES[k % len(RUN_STYLES)]
            series = make(r, drawings[k] if drawings is not None else None)
            for n, (name, y) in enumerate(series.items()):
                ax.plot(r.t, y, linewidth=0.9, color=style["color"], linestyle=style["linestyle"],
                        alpha=1.0 if n == 0 else 0.6, label=f"{r.label}: {name}" if len(runs) > 1 else name)
        ax.set_ylabel(ylabel)
        ax.grid(True, linewidth=0.3)
        if len(ax.get_lines()) <= 8:
            ax.legend(fontsize=7, loc="upper right")
    _label_phases(axes[0, 0], windows)
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle(", ".join(r.label for r in runs), y=0.995)
    fig.tight_layout()
    return fig, filename


def _default_panels(runs: list[RunFiles], drawings: list[dict] | None) -> list:
    """``(key, y label, series maker)`` of the default panels; a maker gives ``{legend name: values}``."""
    def tensions(r, _d):
        return {n: r.column(n) / 1e3 for n in r.names if n.startswith("tension_")}

    def drives(r, _d):
        return {n: r.column(n) / 1e3 for n in r.names if n.startswith("lambda_d")}

    panels = [("E_load", "E_load (kJ)", lambda r, _d: {"E_load": r.column("E_load") / 1e3})]
    if drawings is not None:
        panels.append(("sway", "sway angle (deg)", lambda r, d: {"sway": np.degrees(sway_angle(d, r.coordinates(d["coordinates"])))}))
    panels.append(("tensions", "rope tension (kN)", tensions))
    if drawings is not None:
        panels.append(("supports", "support F_z (kN)",
                       lambda r, d: {k: v / 1e3 for k, v in support_forces(d, r.coordinates(d["coordinates"]), r.t).items()}))
    panels.append(("drives", "λ_d (kN·m | kN)", drives))
    return panels
