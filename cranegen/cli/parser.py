"""The argument parser of ``cranegen``: every command and its options."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import __version__
from ..generated import VARIANTS  # data only: no CasADi, no SymPy
from .fmu_command import fmu_parser
from .options import (_Parser, _assignment, _common, _count, _keep_options, _model_options, _positive,
                      _folder, _power_of_two, _scenario_options, _workers_option)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="cranegen", description="Derive, compile and simulate the dynamics of a knuckle-boom crane "
                                             "with three load models (Materials 2022, 15, 8156).",
                epilog="Exit codes: 0 ok, 1 build --check found differences, 2 bad input, 3 numerical failure "
                       "(partial results kept), 130 interrupted, 70 internal error.")
    p.add_argument("--version", action="version", version=f"cranegen {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    b = sub.add_parser("build", help="regenerate generated/, or build a model file into a package (derive, lower, "
                                     "emit)")
    b.add_argument("--check", action="store_true", help="build into a temporary folder and fail if anything differs")
    b.add_argument("-o", "--out", type=_folder, metavar="DIR",
                   help="output folder (default: the project's generated/; required with --model)")
    _model_options(b, generated=False)
    _common(b)

    d = sub.add_parser("describe", help="print the kinematic tree, supports, ropes, cut joints and drives")
    d.add_argument("variant", help=f"load variant: {', '.join(VARIANTS)} for the built-in crane")
    _model_options(d)
    _common(d)

    s = sub.add_parser("simulate", help="statics, then the work cycle with RK4; writes timeseries and summary")
    s.add_argument("variant", help=f"load variant: {', '.join(VARIANTS)} for the built-in crane")
    _model_options(s)
    s.add_argument("--mass", type=_positive("kg"), metavar="KG", help="load mass in kg (default: the model's, 1000 for the paper's crane)")
    _scenario_options(s)
    s.add_argument("--step", type=_positive("s"), metavar="H", help="RK4 step in s (default 1e-3 lumped, 1e-4 rigid)")
    s.add_argument("--drives", type=Path, metavar="FILE",
                   help="drive profile file (JSON, as `cranegen optimize` writes): its drives follow it, the "
                        "others the scenario's law")
    s.add_argument("-o", "--out", type=_folder, metavar="DIR",
                   help="output folder (default results/<model>/<variant>_<mass>kg)")
    s.add_argument("--plot", action="store_true", help="also draw DIR/signals.png (as `cranegen plot DIR`)")
    _keep_options(s)
    _common(s)

    op = sub.add_parser("optimize", help="anti-sway drive profiles: optimise a phase's drive on one load model "
                                         "or the worst case over several (CasADi + IPOPT), compare with "
                                         "cycloidal, ZV, ZVD and EI on every model")
    op.add_argument("phase", help="lifting, telescoping, lowering, rotation, or all (each in turn)")
    op.add_argument("--design", default="lumped", metavar="VARIANT[,VARIANT...]",
                    help="load model(s) the profile is optimised on (default lumped); several, comma-separated: "
                         "the profile `robust` minimises the worst case over them, and `optimized` is the design "
                         "on the first alone")
    op.add_argument("--uncertain", action="append", default=[], metavar="NAME=±P%",
                    help="an uncertain parameter of the robust design (repeatable; e.g. hang_depth=±20%%): the "
                         "design also covers NAME at (1 ± P/100) times nominal on every design model")
    op.add_argument("--start", choices=("cycloid", "zvd", "best"), default="cycloid",
                    help="start of IPOPT: the cycloid's spline fit (default), the ZVD-shaped cycloid "
                         "compressed onto the window, or best: both, keeping the lower objective")
    op.add_argument("--design-step", type=_positive("s"), default=1e-3, metavar="S",
                    help="RK4 step of the design runs and sensitivity curves, s (default 0.001; the table's "
                         "evaluation runs at the scenario's step)")
    op.add_argument("--phase-start", choices=("rest", "cycle"), default="rest",
                    help="where each phase's move starts: rest (default): in the static equilibrium, rest to "
                         "rest; cycle: where the cycle leaves the crane, the earlier phases run on the profiles "
                         "designed before (with all; the scenario's law otherwise), so a design also stills "
                         "the swing they leave")
    op.add_argument("--sensitivity", type=_count(0), default=None, metavar="N",
                    help="sensitivity curves (rest to rest) with N points each in hang depth (0.7-1.3x) and "
                         "load mass (0.5-2x), N made odd; 0: none (default 7; 0 with --phase-start cycle)")
    op.add_argument("--evaluate", nargs="+", metavar="VARIANT",
                    help="load models every profile is run on (default: all variants)")
    op.add_argument("--objective", choices=("residual", "time"), default="residual",
                    help="residual: least residual swing energy in the scenario's window (default); time: the "
                         "shortest window whose residual is at most --bound on every design model")
    op.add_argument("--bound", type=_positive("J"), metavar="J",
                    help="with --objective time: residual energy allowed, J (default 1 %% of the cycloid's "
                         "on each design model)")
    op.add_argument("--max-iter", type=_count(), default=200, metavar="N",
                    help="IPOPT iterations, at most (default 200; the solves converge in 30-100)")
    _model_options(op)
    _scenario_options(op)
    op.add_argument("-o", "--out", type=_folder, required=True, metavar="DIR", help="output folder")
    _common(op)

    r = sub.add_parser("report", help="the six cases of the paper: tables 2-4 and figures 3-8")
    _model_options(r)
    _scenario_options(r)
    r.add_argument("-o", "--out", type=_folder, metavar="DIR",
                   help="output folder (default results/<model>/, e.g. results/paper-crane/)")
    _workers_option(r, "parallel runs (processes), at least 1 (default: number of cores)")
    r.add_argument("--masses", type=_positive("kg"), nargs="+", metavar="KG",
                   help="load masses to run, kg (default 1000 2000: the paper's)")
    r.add_argument("--variants", nargs="+", metavar="VARIANT", help="load variants to run (default: every one)")
    _keep_options(r)
    _common(r)

    cm = sub.add_parser("compare", help="Tables 2-4 (eq. (7) deviations) between any runs, against a reference "
                                         "run")
    cm.add_argument("runs", nargs="+", metavar="[LABEL=]DIR",
                    help="run folders (cranegen simulate -o DIR, or a report's runs/<case>); LABEL names a run "
                         "(default: its load variant)")
    cm.add_argument("--reference", metavar="LABEL",
                    help="the run (label) the deviations are taken from, in each load-mass group (default: the "
                         "run whose load is the lumped mass, else the first run)")
    cm.add_argument("--any-cycle", action="store_true",
                    help="compare runs of different cycles (phase windows, law, strokes) anyway")
    cm.add_argument("-o", "--out", type=_folder, metavar="DIR",
                    help="also write table2-4.csv, tables.md and the figures (PNG: kinetic energy per load mass, "
                         "E_max, E_mean, E_dev per phase, the eq. (7) deltas) here")
    _common(cm)

    sc = sub.add_parser("scenario", help="the default scenario as TOML, to start a file from")
    what = sc.add_mutually_exclusive_group(required=True)
    what.add_argument("--print-default", action="store_true", help="write the default scenario to stdout")
    what.add_argument("--check", type=Path, metavar="FILE", help="validate a scenario file")
    _model_options(sc)
    _common(sc, json_flag=False)

    c = sub.add_parser("calibrate", help="fit the cycle's unknowns to the paper's lumped-mass numbers (Tables 2-4)")
    _scenario_options(c)
    _model_options(c)
    c.add_argument("--targets", metavar="LIST", default="all",
                   help="which of the paper's 30 numbers: comma-separated filters E_max|E_mean|E_dev, 1000|2000, "
                        "p1..p5 or phase names (default all)")
    c.add_argument("--samples", type=_count(), default=128, metavar="N",
                   help="Sobol cycles of the space-filling stage (default 128)")
    c.add_argument("--starts", type=_count(), default=3, metavar="N",
                   help="least-squares refinements, from the committed calibration and the best samples (default 3)")
    c.add_argument("--iterations", type=_count(), default=15, metavar="N",
                   help="least-squares evaluations per pass (default 15)")
    c.add_argument("--rounds", type=_count(), default=3, metavar="N",
                   help="joint passes: the first unweighted, then towards the worst error (default 3)")
    c.add_argument("--band-fits", type=_count(), default=8, metavar="N",
                   help="fits the sphere and box are run through for the prediction band (default 8)")
    c.add_argument("--seed", type=int, default=1, help="seed of the Sobol sample (default 1)")
    c.add_argument("--emphasis", type=_assignment, action="append", default=[], metavar="INDICATOR=W",
                   help="start the joint pass with weight W on the targets of E_max, E_mean or E_dev (default 1)")
    c.add_argument("--joint-only", action="store_true",
                   help="refine the starts jointly only, without the causal pass (e.g. from a good calibration)")
    where = c.add_mutually_exclusive_group()
    _workers_option(where, "worker processes of the local dask cluster, at least 1 (default: number of cores; "
                           "1: in this process)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler, e.g. tcp://host:8786")
    c.add_argument("--write-model", type=Path, metavar="FILE",
                   help="also write the calibrated model file for the best fit (cranegen/model/models/"
                        "paper-crane-calibrated.toml makes it the default; then `cranegen build`)")
    c.add_argument("-o", "--out", type=_folder, default=Path("results/calibration"), metavar="DIR",
                   help="output folder; a rerun into it reuses its runs (default results/calibration)")
    _common(c)

    cv = sub.add_parser("convergence", help="indicators at h = 1e-3 ... 5e-5: which step does a question need")
    cv.add_argument("variant", help=f"load variant: {', '.join(VARIANTS)} for the built-in crane")
    _model_options(cv)
    cv.add_argument("--mass", type=_positive("kg"), metavar="KG", help="load mass in kg (default: the model's, 1000 for the paper's crane)")
    cv.add_argument("--steps", type=_positive("s"), nargs="+", metavar="H", default=[1e-3, 5e-4, 2e-4, 1e-4, 5e-5],
                    help="steps in s (default 1e-3 5e-4 2e-4 1e-4 5e-5)")
    _scenario_options(cv)
    cv.add_argument("-o", "--out", type=_folder, metavar="DIR",
                    help="also write the table as convergence.csv and convergence.json in this folder")
    _common(cv)

    sw = sub.add_parser("sweep", help="many runs from a sweep file on a dask cluster; results in DIR/runs.parquet")
    sw.add_argument("spec", type=Path, metavar="SPEC.toml", help="sweep file (see docs/sweep.md)")
    sw.add_argument("-o", "--out", type=_folder, required=True, metavar="DIR",
                    help="results folder; a second sweep into it runs only the runs it does not hold")
    where = sw.add_mutually_exclusive_group()
    _workers_option(where, "worker processes of the local dask cluster, at least 1 (default: number of cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler, e.g. tcp://host:8786")
    where.add_argument("--cluster", choices=["slurm"],
                       help="start the workers in batch jobs (dask-jobqueue): --cluster-jobs N, --cluster-option ...")
    sw.add_argument("--cluster-option", action="append", metavar="NAME=VALUE",
                    help="a keyword of the jobs (dask_jobqueue.SLURMCluster), repeatable: queue=debug, cores=4, "
                         "processes=4, memory=8GB, walltime=02:00:00, account=...")
    sw.add_argument("--cluster-jobs", type=_count(), metavar="N", help="batch jobs to start with --cluster (default 1)")
    sw.add_argument("--keep-timeseries", action="store_true", help="also write DIR/timeseries/<run_id>.npz per run")
    sw.add_argument("--run-timeout", type=_positive("s"), metavar="S",
                    help="wall-clock seconds a run may take; it then stops as 'timeout' and a rerun retries it")
    _model_options(sw)
    _common(sw)

    mf = sub.add_parser("model-form", help="how the loads hang: the structural alternatives against the paper's "
                                           "Discussion (sweeps on dask; docs/model-form.md)")
    mf.add_argument("-o", "--out", type=_folder, required=True, metavar="DIR",
                    help="results folder (one resumable sweep inside it; a rerun runs only what is missing)")
    mf.add_argument("--alternatives", metavar="LIST",
                    help="comma-separated alternatives to run (default all: top-at-lumped, same-centre, "
                         "bottom-at-lumped, same-rope-length, top-at-lumped-turned, top-at-lumped-stiff-base)")
    where = mf.add_mutually_exclusive_group()
    _workers_option(where, "worker processes of the local dask cluster, at least 1 (default: number of cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler, e.g. tcp://host:8786")
    _scenario_options(mf)
    _common(mf)

    rb = sub.add_parser("robustness", help="how far the deviations of Tables 2-4 move under the timing and the "
                                           "assumed parameters (sweeps on dask)")
    rb.add_argument("-o", "--out", type=_folder, required=True, metavar="DIR",
                    help="results folder (one resumable sweep per study inside it)")
    rb.add_argument("--samples", type=_count(minimum=2), default=200, metavar="N",
                    help="Latin-hypercube samples of the assumed parameters, at least 2 (default 200)")
    rb.add_argument("--timing-samples", type=_count(), default=30, metavar="N",
                    help="calibration fits the timing study runs, at most (default 30, i.e. all the calibration "
                         "kept: 8 in the committed one; each runs every variant at both masses)")
    rb.add_argument("--tornado-parameters", nargs="+", metavar="NAME",
                    help="parameters the tornado varies one at a time (default: every assumed one, 17 for the "
                         "paper's crane; each costs 2 x variants runs), e.g. hang_depth rope_EA")
    rb.add_argument("--seed", type=_count(minimum=0), default=1, metavar="N", help="random seed (default 1)")
    where = rb.add_mutually_exclusive_group()
    _workers_option(where, "worker processes of the local dask cluster, at least 1 (default: number of cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler, e.g. tcp://host:8786")
    _model_options(rb)
    _scenario_options(rb)
    _common(rb)
    _see_parsers(sub)
    fmu_parser(sub)

    se = sub.add_parser("sensitivity", help="Sobol indices of every cell of Tables 2-4 over the assumed parameters "
                                            "(SALib, sweeps on dask; resumable)")
    se.add_argument("spec", type=Path, metavar="SPEC.toml", nargs="?",
                    help="sensitivity file (see docs/sensitivity.md; default: every default)")
    se.add_argument("-o", "--out", type=_folder, required=True, metavar="DIR",
                    help="results folder; the same command again continues the study in it")
    se.add_argument("--samples", type=_power_of_two(), metavar="N",
                    help="the first round's N, a power of 2 from 2 to 1048576: design points (pce) or base "
                         "samples (saltelli: N·(D+2) points for D parameters); each point runs every load model at "
                         "every mass; without --max-samples the only round, a fixed budget (default: the file's "
                         "n_start, 128 for pce and 64 for saltelli, doubled up to n_max)")
    se.add_argument("--method", choices=("pce", "saltelli"), default=None,
                    help="pce: a sparse polynomial-chaos surrogate per cell on one Sobol' design (indices from its "
                         "coefficients, bootstrap intervals, leave-one-out Q²); saltelli: SALib's sampling "
                         "estimator (default: the file's method, else pce)")
    se.add_argument("--compare", type=Path, metavar="DIR",
                    help="pce only: a Saltelli study's folder (or its sensitivity.csv) whose indices stand beside "
                         "the surrogate's, e.g. docs/sensitivity/saltelli")
    se.add_argument("--max-samples", type=_power_of_two(), metavar="N",
                    help="the largest N the study grows to, a power of 2 from 2 to 1048576, at least the first "
                         "round's (default: the file's n_max, 1024; with --samples alone, that N)")
    where = se.add_mutually_exclusive_group()
    _workers_option(where, "worker processes of the local dask cluster, at least 1 (default: number of cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler, e.g. tcp://host:8786")
    _model_options(se)
    _common(se)
    return p


def _see_parsers(sub) -> None:
    an = sub.add_parser("animate", help="the crane in motion: recorded runs overlaid in one offline HTML page")
    an.add_argument("runs", nargs="+", type=Path, metavar="RUN",
                    help="run folders (cranegen simulate -o DIR, or a report's runs/<case>)")
    an.add_argument("-o", "--out", type=Path, required=True, metavar="FILE.html", help="the HTML file to write")
    an.add_argument("--fps", type=_positive("frames per simulated second"), default=10.0, metavar="N",
                    help="frames per simulated second (default 10; the file grows with it)")
    _model_options(an)
    _common(an)
    vw = sub.add_parser("view", help="a model's geometry at its static equilibrium: HTML (names on hover) and PNG")
    vw.add_argument("model_file", nargs="?", metavar="MODEL",
                    help="a model file, or the name of a shipped one (default: the paper's crane)")
    vw.add_argument("--generated", type=Path, metavar="DIR",
                    help="a package written by `cranegen build --model FILE -o DIR` instead of MODEL")
    vw.add_argument("--variant", action="append", metavar="VARIANT",
                    help="a load variant to draw, repeatable (default: every variant, overlaid)")
    vw.add_argument("-o", "--out", type=Path, metavar="FILE.html",
                    help="the HTML file; the PNG goes beside it (default results/<model>/view.html)")
    _common(vw)
    lc = sub.add_parser("loadchart", help="the load chart of a machine on one-sided pads, static or through a "
                                          "motion: rated load over radius x slewing angle (docs/stability.md)")
    lc.add_argument("model", type=Path, metavar="MODEL", help="a model file with one-sided supports")
    lc.add_argument("-o", "--out", type=_folder, metavar="DIR", required=True, help="output folder")
    lc.add_argument("--variant", default="lumped", help="the load variant (default lumped)")
    lc.add_argument("--factor", type=float, metavar="F",
                    help="the margin the rated load keeps (default 1/0.85: 85 %% of the tipping load)")
    lc.add_argument("--slew", default="0:315:8", metavar="GRID", help="slewing angles psi1, deg (default 0:315:8)")
    lc.add_argument("--telescope", default="0:2.25:8", metavar="GRID",
                    help="telescope extensions z4, m, which set the radius (default 0:2.25:8)")
    lc.add_argument("--polar-mass", type=_positive("kg"), default=2000.0, metavar="KG",
                    help="the load of the polar margin plot (default 2000 kg)")
    lc.add_argument("--dynamic", nargs="?", const="rotation", metavar="PHASE",
                    help="the dynamic chart: the smallest margin through PHASE's drives moving from each grid "
                         "point (default rotation); without it the static chart")
    where = lc.add_mutually_exclusive_group()
    _workers_option(where, "worker processes of the local dask cluster, at least 1 (default: number of cores; "
                           "1: in this process)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler, e.g. tcp://host:8786")
    _common(lc)

    pl = sub.add_parser("plot", help="figures of a run: load kinetic energy, sway, tensions, support and drive "
                                     "forces, with the phases shaded")
    pl.add_argument("runs", nargs="+", type=Path, metavar="RUN", help="run folders, overlaid")
    pl.add_argument("--signal", action="append", metavar="NAME",
                    help="plot these recorded columns instead (repeatable; names in docs/outputs.md)")
    pl.add_argument("-o", "--out", type=_folder, metavar="DIR",
                    help="folder for the PNG files (default: the first run's folder)")
    _model_options(pl)
    _common(pl)
