"""`cranegen sweep` on Dask: the sweep file, the runs on the workers, the result store."""
