"""Where the time of an RK4 step goes: each generated function timed alone, in C.

Compiles a small C harness together with the C units of ``generated/<variant>`` and times,
per call and without Python in the loop:

* ``<variant>_dynamics`` — M, f, C and d (the expression evaluation);
* ``<variant>_rhs`` — the same plus the structured solve (what RK4 calls 4×);
* ``<variant>_outputs`` — the recorded quantities (once per 1 ms);
* ``<variant>_rk4_block`` — whole steps.

``rhs − dynamics`` bounds the cost of the solve (rhs evaluates only what the
solve needs, so the difference is an upper bound on the solve's share).
Run: ``python benchmarks/profile_step.py [variant] [--ops]`` (``--ops``: the operation counts of
the parts of ``rhs``, :func:`operation_counts`).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#define V(name) VARIANT_##name
static double now(void) { struct timespec ts; clock_gettime(CLOCK_MONOTONIC, &ts); return ts.tv_sec + 1e-9 * ts.tv_nsec; }

typedef int (*fn_t)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
typedef int (*work_t)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);
/* defined in the inspection unit, linked beside this one */
int V(dynamics)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
int V(dynamics_work)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);
int V(accelerations)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
int V(accelerations_work)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);

static double time_fn(fn_t f, work_t work, const double* x, const double* t, const double* p, int reps, int nin) {
  casadi_int na, nr, ni, nw;
  work(&na, &nr, &ni, &nw);
  const casadi_real** arg = malloc(sizeof(void*) * (na + 4));
  casadi_real** res = malloc(sizeof(void*) * (nr + 4));
  casadi_int* iw = malloc(sizeof(casadi_int) * (ni + 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (nw + 1));
  static double out[8][100000];
  for (int i = 0; i < nr; ++i) res[i] = out[i % 8];
  double best = 1e9;
  for (int rep = 0; rep < 7; ++rep) {
    double t0 = now();
    for (int k = 0; k < reps; ++k) {
      if (nin == 3) { arg[0] = x; arg[1] = t; arg[2] = p; }
      else { arg[0] = x; arg[1] = x + NQ; arg[2] = t; arg[3] = p; }
      f(arg, res, iw, w, 0);
    }
    double dt = (now() - t0) / reps * 1e6;
    if (dt < best) best = dt;
  }
  free(arg); free(res); free(iw); free(w);
  return best;
}

int main(int argc, char** argv) {
  int nx = V(state_size)();
  double* x = calloc(nx, sizeof(double));
  double p[NP] = PDEFAULTS;
  double q0[NQ] = QINIT;
  for (int i = 0; i < NQ; ++i) x[i] = q0[i];
  for (int i = 0; i < NQ; ++i) x[NQ + i] = 0.01 * (i % 5);
  double t = 1.0;
  int reps = 20000;
  double dyn = time_fn(V(dynamics), V(dynamics_work), x, &t, p, reps, 4);
  double acc = time_fn(V(accelerations), V(accelerations_work), x, &t, p, reps, 4);
  double rhs = time_fn(V(rhs), V(rhs_work), x, &t, p, reps, 3);
  double outp = time_fn(V(outputs), V(outputs_work), x, &t, p, reps, 3);
  double* xo = malloc(sizeof(double) * nx * 100);
  double* yo = malloc(sizeof(double) * V(output_size)() * 100);
  double best = 1e9;
  for (int rep = 0; rep < 7; ++rep) {
    for (int i = 0; i < NQ; ++i) x[i] = q0[i];
    double t0 = now();
    V(rk4_block)(x, 0.0, 0, STEP, SUBSTEPS, 100, p, 1e300, xo, yo);
    double dt = (now() - t0) / (100.0 * SUBSTEPS) * 1e6;
    if (dt < best) best = dt;
  }
  printf("{\"dynamics_us\": %.4f, \"accelerations_us\": %.4f, \"rhs_us\": %.4f, \"outputs_us\": %.4f, "
         "\"rk4_step_us\": %.4f}\n", dyn, acc, rhs, outp, best);
  return 0;
}
"""


