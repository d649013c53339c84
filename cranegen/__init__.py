"""cranegen — derive, compile and simulate the dynamics of a knuckle-boom crane with its load.

Pipeline: :mod:`cranegen.spec.model` (data) → :mod:`cranegen.codegen.derive` (SymPy) →
:mod:`cranegen.codegen.functions` / :mod:`cranegen.codegen.lower` (CasADi) →
:mod:`cranegen.codegen.emit` (C and Python) → :mod:`cranegen.engine.compile` (shared library);
the runtime in :mod:`cranegen.runtime` solves the statics and integrates.
"""

__version__ = "0.1.0"
