"""cranegen — derive, compile and simulate the dynamics of a knuckle-boom crane with its load.

Pipeline: :mod:`cranegen.model` (data) → :mod:`cranegen.derive` (SymPy) →
:mod:`cranegen.functions` / :mod:`cranegen.lower` (CasADi) →
:mod:`cranegen.emit` (C and Python) → :mod:`cranegen.compile` (shared library);
the runtime in :mod:`cranegen.runtime` solves the statics and integrates.
"""

__version__ = "0.1.0"
