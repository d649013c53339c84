"""Compiled dynamics of the crane with load variant "${variant}".

${banner}

Do not edit: regenerate with ``cranegen build``.  The C source is
``${variant}.c`` beside this file.  It is compiled on first use into the
cache described in ``cranegen.engine.variant``; without a C compiler the same
functions are evaluated by CasADi itself, serialized on demand by
``cranegen.codegen.build.serialized_functions``.

Element order of every array
----------------------------
${array_doc}
"""

from cranegen.engine.variant import bind_module as _bind_module

VARIANT = ${variant_repr}
#: the load variant as a person reads it, and a short id of the machine
VARIANT_LABEL = ${variant_label}
MODEL_NAME = ${model_name}

#: generalized coordinates q, in order (m or rad)
COORDINATES = ${coordinates}
#: unit of each coordinate, in the order of COORDINATES
COORDINATE_UNITS = ${coordinate_units}
#: the crane's coordinates and the load's (q = [q_crane; q_load])
CRANE_COORDINATES = ${crane_coordinates}
LOAD_COORDINATES = ${load_coordinates}
#: the body whose coordinates are LOAD_COORDINATES
LOAD_BODY = ${load_body}
#: initial guesses of the statics solve (spec section 1 and 4)
INITIAL_GUESS = ${initial_guess}
#: coordinates held at their initial value in the statics solve (neutral directions)
NEUTRAL_COORDINATES = ${neutral_coordinates}
#: drives ${drive_span} and the index of the coordinate each one prescribes
DRIVES = ${drives}
#: drive name -> coordinate, its index in q, phase, SI unit, label, scenario stroke
#: key, display unit and factor (display value * factor = SI), default stroke in
#: display units and SI limits of the coordinate (None: unlimited)
DRIVE_RECORDS = ${drive_records}
#: default phase windows (name, start s, end s), in order
PHASES = ${phases}
#: drive profile laws; the parameter drive_law is the index into this tuple
DRIVE_LAWS = ${drive_laws}
#: the RK4 step of this variant, s
DEFAULT_STEP = ${default_step}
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
#: group -> (start, stop) into OUTPUTS: scalars, lambda_j, lambda_d, tensions, Phi, Phi_dot
OUTPUT_SLICES = ${output_slices}
#: function roles -> (input names, output names)
FUNCTIONS = ${functions}
#: sha256 of the model description this code was generated from
MODEL_FINGERPRINT = ${model_fingerprint}
#: the C translation units: file -> the function roles it holds (the first one also the RK4 block)
C_UNITS = ${c_units}
#: the unit whose functions come with their reverse derivatives (adj1_<name>), for the optimiser
ADJOINT_UNIT = ${adjoint_unit}
#: the unit that advances BATCH_LANES runs at once (rhs, outputs and their RK4 block over the runs)
BATCH_UNIT = ${batch_unit}
BATCH_LANES = ${batch_lanes}
#: the first and last RK4 stages of a step sit this fraction of the step inside it (CRANEGEN_EDGE of the C
#: blocks): the right limit of its start and the left limit of its end, so a drive's acceleration jumping at
#: a step boundary costs RK4 no order; the engine's other steppers read it from here
RK4_STAGE_OFFSET = ${stage_offset}
#: sha256 of each C file
SOURCE_SHA256 = ${source_sha256}

_bind_module(globals())
