"""``modelDescription.xml`` and the two rendered C headers of a variant's FMU.

Both come from :func:`~.variables.fmu_variables`; nothing here is dated
(no ``generationDateAndTime``), so the same module renders the same bytes.
"""

from __future__ import annotations

import re
from xml.sax.saxutils import quoteattr

from .variables import KINDS, WIND_INPUTS, WIND_RATES, WIND_TIME, Variable

#: SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) of the unit symbols the generated modules use
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_SYMBOLS = {"kg": (1, 0, 0, 0, 0, 0, 0, 0), "m": (0, 1, 0, 0, 0, 0, 0, 0), "s": (0, 0, 1, 0, 0, 0, 0, 0),
            "rad": (0, 0, 0, 0, 0, 0, 0, 1), "N": (1, 1, -2, 0, 0, 0, 0, 0), "J": (1, 2, -2, 0, 0, 0, 0, 0),
            "W": (1, 2, -3, 0, 0, 0, 0, 0), "Pa": (1, -1, -2, 0, 0, 0, 0, 0), "1": (0,) * 8}


def unit_exponents(unit: str) -> tuple[int, ...] | None:
    """The base-unit exponents of ``unit`` (``"N*m/rad"``, ``"kg*m^2"``, ``"1/s"``), None if a symbol is unknown."""
    total = [0] * len(_BASE)
    for sign, part in [(1, p) for p in re.split(r"/", unit)[:1]] + [(-1, p) for p in unit.split("/")[1:]]:
        for factor in part.split("*"):
            m = re.fullmatch(r"([A-Za-z1]+)(?:\^(-?\d+))?", factor.strip())
            if not m or m.group(1) not in _SYMBOLS:
                return None
            power = int(m.group(2) or 1)
            total = [t + sign * power * e for t, e in zip(total, _SYMBOLS[m.group(1)])]
    return tuple(total)


def _num(x: float) -> str:
    return repr(float(x))


def model_description(module, variables: list[Variable], guid: str, model_identifier: str) -> str:
    """The ``modelDescription.xml`` text (FMI 2.0, Co-Simulation)."""
    units = sorted({v.unit for v in variables if v.unit and unit_exponents(v.unit) is not None})
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<fmiModelDescription fmiVersion="2.0" modelName=' + quoteattr(f"{module.MODEL_NAME} {module.VARIANT}")
             + f' guid="{guid}"',
             '  description=' + quoteattr(f"knuckle-boom crane with load variant {module.VARIANT_LABEL!s} "
                                          f"(cranegen; model fingerprint {module.MODEL_FINGERPRINT[:16]})"),
             '  generationTool="cranegen" variableNamingConvention="flat" numberOfEventIndicators="0">',
             f'  <CoSimulation modelIdentifier="{model_identifier}" needsExecutionTool="false"'
             ' canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true"'
             ' maxOutputDerivativeOrder="0" canRunAsynchronuously="false"'
             ' canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"'
             ' canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>',
             '  <UnitDefinitions>']
    for u in units:
        exps = dict(zip(_BASE, unit_exponents(u)))
        attrs = " ".join(f'{k}="{e}"' for k, e in exps.items() if e)
        lines.append(f'    <Unit name={quoteattr(u)}><BaseUnit {attrs}/></Unit>' if attrs
                     else f'    <Unit name={quoteattr(u)}/>')
    lines += ['  </UnitDefinitions>', '  <LogCategories>',
              '    <Category name="logStatusError" description="an FMI function failed"/>',
              '    <Category name="logEvents" description="the static equilibrium solved (with logging on)"/>',
              '  </LogCategories>']
    stop = max(end for _name, _start, end in module.PHASES)
    lines.append(f'  <DefaultExperiment startTime="0.0" stopTime="{_num(stop)}" stepSize="0.001"/>')
    lines.append('  <ModelVariables>')
    for i, v in enumerate(variables):
        attrs = (f'name={quoteattr(v.name)} valueReference="{v.vr}" causality="{v.causality}" '
                 f'variability="{v.variability}"' + (f' initial="{v.initial}"' if v.initial else "")
                 + f' description={quoteattr(v.description)}')
        lines.append(f'    <!-- index {i + 1} -->')
        lines.append(f'    <ScalarVariable {attrs}>')
        if v.type == "Boolean":
            lines.append(f'      <Boolean start="{"true" if v.start else "false"}"/>')
        else:
            unit = f' unit={quoteattr(v.unit)}' if v.unit and unit_exponents(v.unit) is not None else ""
            start = f' start="{_num(v.start)}"' if v.start is not None and v.causality != "output" else ""
            lines.append(f'      <Real{unit}{start}/>')
        lines.append('    </ScalarVariable>')
    lines.append('  </ModelVariables>')
    outputs = [i + 1 for i, v in enumerate(variables) if v.causality == "output"]
    lines += ['  <ModelStructure>', '    <Outputs>']
    lines += [f'      <Unknown index="{i}"/>' for i in outputs]
    lines += ['    </Outputs>', '    <InitialUnknowns>']
    lines += [f'      <Unknown index="{i}"/>' for i in outputs]
    lines += ['    </InitialUnknowns>', '  </ModelStructure>', '</fmiModelDescription>', '']
    return "\n".join(lines)


