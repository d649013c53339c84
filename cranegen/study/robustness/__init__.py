"""How far δ moves under the cycle's timing and the assumed parameters, and its figures.

:mod:`.study` runs the calibration's equally good fits, a Latin hypercube of
the assumed parameters and one parameter at a time as sweeps, and says which
statements of the nominal tables hold over the range; :mod:`.figures` draws
the ranges and the tornado.  Builds on the rooms ``cycle``, ``sweep`` and
``calibration``.
"""
