"""The code generator: a model in, a generated package out (C units and a Python module per load variant).

The stages, one module each, in the order :func:`.build.build` runs them:
describe (:mod:`cranegen.model.describe`) → derive (:mod:`.derive`: SymPy's
Lagrange equations in the block form ``M q̈ + Cᵀλ = f``, ``C q̈ = d``, from one
module per contribution — :mod:`.kinematics`, :mod:`.energies`, :mod:`.crba`,
:mod:`.rnea`, :mod:`.supports`, :mod:`.ropes`, :mod:`.constraints`,
:mod:`.drives`, …) → lower (:mod:`.lower`, SymPy → CasADi ``SX``;
:mod:`.function_registry` registers the named functions ``<variant>_<role>``)
→ emit (:mod:`.emit`: C by CasADi and the files of ``templates/``, with
:mod:`.batch_lanes` for the batched unit); the engine compiles on first use.
It imports the model, the shared modules, SymPy and CasADi; never the
engine, the study or the command line.  Nothing imports it at run time but
the engine's no-compiler fallback (``tests/test_layers.py``).
"""
