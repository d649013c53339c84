"""``cranegen loadchart MODEL -o DIR [--dynamic [PHASE]]``: the load chart of a machine on one-sided pads (docs/stability.md)."""

from __future__ import annotations

import time
from pathlib import Path

from ..errors import UserError
from ..files import writable_dir
from .options import _print_json, _say


def _grid(text: str, option: str, low: float, high: float, unit: str) -> list[float]:
    """``"a:b:n"`` (n values from a to b) or ``"v1,v2,..."``, each within ``[low, high]``."""
    import numpy as np

    try:
        if ":" in text:
            a, b, n = text.split(":")
            values = list(np.linspace(float(a), float(b), int(n)))
            if int(n) < 1:
                raise ValueError
        else:
            values = [float(v) for v in text.split(",")]
    except ValueError:
        raise UserError(f"{option}: {text!r} is not a grid (allowed: START:STOP:COUNT or V1,V2,..., in {unit})") from None
    bad = [v for v in values if not (low <= v <= high)]
    if bad:
        raise UserError(f"{option}: {bad[0]:g} {unit} is outside [{low:g}, {high:g}] {unit} (allowed: values in it)")
    return [round(v, 9) for v in values]


def cmd_loadchart(args) -> int:
    from ..packages import resolve
    from ..study.cycle.machine import Machine

    if args.factor is not None and not args.factor >= 1.0:
        raise UserError(f"--factor: {args.factor:g} is below 1 (allowed: a margin >= 1, e.g. 1.176 = 1/0.85)")
    scheduler = getattr(args, "scheduler", None)
    if scheduler is not None:
        from ..study.sweep.run import scheduler_address

        scheduler = scheduler_address(scheduler)  # before anything is made
    folder = resolve(args.model, None, log=lambda text: _say(args, text))
    machine = Machine.load(folder)
    if args.variant not in machine.variants:
        raise UserError(f"--variant: unknown variant {args.variant!r} (allowed: {', '.join(machine.variants)})")
    module = machine.module(args.variant)
    angles = _grid(args.slew, "--slew", -360.0, 360.0, "deg")
    telescopes = _grid(args.telescope, "--telescope", 0.0, 2.25, "m")
    motion = None
    if getattr(args, "dynamic", None) is not None:
        from ..study.stability.motion import motion_of

        motion = motion_of(machine, args.variant, args.dynamic)
    factor = args.factor or 1 / 0.85
    out = writable_dir(Path(args.out), "-o/--out")
    t0 = time.perf_counter()
    rows = _chart(args, machine, module, angles, telescopes, factor, out, motion, scheduler)
    files = _write(args, module, rows, factor, out, motion)
    if args.json:
        _print_json({"out": str(out), "factor": factor, "mode": rows[0]["mode"] if rows else None,
                     "seconds": round(time.perf_counter() - t0, 1), "points": rows})
        return 0
    _say(args, f"loadchart: {len(rows)} points in {time.perf_counter() - t0:.1f} s; wrote "
               + ", ".join(str(f) for f in files))
    return 0


def _chart(args, machine, module, angles, telescopes, factor, out, motion, scheduler):
    """The chart's rows: on a dask cluster (the sweep engine's) unless ``--workers 1``."""
    from ..study.stability.loadchart import load_chart

    progress = not args.quiet and not args.json
    p = module.parameters()
    workers = getattr(args, "workers", None)
    if workers == 1 and scheduler is None:
        return load_chart(module, p, angles, telescopes, factor, out, progress, motion)
    from ..study.sweep.run import dask_client
    from ..study.sweep.worker import WarmUp

    with dask_client(workers, scheduler) as client:
        client.register_plugin(WarmUp([args.variant], machine.directory, ignore_sigint=scheduler is None),
                               name=WarmUp.name)
        return load_chart(module, p, angles, telescopes, factor, out, progress, motion, client,
                          None if machine.directory is None else str(machine.directory))


def _write(args, module, rows, factor, out, motion) -> list:
    """``loadchart.csv`` and the figures (``loadchart-<phase>.*`` for a dynamic chart)."""
    from ..study.stability.loadchart import plot, polar_margins, write_csv

    stem = "loadchart" if motion is None else f"loadchart-{motion.phase}"
    what = "static load chart" if motion is None else f"dynamic load chart (min margin through {motion.phase})"
    p = module.parameters()
    csv = write_csv(rows, out / f"{stem}.csv")
    polar = polar_margins(module, p, rows, args.polar_mass)
    figures = plot(rows, polar, args.polar_mass, factor, out, f"{module.MODEL_NAME}, {args.variant}: {what}", stem)
    return [csv, *figures]
