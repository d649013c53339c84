"""cranegen — derive, compile and simulate the dynamics of a knuckle-boom crane with its load.

Layers, imports pointing one way: :mod:`cranegen.model` (the model as data)
← :mod:`cranegen.codegen` (SymPy derivation, CasADi lowering, C and Python
emission) ← the generated modules (``cranegen.generated``) ←
:mod:`cranegen.engine` (compile cache, back ends, statics, RK4) ←
:mod:`cranegen.study` (scenarios, indicators, tables, figures, report,
calibration, sweeps) ← :mod:`cranegen.cli`.  README.md shows the tree.
:func:`load` returns a generated package (built-in, a folder, or a model file).
"""

__version__ = "0.1.0"


def load(path=None):
    """The generated package of ``path``: None (the built-in crane), a folder written by
    ``cranegen build --model FILE -o DIR``, or a model file (built once into the cache).
    Its modules are attributes: ``cranegen.load("my-crane").lumped`` (see :mod:`cranegen.packages`)."""
    from .packages import load as load_package

    return load_package(path)
