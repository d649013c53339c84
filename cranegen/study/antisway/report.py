"""What ``cranegen optimize`` writes: ``antisway.csv``, ``antisway.md``, the figures and the profile files.

``antisway.csv``, one row per profile, evaluated model and phase:
``profile`` (cycloidal, zv, zvd, ei, optimized; robust with several design
models or uncertain parameters), ``design_model`` (for robust: the list, joined by ``+``),
``evaluated_model``, ``phase``, ``residual_energy_J`` (mean residual energy
over the second after the move, :mod:`cranegen.study.antisway.optimize`),
``ratio_to_cycloidal`` (to the cycloid's on the same model),
``max_position_error_m`` (largest distance of the load from its final hanging
position over the five seconds after the move), then ``move_duration_s`` and
the profile's peak ``|ṙ|`` and ``|r̈|`` (SI), and ``solver_status`` (IPOPT's
return status for optimized and robust, ``-`` for the others).

``sensitivity.csv`` (with sensitivity curves): ``profile, phase, model,
parameter, factor, residual_energy_J, cycloid_J, ratio_to_cycloidal`` — one
parameter (hang_depth, load_mass) scaled by ``factor``, the others nominal;
``insensitivity.csv``: per curve the interval of factors where the residual
stays within 5 % of the cycloid's (``low, high, width``; ``censored`` where
it reaches the grid's end).

``cycle.csv`` (``optimize all``): ``profile, evaluated_model, phase,
window_start_s, window_end_s, residual_energy_J, ratio_to_cycloidal,
within_cycloid`` — the residual after each move in a run of the whole cycle
with that profile set (:mod:`cranegen.study.antisway.cycle_check`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...files import to_json, write_atomic
from ..cycle import profiles as dp
from ..cycle.machine import Machine
from .optimize import CYCLE_COLUMNS, HORIZON_S, OBSERVE_S, WIDTH_LEVEL, PhaseStudy, insensitivity_widths

COLUMNS = ("profile", "design_model", "evaluated_model", "phase", "residual_energy_J", "ratio_to_cycloidal",
           "max_position_error_m", "move_duration_s", "peak_velocity", "peak_acceleration", "solver_status")
SENSITIVITY_COLUMNS = ("profile", "phase", "model", "parameter", "factor", "residual_energy_J", "cycloid_J",
                       "ratio_to_cycloidal")
WIDTH_COLUMNS = ("phase", "profile", "model", "parameter", "measure", "level", "low", "high", "width", "censored")
COLOURS = {"cycloidal": "0.4", "zv": "tab:orange", "zvd": "tab:green", "ei": "tab:purple", "optimized": "tab:blue",
           "robust": "tab:red"}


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
        opt = study.optimization.get(e.profile)
        design = "+".join(opt["design"]) if opt else study.design.split(",")[0]
        out.append({"profile": e.profile, "design_model": design, "evaluated_model": e.variant,
                    "phase": study.phase, "residual_energy_J": e.residual_energy_J,
                    "ratio_to_cycloidal": e.residual_energy_J / cyc[e.variant] if cyc.get(e.variant) else float("nan"),
                    "max_position_error_m": e.max_position_error_m, "move_duration_s": prof.duration,
                    "peak_velocity": v, "peak_acceleration": a, "solver_status": opt["status"] if opt else "-"})
    return out


def write_table(path: Path, table: list[dict], columns=COLUMNS) -> Path:
    text_rows = [",".join(columns)]
    for r in table:
        text_rows.append(",".join(f"{r[c]:.6g}" if isinstance(r[c], float) else str(r[c]) for c in columns))
    write_atomic(path, "\n".join(text_rows) + "\n")
    return path


def cycle_markdown(cycle: list[dict]) -> list[str]:
    """The summary's section on the whole-cycle check."""
    lines = ["## The whole cycle", "",
             f"Each profile set drives the whole cycle; after each move the residual is the mean of "
             f"`E_mech − E_mech(equilibrium)` until the next move begins (at most {OBSERVE_S:g} s), J, and its "
             f"share of the cycloidal set's.", "",
             "| profile | model | " + " | ".join(dict.fromkeys(r["phase"] for r in cycle)) + " |",
             "|---|---|" + "---:|" * len(dict.fromkeys(r["phase"] for r in cycle))]
    for prof in dict.fromkeys(r["profile"] for r in cycle):
        for model in dict.fromkeys(r["evaluated_model"] for r in cycle):
            cells = [r for r in cycle if (r["profile"], r["evaluated_model"]) == (prof, model)]
            share = lambda r: "" if prof == "cycloidal" else f" ({r['ratio_to_cycloidal'] * 100:.3g} %)"  # noqa: E731
            lines.append(f"| {prof} | {model} | "
                         + " | ".join(f"{r['residual_energy_J']:.4g}{share(r)}" for r in cells) + " |")
    for prof in (p for p in dict.fromkeys(r["profile"] for r in cycle) if p != "cycloidal"):
        bad = [r for r in cycle if r["profile"] == prof and not r["within_cycloid"]]
        lines.append("")
        lines.append(f"- `{prof}`: " + ("no more than the cycloidal set's after every move on every model."
                                        if not bad else "more than the cycloidal set's after " + ", ".join(
                                            f"{r['phase']} on {r['evaluated_model']}" for r in bad) + "."))
    return lines + [""]


