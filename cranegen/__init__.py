"""cranegen — derive, compile and simulate the dynamics of a knuckle-boom crane with its load.

Layers, imports pointing one way: :mod:`cranegen.spec` (the model as data)
← :mod:`cranegen.codegen` (SymPy derivation, CasADi lowering, C and Python
emission) ← the generated modules (``cranegen.generated``) ←
:mod:`cranegen.engine` (compile cache, back ends, statics, RK4) ←
:mod:`cranegen.study` (scenarios, indicators, tables, figures, report,
calibration, sweeps) ← :mod:`cranegen.cli`.  README.md shows the tree.
"""

__version__ = "0.1.0"
