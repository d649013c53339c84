"""Sobol indices of the paper's table cells over the assumed parameters (``cranegen sensitivity``).

:mod:`.plan` reads the sensitivity file; two methods: :mod:`.pce_study`
runs one Sobol' design and fits a polynomial-chaos surrogate per cell
(:mod:`.pce`: LARS, Q², indices and bootstrap), :mod:`.study` is SALib's
Saltelli estimator (both grow the sample until the indices are sure enough);
:mod:`.compare` puts a Saltelli study beside a PCE one, :mod:`.pce_report`
writes the PCE tables, :mod:`.figures` draws both, and :mod:`.benchmarks`
holds the functions with known indices they are checked on.  Builds on the rooms ``cycle``, ``sweep``,
``calibration`` (the paper's load masses) and ``robustness`` (whose assumed
parameters and ranges it samples).
"""
