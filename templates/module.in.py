"""Compiled dynamics of the crane with load variant "${variant}".

${banner}

Do not edit: regenerate with ``cranegen build``.  The C source is
``${variant}.c`` beside this file; ``${variant}.casadi`` holds the same
functions serialized for CasADi's own evaluation (used when no C compiler is
available).  It is compiled on first use into the cache described in
``cranegen.engine.variant``.

Element order of every array
----------------------------
${array_doc}
"""

from cranegen.engine.variant import bind_module as _bind_module

VARIANT = ${variant_repr}

#: generalized coordinates q, in order (m or rad)
COORDINATES = ${coordinates}
#: the crane's coordinates and the load's (q = [q_crane; q_load])
CRANE_COORDINATES = ${crane_coordinates}
LOAD_COORDINATES = ${load_coordinates}
#: initial guesses of the statics solve (spec section 1 and 4)
INITIAL_GUESS = ${initial_guess}
#: coordinates held at their initial value in the statics solve (neutral directions)
NEUTRAL_COORDINATES = ${neutral_coordinates}
#: drives d1..d4 and the index of the coordinate each one prescribes
DRIVES = ${drives}
#: constraint rows: cut-joint components, then drives
CONSTRAINTS = ${constraints}
#: ropes and slings, in the order of their tensions
ROPES = ${ropes}
#: runtime parameters: name -> (default, unit, description), SI units
PARAMETERS = ${parameters}
#: the integrated state x = [q; qd; W_constraint; W_dissipated]
STATE = ${state}
#: recorded quantities of <variant>_outputs and their units
OUTPUTS = ${outputs}
OUTPUT_UNITS = ${output_units}
#: function roles -> (input names, output names)
FUNCTIONS = ${functions}
#: sha256 of the model description this code was generated from
MODEL_FINGERPRINT = ${model_fingerprint}
#: sha256 of ${variant}.c and ${variant}.casadi
SOURCE_SHA256 = ${source_sha256}

_bind_module(globals())
