/* ------------------------------------------------------------------------
 * Driven runs at compiled speed (cranegen/engine/driven.py).
 *
 * Not generated: one file for every variant and every model.  It calls the
 * generated CasADi functions of a variant's driven unit through function
 * pointers that Python takes from the loaded library (ctypes), so it is
 * compiled once into the engine's content-keyed cache
 * (cranegen/engine/compiler.py) and never depends on the model.
 *
 *   cranegen_reference_many: drive_reference(t, p) -> u = [r; r_dot; r_ddot]
 *     at many times (the law's reference of a driven run);
 *   cranegen_rk4_driven: classical RK4 of rhs_driven(x, u, p) with the drive
 *     reference u at every stage given as data (computed once per block, in
 *     numpy), the recorded outputs_driven(x, u, p) after every interval.
 *
 * The arithmetic is the CasADi graph's of driven.py's DrivenStepper, operation
 * for operation (x + h/2 k1, x + h/2 k2, x + h k3,
 * x + h/6 (((k1 + 2 k2) + 2 k3) + k4)), built with -ffp-contract=off.
 * ------------------------------------------------------------------------ */

#include <math.h>
#include <stdlib.h>

typedef long long cg_int; /* casadi_int of the generated code */
typedef int (*cg_fn)(const double** arg, double** res, cg_int* iw, double* w, int mem);

/* u (n rows of 3 nd) = drive_reference(t[i], p) for i < n. */
int cranegen_reference_many(void* fn, const double** arg, double** res, cg_int* iw, double* w,
                            const double* t, cg_int n, const double* p, cg_int nd, double* u) {
  cg_fn f = (cg_fn)fn;
  cg_int i;
  for (i = 0; i < n; ++i) {
    double* row = u + i * 3 * nd;
    arg[0] = t + i;
    arg[1] = p;
    res[0] = row;
    res[1] = row + nd;
    res[2] = row + 2 * nd;
    if (f(arg, res, iw, w, 0)) return 1;
  }
  return 0;
}

static void eval3(cg_fn f, const double** arg, double** res, cg_int* iw, double* w, const double* x,
                  const double* u, const double* p, double* out) {
  arg[0] = x;
  arg[1] = u;
  arg[2] = p;
  res[0] = out;
  f(arg, res, iw, w, 0);
}

/* Advance x (nx, in place) by n_out * substeps RK4 steps of size h.  U holds the reference of every
 * stage, 4 rows (nu each) per step, the steps in order; U_rec the reference at the end of every
 * interval (n_out rows).  Row i of X / Y receives the state / outputs after interval i.  buf is the
 * caller's scratch of 5 nx doubles (the stages), so a caller that steps often (the FMU's C step API,
 * templates/fmu/cranegen_step.c) allocates it once.  Returns the number of intervals completed: fewer
 * than n_out when the state stops being finite or a residual y[phi_first .. phi_first + n_phi)
 * exceeds max_residual (that interval is still written). */
cg_int cranegen_rk4_driven_into(void* rhs_fn, void* outputs_fn, const double** arg, double** res, cg_int* iw,
                                double* w, cg_int nx, cg_int nu, cg_int ny, cg_int phi_first, cg_int n_phi,
                                double* x, const double* U, double h, cg_int substeps, cg_int n_out,
                                const double* p, const double* U_rec, double max_residual, double* X, double* Y,
                                double* buf) {
  cg_fn rhs = (cg_fn)rhs_fn, outputs = (cg_fn)outputs_fn;
  double *k1, *k2, *k3, *k4, *xs;
  const double half = h / 2, sixth = h / 6;
  cg_int i, s, j, n = 0;
  k1 = buf;
  k2 = buf + nx;
  k3 = buf + 2 * nx;
  k4 = buf + 3 * nx;
  xs = buf + 4 * nx;
  for (i = 0; i < n_out; ++i) {
    int bad = 0;
    double* y = Y + i * ny;
    for (s = 0; s < substeps; ++s) {
      const double* u = U + (i * substeps + s) * 4 * nu;
      eval3(rhs, arg, res, iw, w, x, u, p, k1);
      for (j = 0; j < nx; ++j) xs[j] = x[j] + half * k1[j];
      eval3(rhs, arg, res, iw, w, xs, u + nu, p, k2);
      for (j = 0; j < nx; ++j) xs[j] = x[j] + half * k2[j];
      eval3(rhs, arg, res, iw, w, xs, u + 2 * nu, p, k3);
      for (j = 0; j < nx; ++j) xs[j] = x[j] + h * k3[j];
      eval3(rhs, arg, res, iw, w, xs, u + 3 * nu, p, k4);
      for (j = 0; j < nx; ++j) x[j] = x[j] + sixth * (((k1[j] + 2.0 * k2[j]) + 2.0 * k3[j]) + k4[j]);
    }
    eval3(outputs, arg, res, iw, w, x, U_rec + i * nu, p, y);
    for (j = 0; j < nx; ++j) {
      X[i * nx + j] = x[j];
      if (!isfinite(x[j])) bad = 1;
    }
    for (j = phi_first; j < phi_first + n_phi; ++j) {
      if (!(fabs(y[j]) <= max_residual)) bad = 1;
    }
    n = i + 1;
    if (bad) {
      n = i;
      break;
    }
  }
  return n;
}

/* cranegen_rk4_driven_into with its scratch allocated here (driven.py calls it once per block of
 * steps); -1 when out of memory. */
cg_int cranegen_rk4_driven(void* rhs_fn, void* outputs_fn, const double** arg, double** res, cg_int* iw,
                           double* w, cg_int nx, cg_int nu, cg_int ny, cg_int phi_first, cg_int n_phi,
                           double* x, const double* U, double h, cg_int substeps, cg_int n_out,
                           const double* p, const double* U_rec, double max_residual, double* X, double* Y) {
  double* buf = (double*)malloc(sizeof(double) * 5 * (size_t)nx);
  cg_int n;
  if (!buf) return -1;
  n = cranegen_rk4_driven_into(rhs_fn, outputs_fn, arg, res, iw, w, nx, nu, ny, phi_first, n_phi, x, U, h,
                               substeps, n_out, p, U_rec, max_residual, X, Y, buf);
  free(buf);
  return n;
}
