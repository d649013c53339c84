"""Stage 4b — the batched unit: the hot functions rewritten to advance several runs at once.

A sweep runs one model many times with different parameters.  CasADi's C
for ``rhs`` and ``outputs`` is straight-line code over scalar locals
(``a017=(a012*a015);``), one run per call.  This stage rewrites that code
so every local holds :data:`LANES` runs side by side — structure of arrays
across runs, a GCC/Clang vector type ``cranegen_lanes`` of ``LANES``
doubles — and every arithmetic statement becomes one vector instruction
(AVX2 on this machine: four runs for the price of about one).

What cannot be one vector instruction in C — ``sin``, ``cos``, ``sqrt``,
comparisons, ``&&``, ``!`` and CasADi's ``(c?a:0)`` — is a loop over the
lanes of the scalar statement as CasADi wrote it.  A ``cos(a)`` whose
``sin(a)`` follows before ``a`` changes is computed with ``sincos`` once
(the compiler does the same pairing in the scalar code).

Every lane performs exactly the scalar code's operations in the scalar
code's order, each rounded once (the units are built with
``-ffp-contract=off``, so no multiply-add is fused), and so a lane's
result equals the single-run function's bit for bit — which
``tests/engine/test_batched.py`` checks on every variant.

The RK4 block over these functions is ``templates/rk4_batch.in.c``.
"""

from __future__ import annotations

import re

import casadi as ca

#: runs advanced together: four doubles are one AVX2 register
LANES = 4

_LOCALS = re.compile(r"^casadi_real (a\d+(?:, a\d+)*);$")
_LOAD = re.compile(r"^(a\d+)=arg\[(\d+)\]\? arg\[\d+\]\[(\d+)\] : 0;$")
_STORE = re.compile(r"^if \(res\[0\]!=0\) res\[0\]\[(\d+)\]=(a\d+);$")
_CONST = re.compile(r"^(a\d+)=(-?\d[\d.]*(?:e[+-]?\d+)?);$")
_OPERAND = r"(?:-?a\d+|\d[\d.]*(?:e[+-]?\d+)?)"
# one +, -, *, / of two operands, or a negation: the same as a vector expression
_ARITH = re.compile(rf"^(a\d+)=\(({_OPERAND})([-+*/])({_OPERAND})\);$|^(a\d+)=\(-a\d+\);$")
_SQ = re.compile(r"^(a\d+)=casadi_sq\((a\d+)\);$")
_TRIG = re.compile(r"^(a\d+)=(sin|cos)\((a\d+)\);$")
_ASSIGN = re.compile(r"^(a\d+)=(.*);$")
_TOKEN = re.compile(r"\b(a\d+)\b")


class LaneRewriteError(ValueError):
    """CasADi's C for a function holds a statement this stage does not know how to batch."""


def scalar_body(function: ca.Function) -> list[str]:
    """The statements of CasADi's C for ``function`` (an SX function), one per line, stripped."""
    cg = ca.CodeGenerator("lanes", {"with_header": False, "casadi_real": "double"})
    cg.add(function)
    text = cg.dump()
    m = re.search(r"static int casadi_f0\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, "
                  r"casadi_real\* w, int mem\) \{\n(.*?)\n\}\n", text, re.S)
    if m is None:
        raise LaneRewriteError(f"{function.name()}: CasADi's C has no function body casadi_f0")
    return [s.strip() for s in m.group(1).split("\n") if s.strip()]


def _lane_loop(statement: str) -> str:
    """``aK=expr;`` as a loop over the lanes, every local indexed by the lane."""
    return "for (l = 0; l < CRANEGEN_LANES; ++l) " + _TOKEN.sub(r"\1[l]", statement)


def _pair_trig(body: list[str]) -> dict[int, tuple[int, str]]:
    """Line of a ``sin``/``cos`` -> (line of its partner on the same, unchanged argument, pair name)."""
    trig = {i: _TRIG.match(s).groups() for i, s in enumerate(body) if _TRIG.match(s)}
    pairs: dict[int, tuple[int, str]] = {}
    for i, (dst, fn, arg) in sorted(trig.items()):
        if i in pairs or dst == arg:  # a = sin(a): the partner would see the new a
            continue
        for j in range(i + 1, len(body)):
            if j in trig and trig[j][2] == arg and trig[j][1] != fn and j not in pairs:
                name = f"sc{len(pairs) // 2}"
                pairs[i] = (j, name)
                pairs[j] = (i, name)
                break
            m = _ASSIGN.match(body[j])
            if m and m.group(1) == arg:  # the argument changes first: no partner
                break
    return pairs


def lane_function(function: ca.Function, name: str) -> str:
    """C of ``static void name(in0, in1, ..., out)`` computing ``function`` for :data:`LANES` runs at once.

    Every input and the output are arrays of ``cranegen_lanes``: element ``j``
    of run ``l`` is ``in[j][l]`` (structure of arrays across the runs).
    """
    body = scalar_body(function)
    pairs = _pair_trig(body)
    lines, temps = [], sorted({name_ for _, name_ in pairs.values()})
    n_in = function.n_in()
    for i, s in enumerate(body):
        if m := _LOCALS.match(s):
            lines.append(f"cranegen_lanes {m.group(1)};")
        elif s == "return 0;":
            continue
        elif m := _LOAD.match(s):
            lines.append(f"{m.group(1)}=in{m.group(2)}[{m.group(3)}];")
        elif m := _STORE.match(s):
            lines.append(f"out[{m.group(1)}]={m.group(2)};")
        elif m := _CONST.match(s):
            lines.append(f"{m.group(1)}=CRANEGEN_SPLAT({m.group(2)});")
        elif _ARITH.match(s):
            lines.append(s)
        elif m := _SQ.match(s):
            lines.append(f"{m.group(1)}=({m.group(2)}*{m.group(2)});")
        elif i in pairs:
            dst, fn, arg = _TRIG.match(s).groups()
            partner, pair = pairs[i]
            if partner > i:  # the first of the two computes both
                lines.append(f"for (l = 0; l < CRANEGEN_LANES; ++l) sincos({arg}[l], &{pair}_s[l], &{pair}_c[l]);")
            lines.append(f"{dst}={pair}_{fn[0]};")
        elif _ASSIGN.match(s) and "arg" not in s and "res" not in s:
            lines.append(_lane_loop(s))
        else:
            raise LaneRewriteError(f"{function.name()}: cannot batch the statement {s!r}")
    params = ", ".join([f"const cranegen_lanes* in{k}" for k in range(n_in)] + ["cranegen_lanes* out"])
    decl = [f"cranegen_lanes {', '.join(f'{t}_s, {t}_c' for t in temps)};"] if temps else []
    head = [f"static void {name}({params}) {{", "  int l;"]
    return "\n".join(head + ["  " + x for x in decl + lines] + ["  (void)l;", "}"]) + "\n"
