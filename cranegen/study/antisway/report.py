"""What ``cranegen optimize`` writes: ``antisway.csv``, ``antisway.md``, the figures and the profile files.

``antisway.csv``, one row per profile, evaluated model and phase:
``profile`` (cycloidal, zv, zvd, optimized), ``design_model``,
``evaluated_model``, ``phase``, ``residual_energy_J`` (mean residual energy
over the second after the move, :mod:`cranegen.study.antisway.optimize`),
``ratio_to_cycloidal`` (to the cycloid's on the same model),
``max_position_error_m`` (largest distance of the load from its final hanging
position over the five seconds after the move), then ``move_duration_s`` and
the profile's peak ``|ṙ|`` and ``|r̈|`` (SI).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...files import to_json, write_atomic
from ..cycle import profiles as dp
from .optimize import HORIZON_S, OBSERVE_S, PhaseStudy

COLUMNS = ("profile", "design_model", "evaluated_model", "phase", "residual_energy_J", "ratio_to_cycloidal",
           "max_position_error_m", "move_duration_s", "peak_velocity", "peak_acceleration")


def _peaks(profile: dp.Profile) -> tuple[float, float]:
    t = np.linspace(profile.t_start, profile.t_end, 4001)[:-1]
    _, rd, rdd = profile.evaluate(t)
    return float(np.max(np.abs(rd))), float(np.max(np.abs(rdd)))


def rows(study: PhaseStudy) -> list[dict]:
    """The table rows of one phase's study."""
    cyc = {e.variant: e.residual_energy_J for e in study.evaluations if e.profile == "cycloidal"}
    out = []
    for e in study.evaluations:
        prof = study.profiles[e.profile]
        v, a = _peaks(prof)
        out.append({"profile": e.profile, "design_model": study.design, "evaluated_model": e.variant,
                    "phase": study.phase, "residual_energy_J": e.residual_energy_J,
                    "ratio_to_cycloidal": e.residual_energy_J / cyc[e.variant] if cyc.get(e.variant) else float("nan"),
                    "max_position_error_m": e.max_position_error_m, "move_duration_s": prof.duration,
                    "peak_velocity": v, "peak_acceleration": a})
    return out


def write_table(path: Path, table: list[dict]) -> Path:
    text_rows = [",".join(COLUMNS)]
    for r in table:
        text_rows.append(",".join(f"{r[c]:.6g}" if isinstance(r[c], float) else str(r[c]) for c in COLUMNS))
    write_atomic(path, "\n".join(text_rows) + "\n")
    return path


def markdown(studies: list[PhaseStudy], table: list[dict]) -> str:
    """The summary: per phase the design, the optimisation's cost, and what survives on each model."""
    lines = ["# Anti-sway drive profiles", "",
             f"Residual energy: mean of `E_mech − E_mech(equilibrium)` over the {OBSERVE_S:g} s after the move "
             f"(J); position error: largest distance of the load from its final hanging position over the "
             f"{HORIZON_S:g} s after it (mm). Ratios are to the cycloid on the same model.", ""]
    for st in studies:
        o, m = st.optimization, st.mode
        lines += [f"## {st.phase} (designed on {st.design})", "",
                  f"Window {st.window_s:.3f} s; pendulum mode of the design model at the phase's start: damped "
                  f"period {m['period_s']:.4f} s, damping ratio {m['zeta']:.2e} (ZV adds {m['period_s'] / 2:.3f} s "
                  f"to the move, ZVD {m['period_s']:.3f} s).",
                  f"Optimisation: {o['n_free']} free coefficients, {o['steps']} RK4 steps per evaluation; IPOPT "
                  f"{o['iterations']} iterations ({o['status']}), {o['wall_s']:.1f} s, of which "
                  f"{o['derivative_s']:.1f} s in gradients ({o['evaluations']['grad_f']} calls) and "
                  f"{o['objective_s']:.1f} s in objective values ({o['evaluations']['f']} calls); limits "
                  f"|r_dot| <= {o['limits']['velocity']:.4g}, |r_ddot| <= {o['limits']['acceleration']:.4g} (SI).", "",
                  "| profile | model | move s | residual J | ratio to cycloidal | max position error mm |",
                  "|---|---|---:|---:|---:|---:|"]
        for r in (r for r in table if r["phase"] == st.phase):
            lines.append(f"| {r['profile']} | {r['evaluated_model']} | {r['move_duration_s']:.3f} | "
                         f"{r['residual_energy_J']:.4g} | {r['ratio_to_cycloidal']:.3g} | "
                         f"{r['max_position_error_m'] * 1e3:.3f} |")
        opt = {r["evaluated_model"]: r for r in table if r["phase"] == st.phase and r["profile"] == "optimized"}
        zvd = {r["evaluated_model"]: r for r in table if r["phase"] == st.phase and r["profile"] == "zvd"}
        lines.append("")
        for model, r in opt.items():
            kept = 1.0 - r["ratio_to_cycloidal"]
            lines.append(f"- on {model}: the optimised profile leaves {r['ratio_to_cycloidal'] * 100:.3g} % of the "
                         f"cycloid's residual energy (a reduction of {kept * 100:.3g} %), "
                         f"{'less' if r['residual_energy_J'] <= zvd[model]['residual_energy_J'] else 'more'} than "
                         f"ZVD ({zvd[model]['ratio_to_cycloidal'] * 100:.3g} %).")
        lines.append("")
    return "\n".join(lines)


