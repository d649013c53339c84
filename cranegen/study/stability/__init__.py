"""`cranegen loadchart`: the static load chart of a machine on one-sided pads (docs/stability.md).

:mod:`.chart` finds the rated load at each point of radius × slewing angle
by bisection on the tipping margin; :mod:`.loadchart` writes the chart's
files, resumable.  (The stability of a run — pad forces, lift-offs, the
tipping margin — is the ``cycle`` room's.)  Builds on the room ``cycle``.
"""
