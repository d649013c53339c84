"""Model files: TOML read and checked, section by section, into the model's vocabulary.

:mod:`.reader` is the entry (``read_model_file``, ``build_model``) and
composes the section readers, free functions that each take the file's
:class:`~.fields.FileContext` (its name, the typed checks of one field, what
the sections read so far have seen): :mod:`.machine_sections`,
:mod:`.body_sections`, :mod:`.inertia_sections`, :mod:`.flex_sections` for
the machine, :mod:`.load_sections` and :mod:`.wind_sections` for each load.
"""
