"""The paper's study: the six cases, Tables 2–4, Figs. 3–8 and the δ figure; ``cranegen compare`` for any runs.

:mod:`.report` runs the cases, tabulates and draws; :mod:`.tables` lays
out Tables 2–4, :mod:`.figures` and :mod:`.delta_figures` draw the figures;
:mod:`.compare` makes the same tables and figures of any runs against a
reference run.  Builds on the rooms ``cycle`` and ``calibration`` (the report
prints how the lumped runs meet the paper's numbers).
"""
