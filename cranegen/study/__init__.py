"""What a person asks of runs, in rooms: one package per job, each built on the rooms below it.

``cycle`` (one work cycle: the machine, the scenario, the run, its
indicators and files) is the floor; ``sweep`` runs many cycles on Dask;
``calibration`` fits the cycle to the paper's lumped-mass numbers;
``paper`` makes the paper's tables and figures (and ``cranegen compare``);
``robustness`` and ``sensitivity`` measure how far the tables move under what
the paper does not say, ``modelform`` how the loads' structural alternatives
move them; ``antisway`` designs drive profiles against the load's swing;
``stability`` draws a load chart on one-sided pads; ``view`` draws runs and
models; ``fmu`` packs a variant as an FMU.  The study reads the generated modules and runs them through the
engine: it imports the engine, the generated package and the shared modules,
never SymPy, the model or the code generator, and a room imports only the
rooms it builds on (``ROOMS`` of ``tests/test_layers.py``; each room's
docstring names them).
"""
