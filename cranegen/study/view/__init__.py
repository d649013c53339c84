"""Seeing runs: the crane drawn in a browser (animate, view) and plots of a run's signals.

:mod:`.runs` reads a run folder back, :mod:`.kinematics` and
:mod:`.meshes` turn a drawing (the plain numbers of
:mod:`cranegen.model.drawing`, made by the command line) into world
geometry, :mod:`.animation` and :mod:`.scenes` write the HTML pages and the
PNG, :mod:`.figures` the plots.  Builds on the room ``cycle`` (the files it
writes).
"""
