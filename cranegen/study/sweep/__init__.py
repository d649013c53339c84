"""`cranegen sweep` on Dask: the sweep file, the runs on the workers, the result store.

:mod:`.plan` reads a sweep file into runs, each named by a hash of what it
computes; :mod:`.run` sends them to a Dask cluster in batches, :mod:`.worker`
runs one batch (four runs at a time through the batched block), :mod:`.store`
keeps the rows as they arrive.  Builds on the room ``cycle``.
"""
