"""The FMU of one generated variant: its sources, its library, its zip (reproducible).

Decision (issue 32): the C step API is not generated into ``generated/``.
It is one hand-written file for every variant (``templates/fmu/cranegen_step.c``)
compiled with a header of the variant's constants rendered here from the
generated module's declarations, so ``generated/`` and ``cranegen build``
stay as they are, and the API reuses the generated RK4 block (the law) and
the engine's ``driven_block.c`` (the drive inputs) instead of a third RK4.

The archive is the same bytes for the same module and compiler: entries
sorted, every date 1980-01-01, fixed permissions, no build path in the
library (:func:`cranegen.engine.compiler.compile_bundle` compiles by bare
names in a scratch folder).
"""

from __future__ import annotations

import hashlib
import platform
import re
import sys
import uuid
import zipfile
from pathlib import Path

from ...engine import compiler
from ...errors import UserError
from .description import model_description, model_header, variables_header
from .variables import fmu_variables

#: templates/fmu/ in the source tree (an installed package ships them as cranegen/templates/fmu/)
TEMPLATES = Path(__file__).resolve().parents[3] / "templates" / "fmu"
if not TEMPLATES.is_dir():
    TEMPLATES = Path(__file__).resolve().parents[2] / "templates" / "fmu"
ENGINE = Path(compiler.__file__).resolve().parent
#: the hand-written C of every FMU (templates/fmu/) and the engine's driven RK4
TEMPLATE_FILES = ("cranegen_step.h", "cranegen_step.c", "cranegen_kernels.h", "fmi2_decl.h", "fmi2_crane.c")
ENGINE_FILES = ("driven_block.c",)
#: the generated units an FMU links: the law's RK4 block and outputs, the driven functions, the statics
UNIT_SUFFIXES = ("", "_driven", "_statics")
#: the units a portable library carries a second time, for x86-64-v3 (templates/fmu/cranegen_kernels.h)
V3_UNIT_SUFFIXES = ("", "_driven")
#: a fixed date for every zip entry (the earliest a zip can hold): an FMU has no build time
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def platform_folder() -> str:
    """The FMI 2.0 binaries folder of this machine (``linux64``); other platforms: build from ``sources/``."""
    if sys.platform.startswith("linux") and platform.architecture()[0] == "64bit":
        return "linux64"
    raise UserError(f"cranegen fmu builds binaries for linux64 only (this is {sys.platform}, "
                    f"{platform.machine()}); the FMU's sources/ compile elsewhere with any C compiler")


def v3_unit(name: str, source: bytes) -> bytes:
    """The unit that compiles the generated unit ``name`` again for x86-64-v3, its functions renamed ``*_v3``.

    Every function the unit exports (``CASADI_SYMBOL_EXPORT``: CasADi's and the RK4 block's) is renamed
    by a macro before the unit is included, and CasADi's internal names take its ``CODEGEN_PREFIX``, so
    both copies link into one library.  ``cranegen_kernels.h`` decides whether the copy is built (GCC 12+, x86-64).
    """
    exported = sorted({m.decode() for m in re.findall(rb"^CASADI_SYMBOL_EXPORT\s+[^;{(=]*?\b(\w+)\s*\(", source, re.M)})
    lines = [f"/* Rendered by cranegen fmu: {name} again, compiled for x86-64-v3 (AVX2) under names ending in _v3;",
             "   cranegen_step.c runs this copy where the CPU has it (cranegen_kernels.h). */",
             '#include "cranegen_model.h"', '#include "cranegen_kernels.h"', "#if CG_KERNELS_V3", '#pragma GCC target("arch=x86-64-v3")']
    # CasADi's internal helpers that are not static (casadi_sq) take its own prefix hook
    lines += ["#define CASADI_CODEGEN_PREFIX", f"#define CODEGEN_PREFIX {name[:-2]}_v3_"]
    lines += [f"#define {n} {n}_v3" for n in exported]
    lines += [f'#include "{name}"', "#else", "typedef int cranegen_no_v3_copy; /* ISO C: a unit declares something */",
              "#endif", ""]
    return "\n".join(lines).encode()


def fmu_sources(module, v3: bool = True) -> dict[str, bytes]:
    """The C files of ``module``'s FMU: generated units, templates, the engine's loop, rendered headers.

    ``v3``: with the x86-64-v3 copies of the step units (:func:`v3_unit`; a portable build's, not a
    ``-march=native`` one's, which has the CPU's own instructions already).
    Returns file name -> bytes, ``modelDescription.xml`` included (under that name).
    """
    src: dict[str, bytes] = {}
    folder = Path(module.__file__).resolve().parent
    for suffix in UNIT_SUFFIXES:
        name = f"{module.VARIANT}{suffix}.c"
        data = (folder / name).read_bytes()
        if hashlib.sha256(data).hexdigest() != module.SOURCE_SHA256.get(name):
            raise UserError(f"{folder / name} does not match {module.VARIANT}.py: rebuild the package "
                            f"(cranegen build)")
        src[name] = data
        if v3 and suffix in V3_UNIT_SUFFIXES:
            src[f"{module.VARIANT}{suffix}_v3.c"] = v3_unit(name, data)
    for name in TEMPLATE_FILES:
        src[name] = (TEMPLATES / name).read_bytes()
    for name in ENGINE_FILES:
        src[name] = (ENGINE / name).read_bytes()
    variables = fmu_variables(module)
    src["cranegen_model.h"] = model_header(module, module.RK4_STAGE_OFFSET, v3).encode()
    # the GUID names this content: every source and the description with the GUID left out
    digest = hashlib.sha256()
    for name in sorted(src):
        digest.update(hashlib.sha256(name.encode() + b"\0" + src[name]).digest())
    digest.update(model_description(module, variables, "", module.VARIANT).encode())
    guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16])) + "}"
    src["cranegen_fmu_vars.h"] = variables_header(module, variables, guid).encode()
    src["modelDescription.xml"] = model_description(module, variables, guid, module.VARIANT).encode()
    return src


def build_fmu(module, out: Path, portable: bool = True) -> dict:
    """Write the FMU of ``module`` (a generated variant module) to ``out`` (``.fmu``).

    Returns what was built: the path, its size, its sha256, the GUID and the number of variables.
    """
    binaries = platform_folder()
    src = fmu_sources(module, v3=portable)
    desc = src.pop("modelDescription.xml")
    # the statics run once per start: -O0 compiles them in a fifth of the time (compiler.py)
    library = compiler.compile_bundle(src, f"{module.VARIANT}-fmu",
                                      {f"{module.VARIANT}_statics.c": "-O0"}, portable=portable)
    entries = {"modelDescription.xml": desc, f"binaries/{binaries}/{module.VARIANT}.so": library.read_bytes()}
    entries.update({f"sources/{name}": data for name, data in src.items()})
    out = Path(out)
    tmp = out.with_name(f".{out.name}.tmp")
    with zipfile.ZipFile(tmp, "w") as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            info.create_system = 3  # unix, whatever the building machine
            z.writestr(info, entries[name], compresslevel=9)
    tmp.replace(out)
    data = out.read_bytes()
    guid = desc.decode().split('guid="', 1)[1].split('"', 1)[0]
    return {"fmu": str(out), "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest(), "guid": guid,
            "variables": desc.count(b"<ScalarVariable ")}