def figures(studies: list[PhaseStudy], out: Path, machine=None) -> list[Path]:
    """``profiles_<phase>.png`` (r, ṙ, r̈ of every profile, in the drive's unit: m or rad) and
    ``load_energy_<phase>.png`` (E_load over time, one panel per evaluated model); ``machine`` (default:
    the built-in crane) gives each drive's unit."""
    from ..cycle.machine import machine_of

    machine = machine_of(machine)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    colours = {"cycloidal": "0.4", "zv": "tab:orange", "zvd": "tab:green", "optimized": "tab:blue"}
    for st in studies:
        t_end = max(p.t_end for p in st.profiles.values())
        t0 = next(iter(st.profiles.values())).t_start
        t = np.linspace(t0, t_end, 2000)
        fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        for name, prof in st.profiles.items():
            for ax, y in zip(axes, prof.evaluate(t)):
                ax.plot(t - t0, y, color=colours.get(name), label=name)
        drive = next(iter(st.profiles.values())).drive
        unit = machine.drives[drive]["unit"]
        for ax, lab in zip(axes, (f"r ({unit})", f"dr/dt ({unit}/s)", f"d²r/dt² ({unit}/s²)")):
            ax.set_ylabel(f"{drive} {lab}")
            ax.grid(alpha=0.3)
        axes[0].set_title(f"{st.phase}: drive {next(iter(st.profiles.values())).drive} profiles")
        axes[0].legend(fontsize=8)
        axes[-1].set_xlabel("time from the start of the phase (s)")
        fig.tight_layout()
        path = out / f"profiles_{st.phase}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

        models = list(dict.fromkeys(e.variant for e in st.evaluations))
        fig, axes = plt.subplots(len(models), 1, figsize=(7, 2.6 * len(models)), sharex=True, squeeze=False)
        for ax, model in zip(axes[:, 0], models):
            for e in (e for e in st.evaluations if e.variant == model):
                ax.semilogy(e.t - t0, np.maximum(e.E_load, 1e-9), color=colours.get(e.profile), label=e.profile)
                ax.axvline(e.move_end - t0, color=colours.get(e.profile), lw=0.6, ls=":")
            ax.set_ylabel(f"E_load {model} (J)")
            ax.grid(alpha=0.3, which="both")
        axes[0, 0].set_title(f"{st.phase}: the load's kinetic energy (designed on {st.design}; dotted: move ends)")
        axes[0, 0].legend(fontsize=8, ncol=4)
        axes[-1, 0].set_xlabel("time from the start of the phase (s)")
        fig.tight_layout()
        path = out / f"load_energy_{st.phase}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def write_study(studies: list[PhaseStudy], out: Path, meta: dict) -> dict:
    """Every file of an ``optimize`` run into ``out``; returns a summary (also ``optimization.json``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = [r for st in studies for r in rows(st)]
    files = [write_table(out / "antisway.csv", table)]
    write_atomic(out / "antisway.md", markdown(studies, table))
    files.append(out / "antisway.md")
    for name in ("cycloidal", "zv", "zvd", "optimized"):
        profs = [st.profiles[name] for st in studies]
        files.append(dp.write_profiles(out / f"drives_{name}.json", profs, profile=name,
                                       design_model=studies[0].design, **meta))
    files += figures(studies, out)
    summary = {"phases": {st.phase: {"optimization": st.optimization, "mode": st.mode, "window_s": st.window_s}
                          for st in studies}, "table": table, **meta}
    write_atomic(out / "optimization.json", to_json(summary))
    files.append(out / "optimization.json")
    summary["files"] = [p.name for p in files]
    return summary