def profile(variant: str) -> dict:
    import importlib

    m = importlib.import_module(f"cranegen.generated.{variant}")
    h = m.DEFAULT_STEP
    defs = {
        "VARIANT_state_size": f"{variant}_state_size", "VARIANT_output_size": f"{variant}_output_size",
        "NQ": str(len(m.COORDINATES)), "NP": str(len(m.PARAMETERS)),
        "PDEFAULTS": "{" + ", ".join(repr(float(v[0])) for v in m.PARAMETERS.values()) + "}",
        "QINIT": "{" + ", ".join(repr(float(v)) for v in m.INITIAL_GUESS) + "}",
        "STEP": repr(h), "SUBSTEPS": str(round(1e-3 / h)),
    }
    src = HARNESS.replace("#define V(name) VARIANT_##name", f"#define V(name) {variant}_##name")
    with tempfile.TemporaryDirectory() as tmp:
        c = Path(tmp) / "harness.c"
        # the hot unit (rhs, outputs, RK4 block) in the harness; the other units linked beside it
        c.write_text(f'#include "{ROOT / "generated" / (variant + ".c")}"\n' + src)
        exe = Path(tmp) / "harness"
        from cranegen.engine.compiler import compile_flags

        # the flags of the engine's libraries (the target CPU too), as an executable
        flags = [f for f in compile_flags()[0] if f not in ("-fPIC", "-shared")]
        flags += [f"-D{k}={v}" for k, v in defs.items() if not k.startswith("VARIANT_")]
        # the inspection unit holds dynamics and accelerations; the other units are not needed
        others = [str(ROOT / "generated" / f) for f in m.C_UNITS if f.endswith("_inspect.c")]
        subprocess.run(["cc", *flags, str(c), *others, "-o", str(exe), "-lm"], check=True)
        out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    res = json.loads(out)
    res["solve_share_of_rhs"] = max(0.0, 1 - res["dynamics_us"] / res["rhs_us"])
    res["rk4_step_over_4_rhs"] = res["rk4_step_us"] / (4 * res["rhs_us"])
    return res


def operation_counts(variant: str) -> dict:
    """Operations (CasADi instructions, inputs and outputs excluded) of the parts of one ``rhs`` call.

    Deterministic, unlike timings: ``M``, the bias ``e`` (Coriolis, centrifugal,
    gyroscopic), the applied forces ``Q`` (gravity, supports, ropes), the
    constraint rows ``C``, ``d``; ``M, f, C, d`` together (shared work counted
    once) and the whole ``rhs``, whose excess over ``M, f, C, d`` is the
    structured solve and the state derivative.  Needs the code generator (SymPy).
    """
    import casadi as ca

    from cranegen.codegen.build import function_set

    fs = function_set(variant)

    def count(f: ca.Function) -> int:
        return sum(1 for k in range(f.n_instructions())
                   if f.instruction_id(k) not in (ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST))

    def ops(*outs) -> int:
        return count(ca.Function("part", [fs.q, fs.qd, fs.t, fs.p], list(outs), {"cse": True}))

    counts = {"M": ops(fs.M), "e": ops(fs.e), "Q": ops(fs.Q), "C_d": ops(fs.C, fs.d), "M_f_C_d":
              ops(fs.M, fs.f, fs.C, fs.d)}
    counts["rhs"] = count(next(r.function for r in fs.registered if r.role == "rhs"))
    counts["solve_and_rest"] = counts["rhs"] - counts["M_f_C_d"]
    return counts


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    for v in args or ["box"]:
        print(v, json.dumps(profile(v), indent=1))
        if "--ops" in sys.argv:
            print(v, "operations", json.dumps(operation_counts(v), indent=1))
