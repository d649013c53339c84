"""Sobol indices of the paper's table cells over the assumed parameters (``cranegen sensitivity``).

:mod:`.plan` reads the sensitivity file, :mod:`.study` samples, runs and
analyses (growing the sample until the indices are sure enough),
:mod:`.figures` draws them.  Builds on the rooms ``cycle``, ``sweep`` and
``robustness`` (whose assumed parameters and ranges it samples).
"""
