"""One work cycle: the machine a package declares, the scenario, the run, its indicators and its files.

The floor of the study: :mod:`.machine` (what a generated package
declares), :mod:`.scenario` (the cycle and run settings, TOML files) and
:mod:`.motion`, :mod:`.simulation` (a scenario → parameters → the engine's
run), :mod:`.indicators` (E_max, Ē, Ê per phase), :mod:`.results` (a run's
files), :mod:`.profiles` (drive profiles as data), :mod:`.convergence` (the
step study), wind and gusts, the stability of a run on one-sided pads,
progress.  Builds on no other room: it imports
the engine, the generated package and the shared modules only.
"""
