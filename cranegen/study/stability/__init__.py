"""`cranegen loadchart`: the static and dynamic load charts of a machine on one-sided pads (docs/stability.md).

:mod:`.chart` finds the rated load at each point of radius × slewing angle
by bisection on the tipping margin (static equilibria); :mod:`.motion` gives
the smallest margin through a motion (the dynamic chart); :mod:`.rounds` runs
every point's bisection step as one batch per round on the sweep engine's
dask cluster, resumable; :mod:`.loadchart` writes the chart's files;
:mod:`.convergence` is RK4's step error across a pad's touch-down.  (The
stability of a run — pad forces, lift-offs, the tipping margin — is the
``cycle`` room's.)  Builds on the room ``cycle``; the command takes the
sweep's cluster.
"""
