"""The work cycle fitted to the paper's 30 lumped-mass numbers: what may move, the search, the committed fit.

:mod:`.targets` holds the paper's numbers (``paper-lumped.csv``),
:mod:`.unknowns` what may move and how far, :mod:`.evaluate` runs candidates
on the sweep's engine, :mod:`.search` fits them, :mod:`.identifiability`
says what the fit pins down; :mod:`.calibrate` is the recipe, and
``calibration.json`` the committed fit (the default cycle).  Builds on the
rooms ``cycle`` and ``sweep``.
"""
