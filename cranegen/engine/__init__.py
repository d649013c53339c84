"""The engine: runs generated code — compile cache, back ends, statics, RK4.

One entry point runs a model: :func:`run` (one run) and :func:`run_many`
(many runs through the batched block), with the grid and the stop settings
explicit (:class:`Grid`, :class:`Stop`; :mod:`.run`), returning a
:class:`~.integrate.Run`.  Behind it, :mod:`.integrate` steps the law's RK4
in compiled blocks and keeps the record, :mod:`.batched` steps many runs in
the batched block, :mod:`.driven` runs of a drive profile given as data (its
compiled loop ``driven_block.c``).  :mod:`.variant` binds a generated
module's functions to a back end on first use (:mod:`.backends`: compiled C
through ctypes, or CasADi's virtual machine where there is no compiler);
:mod:`.compiler` compiles the C units into a content-keyed cache;
:mod:`.statics` (on :mod:`.newton`) finds the equilibrium a run starts from,
:mod:`.initial` a start other than rest.  It reads only what a generated
module declares: it imports the generated package and the shared modules,
never SymPy, the model or the code generator (one lazy exception, the
no-compiler fallback's), nor the study or the command line
(``tests/test_layers.py``).
"""

from .integrate import Run, RunStatus
from .run import Grid, Stop, run, run_many

__all__ = ["Grid", "Run", "RunStatus", "Stop", "run", "run_many"]
