"""The model as data: a crane and its loads as plain, frozen dataclasses, read from TOML model files.

:mod:`.elements` is the vocabulary (parameters, bodies, joints, points, cut
joints, drives, supports, ropes); :mod:`.file` reads and checks a model file
into it (``models/paper-crane.toml``, the built-in crane, and
``models/paper-crane-calibrated.toml``, its calibrated cycle, written by
:mod:`.calibrated`); :mod:`.describe` turns a model into JSON-ready data and
its fingerprint, :mod:`.drawing` into the plain numbers the pictures draw;
:mod:`.sections`, :mod:`.inertia`, :mod:`.transforms`, :mod:`.flexible` and
:mod:`.expressions` are the small pieces of arithmetic a model file needs.  No
dynamics is computed here.  The bottom layer: it imports only the shared
:mod:`cranegen.errors` and :mod:`cranegen.files` (and SymPy, for the exact
transforms); the code generator and the command line read it, the engine and
the study never (``tests/test_layers.py``).
"""
