"""`cranegen optimize`: drive profiles against the load's residual swing (IPOPT, ZV/ZVD) and their report.

:mod:`.optimize` is a phase's study (design, baselines, every load model),
:mod:`.phase` its setup and a profile's run, :mod:`.design` the IPOPT
problems, :mod:`.shapers` the input shapers, :mod:`.insensitivity` the
curves against hang depth and load mass, :mod:`.cycle_check` the whole-cycle
check, :mod:`.report` what the command writes.  Builds on the room
``cycle``.
"""
