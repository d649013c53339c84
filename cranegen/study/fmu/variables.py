"""The variables of a variant's FMU, read from the generated module's declarations.

One list makes both ``modelDescription.xml`` and the C table of the FMI
wrapper (``cranegen_fmu_vars.h``), so a value reference means the same on
both sides.  Value references are the positions in that list, whose order
is the module's own (its ``PARAMETERS``, ``DRIVE_RECORDS``, ``STATE`` and
``OUTPUTS``): the same module gives the same references in every build.
"""

from __future__ import annotations

from dataclasses import dataclass

#: the C kinds of a Real (templates/fmu/fmi2_crane.c; outputs from V_STATE on)
KINDS = ("V_PARAM", "V_STEP", "V_MAXRES", "V_POS", "V_VEL", "V_ACC", "V_WIND", "V_STATE", "V_OUTPUT", "V_MAXPHI")
#: the wind's runtime parameters (codegen/wind.py): the two the FMU takes as inputs, the three it sets itself
WIND_INPUTS = ("wind_speed", "wind_direction")
WIND_RATES = {"wind_speed": "wind_speed_rate", "wind_direction": "wind_direction_rate"}
WIND_TIME = "wind_time"
#: the bound on |Phi| a step may leave (m or rad): the default scenario's max_constraint_residual
MAX_RESIDUAL = 1e-6
#: the drive inputs of each drive: name suffix, unit suffix, what it is
DRIVE_INPUTS = (("position", "", "reference position"), ("velocity", "/s", "reference velocity"),
                ("acceleration", "/s^2", "reference acceleration"))


@dataclass(frozen=True)
class Variable:
    """One ScalarVariable: FMI attributes, and where the C wrapper finds it (``kind``, ``index``)."""

    name: str
    vr: int
    type: str  # "Real" or "Boolean"
    causality: str  # parameter, input, output
    variability: str  # fixed, continuous
    description: str
    unit: str | None = None
    start: float | bool | None = None
    kind: str = "V_PARAM"
    index: int = 0

    @property
    def initial(self) -> str | None:
        return "exact" if self.causality == "parameter" else ("calculated" if self.causality == "output" else None)


def _unit(u: str | None) -> str | None:
    return None if u in (None, "", "-", "1") else u


def fmu_variables(module) -> list[Variable]:
    """Every variable of the FMU of ``module`` (a generated variant module), Reals then the Boolean."""
    names = list(module.PARAMETERS)
    has_wind = all(w in names for w in WIND_INPUTS)
    internal = set(WIND_INPUTS) | set(WIND_RATES.values()) | {WIND_TIME} if has_wind else set()
    out: list[Variable] = []

    def real(**kw):
        out.append(Variable(vr=len(out), type="Real", **kw))

    for i, (name, (default, unit, text)) in enumerate(module.PARAMETERS.items()):
        if name in internal:
            continue
        real(name=name, causality="parameter", variability="fixed", description=text, unit=_unit(unit),
             start=float(default), kind="V_PARAM", index=i)
    real(name="step_size", causality="parameter", variability="fixed", unit="s", start=float(module.DEFAULT_STEP),
         description="internal RK4 step (s); every communication step must be a whole number of them",
         kind="V_STEP")
    real(name="max_residual", causality="parameter", variability="fixed", start=MAX_RESIDUAL,
         description="a constraint residual |Phi| above this (m or rad) ends the step with fmi2Error",
         kind="V_MAXRES")
    for d, (drive, rec) in enumerate(module.DRIVE_RECORDS.items()):
        start = float(module.PARAMETERS[f"{drive}_start"][0])
        for k, (suffix, per, what) in enumerate(DRIVE_INPUTS):
            real(name=f"{drive}_{suffix}", causality="input", variability="continuous",
                 unit=_unit(rec["unit"] + per), start=start if k == 0 else 0.0, kind=KINDS[3 + k], index=d,
                 description=f"{what} of drive {drive}, {rec['label']} (used unless work_cycle)")
    if has_wind:
        for w, name in enumerate(WIND_INPUTS):
            default, unit, text = module.PARAMETERS[name]
            real(name=name, causality="input", variability="continuous", unit=_unit(unit), start=float(default),
                 description=f"{text} (its input derivative: {WIND_RATES[name]})", kind="V_WIND", index=w)
    nq = len(module.COORDINATES)
    units = list(module.COORDINATE_UNITS)
    for i, name in enumerate(module.STATE[:2 * nq]):
        unit = units[i] if i < nq else f"{units[i - nq]}/s"
        what = "coordinate" if i < nq else "rate of the coordinate"
        real(name=name, causality="output", variability="continuous", unit=_unit(unit),
             description=f"{what} {module.COORDINATES[i % nq]}", kind="V_STATE", index=i)
    groups = {k: (a, b) for k, (a, b) in module.OUTPUT_SLICES.items()}
    for i, (name, unit) in enumerate(zip(module.OUTPUTS, module.OUTPUT_UNITS)):
        group = next((g for g, (a, b) in groups.items() if a <= i < b), "scalars")
        real(name=name, causality="output", variability="continuous", unit=_unit(unit),
             description=_OUTPUT_TEXT.get(group, "recorded output") + f" {name}", kind="V_OUTPUT", index=i)
    real(name="max_constraint_residual", causality="output", variability="continuous",
         description="largest |Phi| over the constraints (m or rad)", kind="V_MAXPHI")
    out.append(Variable(name="work_cycle", vr=0, type="Boolean", causality="parameter", variability="fixed",
                        start=False, kind="", description="true: the drives follow the model's own work cycle "
                        "(the drive law of the parameters, as cranegen simulate); false: the drive inputs"))
    seen = [v.name for v in out]
    dup = sorted({n for n in seen if seen.count(n) > 1})
    if dup:
        raise ValueError(f"{module.VARIANT}: FMU variable names repeat: {', '.join(dup)}")
    return out


_OUTPUT_TEXT = {"scalars": "energy, power or work:", "lambda_j": "cut-joint reaction (Lagrange multiplier)",
                "lambda_d": "drive force or torque (Lagrange multiplier of the drive constraint)",
                "tensions": "rope or sling tension", "Phi": "constraint residual", "Phi_dot": "constraint rate",
                "supports": "support force on the base (ground on the base, inertial axis; the code generator's "
                            "F = -K delta - C delta_dot, docs/spec.md §3)"}
