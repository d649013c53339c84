"""The engine: runs generated code — compile cache, back ends, statics, RK4.

:mod:`.variant` binds a generated module's functions to a back end on first
use (:mod:`.backends`: compiled C through ctypes, or CasADi's virtual machine
where there is no compiler); :mod:`.compiler` compiles the C units into a
content-keyed cache; :mod:`.statics` (on :mod:`.newton`) finds the
equilibrium a run starts from, :mod:`.initial` a start other than rest;
:mod:`.integrate` steps RK4 in compiled blocks into a
:class:`~.integrate.Run`, :mod:`.batched` many runs through the batched
block, :mod:`.driven` runs of a drive profile given as data (its compiled
loop ``driven_block.c``).  It reads only what a generated module declares:
it imports the generated package and the shared modules, never SymPy, the
model or the code generator (one lazy exception, the no-compiler fallback's),
nor the study or the command line (``tests/test_layers.py``).
"""
