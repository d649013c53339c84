/* ${banner}
   Load variant ${variant_repr}, unit ${variant}_batch.c: rhs and outputs for ${lanes} runs at once, and their RK4 block.

   Rendered from templates/rk4_batch.in.c by cranegen/codegen/lanes.py.
   The same model as ${variant}.c, many parameter sets: every local of
   ${variant}_rhs and ${variant}_outputs holds ${lanes} runs (a vector type,
   structure of arrays across the runs), so one vector instruction does the
   arithmetic of all of them; sin, cos, sqrt, comparisons and CasADi's
   (c?a:0) go lane by lane.  Each lane performs the scalar code's operations
   in its order, so a lane equals a single run of ${variant}.c bit for bit
   (built with -ffp-contract=off: no fused multiply-adds).

   The RK4 block is that of ${variant}.c (templates/rk4_block.in.c), over the
   lanes: time from integers, the first and last stage CRANEGEN_EDGE h inside
   the step.  Arrays are structure of arrays: element j of lane l is at
   [j * ${lanes} + l]. */

#define _GNU_SOURCE  /* sincos */
#include <math.h>

#ifndef CASADI_SYMBOL_EXPORT
#if defined(_WIN32) || defined(__WIN32__) || defined(__CYGWIN__)
#define CASADI_SYMBOL_EXPORT __declspec(dllexport)
#elif defined(__GNUC__)
#define CASADI_SYMBOL_EXPORT __attribute__ ((visibility ("default")))
#else
#define CASADI_SYMBOL_EXPORT
#endif
#endif

#define CRANEGEN_LANES ${lanes}
#define CRANEGEN_NX ${nx}
#define CRANEGEN_NP ${np}
#define CRANEGEN_NY ${ny}
#define CRANEGEN_EDGE ${stage_offset}  /* RK4_STAGE_OFFSET of cranegen/codegen/emit.py */

typedef double cranegen_lanes __attribute__((vector_size(${lane_bytes})));
#define CRANEGEN_SPLAT(c) ((cranegen_lanes){${splat}})

${rhs_lanes}
${outputs_lanes}
CASADI_SYMBOL_EXPORT int ${variant}_batch_lanes(void) { return CRANEGEN_LANES; }

/* Advance the ${lanes} states x (in place, [nx][lanes]) by n_out * substeps RK4 steps of size h from
 * time t0 + step0 * h, each lane with its parameters p ([np][lanes]).  Interval i writes the states
 * and outputs of every lane to x_out[i] ([nx][lanes]) and y_out[i] ([ny][lanes]).
 *
 * got[l] receives the intervals lane l completed: n_out, or the first interval after which its state
 * was not finite or a |Phi| exceeded max_residual (that interval's row is written, as in the single
 * block).  A lane that failed goes on with a copy of a lane that did not (its numbers are not used);
 * the block returns early, with the intervals written, once every lane has failed. */
CASADI_SYMBOL_EXPORT long long ${variant}_rk4_batch(double* x, double t0, long long step0, double h,
                                                     long long substeps, long long n_out, const double* p,
                                                     double max_residual, double* x_out, double* y_out,
                                                     long long* got) {
  cranegen_lanes X[CRANEGEN_NX], XS[CRANEGEN_NX], K1[CRANEGEN_NX], K2[CRANEGEN_NX], K3[CRANEGEN_NX],
      K4[CRANEGEN_NX], P[CRANEGEN_NP], Y[CRANEGEN_NY], T;
  long long i, s, j, l, alive = CRANEGEN_LANES;
  /* copied into vectors on the stack: the caller's arrays need not be aligned to a vector */
  for (j = 0; j < CRANEGEN_NX; ++j)
    for (l = 0; l < CRANEGEN_LANES; ++l) X[j][l] = x[j * CRANEGEN_LANES + l];
  for (j = 0; j < CRANEGEN_NP; ++j)
    for (l = 0; l < CRANEGEN_LANES; ++l) P[j][l] = p[j * CRANEGEN_LANES + l];
  for (l = 0; l < CRANEGEN_LANES; ++l) got[l] = n_out;
  for (i = 0; i < n_out; ++i) {
    for (s = 0; s < substeps; ++s) {
      double t = t0 + (double)(step0 + i * substeps + s) * h;
      double t_first = t + CRANEGEN_EDGE * h;
      double t_last = t0 + (double)(step0 + i * substeps + s + 1) * h - CRANEGEN_EDGE * h;
      T = CRANEGEN_SPLAT(t_first);
      ${variant}_rhs_lanes(X, &T, P, K1);
      for (j = 0; j < CRANEGEN_NX; ++j) XS[j] = X[j] + 0.5 * h * K1[j];
      T = CRANEGEN_SPLAT(t + 0.5 * h);
      ${variant}_rhs_lanes(XS, &T, P, K2);
      for (j = 0; j < CRANEGEN_NX; ++j) XS[j] = X[j] + 0.5 * h * K2[j];
      ${variant}_rhs_lanes(XS, &T, P, K3);
      for (j = 0; j < CRANEGEN_NX; ++j) XS[j] = X[j] + h * K3[j];
      T = CRANEGEN_SPLAT(t_last);
      ${variant}_rhs_lanes(XS, &T, P, K4);
      for (j = 0; j < CRANEGEN_NX; ++j) X[j] += h / 6.0 * (K1[j] + 2.0 * K2[j] + 2.0 * K3[j] + K4[j]);
    }
    {
      long long ok = -1;
      T = CRANEGEN_SPLAT(t0 + (double)(step0 + (i + 1) * substeps) * h);
      ${variant}_outputs_lanes(X, &T, P, Y);
      for (j = 0; j < CRANEGEN_NX; ++j)
        for (l = 0; l < CRANEGEN_LANES; ++l) x_out[(i * CRANEGEN_NX + j) * CRANEGEN_LANES + l] = X[j][l];
      for (j = 0; j < CRANEGEN_NY; ++j)
        for (l = 0; l < CRANEGEN_LANES; ++l) y_out[(i * CRANEGEN_NY + j) * CRANEGEN_LANES + l] = Y[j][l];
      for (l = 0; l < CRANEGEN_LANES; ++l) {
        int bad = 0;
        if (got[l] < n_out) continue;  /* failed before: already a copy */
        for (j = 0; j < CRANEGEN_NX; ++j) if (!isfinite(X[j][l])) bad = 1;
        for (j = ${phi_first}; j < ${phi_first} + ${n_phi}; ++j) if (!(fabs(Y[j][l]) <= max_residual)) bad = 1;
        if (bad) {
          got[l] = i;
          --alive;
        } else if (ok < 0) {
          ok = l;
        }
      }
      if (alive == 0) return i + 1;
      for (l = 0; l < CRANEGEN_LANES; ++l) {
        if (got[l] < n_out && ok >= 0)
          for (j = 0; j < CRANEGEN_NX; ++j) X[j][l] = X[j][ok];
      }
    }
  }
  for (j = 0; j < CRANEGEN_NX; ++j)
    for (l = 0; l < CRANEGEN_LANES; ++l) x[j * CRANEGEN_LANES + l] = X[j][l];
  return n_out;
}