def markdown(studies: list[PhaseStudy], table: list[dict], widths: list[dict]) -> str:
    """The summary: per phase the designs, the optimisation's cost, what survives on each model, and the
    insensitivity widths."""
    lines = ["# Anti-sway drive profiles", "",
             f"Residual energy: mean of `E_mech − E_mech(equilibrium)` over the {OBSERVE_S:g} s after the move "
             f"(J); position error: largest distance of the load from its final hanging position over the "
             f"{HORIZON_S:g} s after it (mm). Ratios are to the cycloid on the same model.", ""]
    for st in studies:
        m = st.mode
        lines += [f"## {st.phase} (designed on {st.design})", "",
                  f"Window {st.window_s:.3f} s; pendulum mode of the design model at the phase's start: damped "
                  f"period {m['period_s']:.4f} s, damping ratio {m['zeta']:.2e} (ZV adds {m['period_s'] / 2:.3f} s "
                  f"to the move, ZVD and EI {m['period_s']:.3f} s)."
                  + (" Every profile's move (and design) starts where the cycle leaves the crane, the earlier "
                     "phases run on the profiles of the same name; not from rest." if st.chained else ""), ""]
        for name, o in st.optimization.items():
            if not isinstance(o, dict):
                continue
            unc = ", ".join(f"{k} ±{d * 100:g} %" for k, d in o["uncertain"].items())
            lines.append(f"- `{name}`: designed on {', '.join(o['design'])}{' with ' + unc if unc else ''} "
                         f"({len(o['members'])} members, RK4 step {o['design_step_s'] * 1e3:g} ms, start "
                         f"{o['start']}): IPOPT {o['status']} after {o['iterations']} iterations, "
                         f"{o['wall_s']:.1f} s ({o['derivative_s']:.1f} s in gradients); objective "
                         f"{o['initial_objective']:.4g} -> {o['objective']:.6g} (effort term "
                         f"{o['effort_weight']:g} x {o['effort']:.3g}); worst member residual "
                         f"{max(o['ratios']) * 100:.3g} % of the cycloid fit's; limits |r_dot| <= "
                         f"{o['limits']['velocity']:.4g}, |r_ddot| <= {o['limits']['acceleration']:.4g} (SI).")
        lines += ["", "| profile | model | move s | residual J | ratio to cycloidal | max position error mm |",
                  "|---|---|---:|---:|---:|---:|"]
        for r in (r for r in table if r["phase"] == st.phase):
            lines.append(f"| {r['profile']} | {r['evaluated_model']} | {r['move_duration_s']:.3f} | "
                         f"{r['residual_energy_J']:.4g} | {r['ratio_to_cycloidal']:.3g} | "
                         f"{r['max_position_error_m'] * 1e3:.3f} |")
        lines.append("")
        for name in ("optimized", "robust"):
            opt = {r["evaluated_model"]: r for r in table if r["phase"] == st.phase and r["profile"] == name}
            if opt:
                worst = max(opt.values(), key=lambda r: r["ratio_to_cycloidal"])
                lines.append(f"- `{name}`: worst over the evaluated models {worst['ratio_to_cycloidal'] * 100:.3g} % "
                             f"of the cycloid's residual (on {worst['evaluated_model']}); "
                             + ", ".join(f"{k} {r['ratio_to_cycloidal'] * 100:.3g} %" for k, r in opt.items()) + ".")
        ws = [w for w in widths if w["phase"] == st.phase]
        if ws:
            lines += ["", f"Insensitivity: the interval of factors of the nominal where the residual stays within "
                          f"{WIDTH_LEVEL * 100:g} % of the cycloid's at the same parameters, in energy and in "
                          f"amplitude (= {WIDTH_LEVEL ** 2 * 100:g} % in energy); width = high − low, ≥ where "
                          f"the curve stays below the level to the grid's end, 0 where it is above it at the nominal.",
                      "", "| profile | model | hang depth, energy | amplitude | load mass, energy | amplitude |",
                      "|---|---|---:|---:|---:|---:|"]
            for prof in dict.fromkeys(w["profile"] for w in ws):
                for model in dict.fromkeys(w["model"] for w in ws):
                    cells = []
                    for par in ("hang_depth", "load_mass"):
                        for measure in ("energy", "amplitude"):
                            w = next((w for w in ws if (w["profile"], w["model"], w["parameter"], w["measure"])
                                      == (prof, model, par, measure)), None)
                            cells.append("" if w is None else
                                         f"{'≥ ' if w['censored'] else ''}{w['width']:.3f} "
                                         f"({w['low']:.2f}–{w['high']:.2f})")
                    lines.append(f"| {prof} | {model} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def figures(studies: list[PhaseStudy], out: Path, machine: Machine) -> list[Path]:
    """``profiles_<phase>.png`` (r, ṙ, r̈ of every profile, in the drive's unit: m or rad) and
    ``load_energy_<phase>.png`` (E_load over time, one panel per evaluated model); ``machine`` gives
    each drive's unit."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    colours = COLOURS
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


def sensitivity_figure(study: PhaseStudy, out: Path) -> Path:
    """``sensitivity_<phase>.png``: residual (% of the cycloid's) against hang depth and load mass, one row
    per model, one line per profile; the dotted line is the 5 % level of the insensitivity width."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows_ = study.sensitivity
    models = list(dict.fromkeys(r["model"] for r in rows_))
    fig, axes = plt.subplots(len(models), 2, figsize=(9, 2.8 * len(models)), squeeze=False, sharey=True)
    for i, model in enumerate(models):
        for j, (par, xlabel) in enumerate((("hang_depth", "hang depth / nominal"), ("load_mass", "load mass / nominal"))):
            ax = axes[i, j]
            for prof in dict.fromkeys(r["profile"] for r in rows_):
                pts = sorted((r["factor"], r["ratio_to_cycloidal"]) for r in rows_
                             if (r["model"], r["parameter"], r["profile"]) == (model, par, prof))
                ax.semilogy([p[0] for p in pts], [max(100 * p[1], 1e-8) for p in pts], "o-", ms=3,
                            color=COLOURS.get(prof), label=prof)
            for level in (WIDTH_LEVEL, WIDTH_LEVEL**2):  # 5 % of the energy, 5 % of the amplitude
                ax.axhline(100 * level, color="k", lw=0.7, ls=":")
            if par == "load_mass" and any(r["parameter"] == par for r in rows_):
                ax.set_xscale("log")
            ax.set_xlabel(xlabel)
            ax.grid(alpha=0.3, which="both")
        axes[i, 0].set_ylabel(f"{model}: residual, % of cycloid")
    axes[0, 0].legend(fontsize=7, ncol=3)
    axes[0, 0].set_title(f"{study.phase}: sensitivity to modelling error")
    fig.tight_layout()
    path = out / f"sensitivity_{study.phase}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_study(studies: list[PhaseStudy], out: Path, meta: dict, machine: Machine,
                cycle: list[dict] | None = None) -> dict:
    """Every file of an ``optimize`` run of ``machine`` into ``out``; returns a summary (also ``optimization.json``).
    ``cycle``: the whole-cycle check's rows (:func:`~cranegen.study.antisway.cycle_check.whole_cycle`)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = [r for st in studies for r in rows(st)]
    files = [write_table(out / "antisway.csv", table)]
    sens = [r for st in studies for r in st.sensitivity]
    widths = insensitivity_widths(sens) if sens else []
    text = markdown(studies, table, widths)
    if cycle:
        text += "\n" + "\n".join(cycle_markdown(cycle))
        files.append(write_table(out / "cycle.csv", cycle, CYCLE_COLUMNS))
    write_atomic(out / "antisway.md", text)
    files.append(out / "antisway.md")
    if sens:
        files.append(write_table(out / "sensitivity.csv", sens, SENSITIVITY_COLUMNS))
        files.append(write_table(out / "insensitivity.csv", widths, WIDTH_COLUMNS))
        files += [sensitivity_figure(st, out) for st in studies if st.sensitivity]
    for name in dict.fromkeys(n for st in studies for n in st.profiles):
        profs = [st.profiles[name] for st in studies if name in st.profiles]
        design = next((st.optimization[name]["design"] for st in studies if name in st.optimization),
                      [studies[0].design.split(",")[0]])
        files.append(dp.write_profiles(out / f"drives_{name}.json", profs, profile=name,
                                       design_model="+".join(design), **meta))
    files += figures(studies, out, machine)
    summary = {"phases": {st.phase: {"optimization": st.optimization, "mode": st.mode, "window_s": st.window_s}
                          for st in studies}, "table": table, "insensitivity": widths, **meta}
    if cycle:
        summary["cycle"] = cycle
    write_atomic(out / "optimization.json", to_json(summary))
    files.append(out / "optimization.json")
    summary["files"] = [p.name for p in files]
    return summary
