"""`cranegen fmu`: an FMI 2.0 Co-Simulation FMU of one generated variant (docs/fmu.md).

Builds on nothing but the engine: the FMU is made from the generated
module's declarations and C units (never SymPy or the model), the C step
API and FMI wrapper of ``templates/fmu/``, and ``engine/driven_block.c``,
compiled by :func:`cranegen.engine.compiler.compile_bundle`.

- :mod:`.variables`: the FMU's variables and their value references
- :mod:`.description`: ``modelDescription.xml`` and the C headers rendered from the same list
- :mod:`.build`: the sources, the library and the reproducible zip

Builds on no other room.
"""

from .build import build_fmu, fmu_sources

__all__ = ["build_fmu", "fmu_sources"]