def _array(ctype: str, name: str, values: list, fmt=str) -> str:
    body = ", ".join(fmt(v) for v in values) if values else ("0" if ctype != "double" else "0.0")
    return f"static const {ctype} {name}[{max(1, len(values))}] = {{{body}}};"


def model_header(module, edge: float, v3: bool = True) -> str:
    """``cranegen_model.h``: the variant's constants for ``templates/fmu/cranegen_step.c``.

    ``v3``: the sources hold the x86-64-v3 copies of the step units (``templates/fmu/cranegen_kernels.h``).
    """
    names = list(module.PARAMETERS)
    nq = len(module.COORDINATES)
    phi0, phi1 = module.OUTPUT_SLICES["Phi"]
    t0, t1 = module.OUTPUT_SLICES["tensions"]
    held = [module.COORDINATES.index(c) for c in module.NEUTRAL_COORDINATES]
    masses = [i for i, n in enumerate(names) if n.endswith("_mass")]  # engine/statics.py's weight
    lines = [f"/* Rendered by cranegen fmu from {module.VARIANT}.py (model {module.MODEL_NAME}, fingerprint",
             f"   {module.MODEL_FINGERPRINT}): the constants of templates/fmu/cranegen_step.c. */",
             "#ifndef CRANEGEN_MODEL_H", "#define CRANEGEN_MODEL_H",
             f"#define CG_VARIANT {module.VARIANT}", f'#define CG_VARIANT_NAME "{module.VARIANT}"',
             f"#define CG_NQ {nq}", f"#define CG_NL {len(module.CONSTRAINTS)}", f"#define CG_NX {len(module.STATE)}",
             f"#define CG_NP {len(names)}", f"#define CG_NY {len(module.OUTPUTS)}",
             f"#define CG_ND {len(module.DRIVE_RECORDS)}",
             f"#define CG_PHI_FIRST {phi0}", f"#define CG_N_PHI {phi1 - phi0}",
             f"#define CG_TENSION_FIRST {t0}", f"#define CG_N_TENSIONS {t1 - t0}",
             f"#define CG_GRAVITY {names.index('gravity')}",
             f"#define CG_DEFAULT_STEP {_num(module.DEFAULT_STEP)}",
             f"#define CG_EDGE {_num(edge)} /* the RK4 stages' offset inside a step, the module's RK4_STAGE_OFFSET */",
             f"#define CG_N_HELD {len(held)}", f"#define CG_N_MASS {len(masses)}",
             f"#define CG_V3_COPY {int(v3)} /* the x86-64-v3 copies <variant>_v3.c, <variant>_driven_v3.c */",
             _array("double", "CG_DEFAULTS", [v[0] for v in module.PARAMETERS.values()], _num),
             _array("double", "CG_INITIAL_GUESS", list(module.INITIAL_GUESS), _num),
             _array("int", "CG_HELD", held), _array("int", "CG_MASS_PARAMS", masses),
             _array("int", "CG_DRIVE_START", [names.index(f"{d}_start") for d in module.DRIVE_RECORDS]),
             "#endif", ""]
    return "\n".join(lines)


def variables_header(module, variables: list[Variable], guid: str) -> str:
    """``cranegen_fmu_vars.h``: value reference -> (kind, index) for ``templates/fmu/fmi2_crane.c``."""
    names = list(module.PARAMETERS)
    reals = [v for v in variables if v.type == "Real"]
    wind = [(names.index(w), names.index(WIND_RATES[w]) if WIND_RATES[w] in names else -1)
            for w in WIND_INPUTS if any(v.kind == "V_WIND" and v.name == w for v in reals)]
    work_cycle = next(v.vr for v in variables if v.type == "Boolean")
    lines = [f"/* Rendered by cranegen fmu from {module.VARIANT}.py: the variables of modelDescription.xml. */",
             "#ifndef CRANEGEN_FMU_VARS_H", "#define CRANEGEN_FMU_VARS_H", f'#define CG_GUID "{guid}"',
             "enum { " + ", ".join(KINDS) + " };", "typedef struct { int kind, index; } cg_var;",
             "typedef struct { int param, rate; } cg_wind;",
             f"#define CG_N_REALS {len(reals)}u", f"#define CG_VR_WORK_CYCLE {work_cycle}u",
             f"#define CG_N_DRIVES {len(module.DRIVE_RECORDS)}",
             f"#define CG_N_WIND {len(wind)}",
             f"#define CG_WIND_TIME {names.index(WIND_TIME) if wind and WIND_TIME in names else -1}",
             "static const cg_wind CG_WIND[" + str(max(1, len(wind))) + "] = {"
             + (", ".join(f"{{{a}, {b}}}" for a, b in wind) or "{0, -1}") + "};",
             f"static const cg_var CG_REALS[{len(reals)}] = {{"]
    lines += [f"  {{{v.kind}, {v.index}}}, /* {v.vr}: {v.name} */" for v in reals]
    lines += ["};", "#endif", ""]
    return "\n".join(lines)
