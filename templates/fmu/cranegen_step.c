/* ------------------------------------------------------------------------
 * cranegen's C step API (cranegen_step.h), for one generated variant.
 *
 * Not generated: one file for every variant and model, compiled with the
 * variant's constants (cranegen_model.h, rendered by `cranegen fmu` from the
 * generated module's declarations) next to the generated units it calls:
 *   <variant>.c         <variant>_rk4_block: the law's RK4 (work cycle), <variant>_outputs
 *   <variant>_driven.c  rhs_driven, outputs_driven: the drives' reference as an input
 *   <variant>_statics.c the statics residual and its exact Jacobian
 *   driven_block.c      cranegen_rk4_driven_into: the driven runs' RK4 (cranegen/engine)
 * so both RK4 loops are the ones the Python runtime runs (no third copy
 * here), and a run of the work cycle gives the numbers of `cranegen simulate`.
 *
 * The statics are cranegen/engine/newton.py's plain Newton, step for step:
 * unknowns z = [q; lambda], the neutral coordinates held, rows scaled by the
 * weight g * sum(masses) (equilibrium) or 1 (constraints), the step solved on
 * the free block (here by LU with partial pivoting, numpy's by LAPACK:
 * rounding differs, the root does not), halved down to 1/1024 until the
 * scaled residual decreases, else taken whole.  The pseudo-transient
 * globalisation engine/statics.py falls back to is not here: a model plain
 * Newton cannot solve from its guess is reported, not solved.
 * ------------------------------------------------------------------------ */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cranegen_model.h"
#include "cranegen_kernels.h"
#include "cranegen_step.h"

typedef long long cg_int; /* casadi_int of the generated code */
typedef int (*cg_fn)(const double** arg, double** res, cg_int* iw, double* w, int mem);

#define CG_CAT2(a, b) a##b
#define CG_CAT(a, b) CG_CAT2(a, b)
#define CG_FN(role) CG_CAT(CG_VARIANT, CG_CAT(_, role))

/* the generated functions this file calls (their definitions: the units named above) */
long long CG_FN(rk4_block)(double* x, double t0, long long step0, double h, long long substeps, long long n_out,
                           const double* p, double max_residual, double* x_out, double* y_out);
int CG_FN(outputs)(const double** arg, double** res, cg_int* iw, double* w, int mem);
int CG_FN(outputs_work)(cg_int* sz_arg, cg_int* sz_res, cg_int* sz_iw, cg_int* sz_w);
int CG_FN(rhs_driven)(const double** arg, double** res, cg_int* iw, double* w, int mem);
int CG_FN(rhs_driven_work)(cg_int* sz_arg, cg_int* sz_res, cg_int* sz_iw, cg_int* sz_w);
int CG_FN(outputs_driven)(const double** arg, double** res, cg_int* iw, double* w, int mem);
int CG_FN(outputs_driven_work)(cg_int* sz_arg, cg_int* sz_res, cg_int* sz_iw, cg_int* sz_w);
int CG_FN(statics)(const double** arg, double** res, cg_int* iw, double* w, int mem);
int CG_FN(statics_work)(cg_int* sz_arg, cg_int* sz_res, cg_int* sz_iw, cg_int* sz_w);
const cg_int* CG_FN(statics_sparsity_out)(cg_int i);
typedef long long (*cg_rk4_fn)(double* x, double t0, long long step0, double h, long long substeps, long long n_out,
                               const double* p, double max_residual, double* x_out, double* y_out);
#if CG_KERNELS_V3
/* the same units compiled for x86-64-v3 (cranegen_kernels.h) */
#define CG_FN3(role) CG_CAT(CG_FN(role), _v3)
long long CG_FN3(rk4_block)(double* x, double t0, long long step0, double h, long long substeps, long long n_out,
                            const double* p, double max_residual, double* x_out, double* y_out);
int CG_FN3(outputs)(const double** arg, double** res, cg_int* iw, double* w, int mem);
int CG_FN3(rhs_driven)(const double** arg, double** res, cg_int* iw, double* w, int mem);
int CG_FN3(outputs_driven)(const double** arg, double** res, cg_int* iw, double* w, int mem);
#endif
cg_int cranegen_rk4_driven_into(void* rhs_fn, void* outputs_fn, const double** arg, double** res, cg_int* iw,
                                double* w, cg_int nx, cg_int nu, cg_int ny, cg_int phi_first, cg_int n_phi,
                                double* x, const double* U, double h, cg_int substeps, cg_int n_out,
                                const double* p, const double* U_rec, double max_residual, double* X, double* Y,
                                double* buf);

#define CG_NZ (CG_NQ + CG_NL)    /* statics unknowns [q; lambda] */
#define CG_NU (3 * CG_ND)        /* driven reference [r; r_dot; r_ddot] */
#define CG_MSG 1024

/* what a roll-back restores: everything but the scratch */
typedef struct {
  double p[CG_NP];
  double x[CG_NX];
  double y[CG_NY];
  double drive[CG_ND][CRANEGEN_DRIVE_ORDER + 1]; /* r, r_dot, ... its 5th derivative at the communication point */
  double prev_acc[CG_ND]; /* the accelerations given at the previous communication point */
  double prev_interval;   /* the previous interval, s (0 before the first) */
  double h, t0, max_residual, statics_norm;
  long long steps;
  int work_cycle, ready, statics_iterations;
} cg_dynamic;

struct cranegen_crane {
  cg_dynamic d;
  /* the step functions of this crane: the plain copy or the x86-64-v3 one (cranegen_kernels.h) */
  cg_rk4_fn rk4_block;
  cg_fn outputs, rhs_driven, outputs_driven;
  /* CasADi work area, sized by the largest of the functions called */
  const double** arg;
  double** res;
  cg_int* iw;
  double* w;
  /* the driven reference at every stage of an interval (4 rows per internal step) */
  double* U;
  long long U_steps;
  double U_rec[CG_NU];
  double coef[CG_ND][CRANEGEN_DRIVE_ORDER + 1]; /* this interval's reference: the derivatives, the jerk estimated */
  double stages[5 * CG_NX]; /* cranegen_rk4_driven_into's scratch */
  double x_out[CG_NX];
  /* statics scratch */
  double Jvalues[CG_NZ * CG_NZ]; /* the Jacobian's nonzeros as CasADi writes them */
  double z[CG_NZ], R[CG_NZ], J[CG_NZ * CG_NZ], cand[CG_NZ], Rc[CG_NZ], A[CG_NZ * CG_NZ], dz[CG_NZ];
  int free_[CG_NZ], n_free;
  double scale[CG_NZ];
  char message[CG_MSG];
};

/* 1 if this CPU runs the x86-64-v3 copy and the environment does not ask for the plain one */
static int use_v3(void) {
#if CG_KERNELS_V3
  const char* forced = getenv("CRANEGEN_KERNELS");
  if (forced && strcmp(forced, "x86-64") == 0) return 0;
  __builtin_cpu_init();
  return __builtin_cpu_supports("x86-64-v3") != 0;
#else
  return 0;
#endif
}

const char* cranegen_kernels(void) { return use_v3() ? "x86-64-v3" : CG_V3_COPY ? "x86-64" : "build flags"; }

int cranegen_n_parameters(void) { return CG_NP; }
int cranegen_n_state(void) { return CG_NX; }
int cranegen_n_outputs(void) { return CG_NY; }
int cranegen_n_drives(void) { return CG_ND; }
int cranegen_n_coordinates(void) { return CG_NQ; }

static int fail(cranegen_crane* c, int status, const char* text) {
  snprintf(c->message, CG_MSG, "%s: %s", CG_VARIANT_NAME, text);
  if (status == CRANEGEN_STATICS_FAILED || status == CRANEGEN_DIVERGED) c->d.ready = 0;
  return status;
}

static void work_size(int (*work)(cg_int*, cg_int*, cg_int*, cg_int*), cg_int* sz) {
  cg_int a, r, i, w;
  if (work(&a, &r, &i, &w)) return;
  if (a > sz[0]) sz[0] = a;
  if (r > sz[1]) sz[1] = r;
  if (i > sz[2]) sz[2] = i;
  if (w > sz[3]) sz[3] = w;
}

cranegen_crane* cranegen_create(const double* p) {
  cranegen_crane* c = (cranegen_crane*)calloc(1, sizeof(cranegen_crane));
  cg_int sz[4] = {4, 4, 1, 1};
  int i, k;
  if (!c) return NULL;
  work_size(CG_FN(outputs_work), sz);
  work_size(CG_FN(rhs_driven_work), sz);
  work_size(CG_FN(outputs_driven_work), sz);
  work_size(CG_FN(statics_work), sz);
  c->arg = (const double**)calloc((size_t)sz[0], sizeof(double*));
  c->res = (double**)calloc((size_t)sz[1], sizeof(double*));
  c->iw = (cg_int*)calloc((size_t)sz[2], sizeof(cg_int));
  c->w = (double*)calloc((size_t)sz[3], sizeof(double));
  if (!c->arg || !c->res || !c->iw || !c->w) {
    cranegen_free(c);
    return NULL;
  }
  c->rk4_block = CG_FN(rk4_block);
  c->outputs = CG_FN(outputs);
  c->rhs_driven = CG_FN(rhs_driven);
  c->outputs_driven = CG_FN(outputs_driven);
#if CG_KERNELS_V3
  if (use_v3()) {
    c->rk4_block = CG_FN3(rk4_block);
    c->outputs = CG_FN3(outputs);
    c->rhs_driven = CG_FN3(rhs_driven);
    c->outputs_driven = CG_FN3(outputs_driven);
  }
#endif
  memcpy(c->d.p, p ? p : CG_DEFAULTS, sizeof(c->d.p));
  c->d.h = CG_DEFAULT_STEP;
  c->d.max_residual = 1e-6;
  c->d.work_cycle = 0;
  for (k = 0; k < CG_ND; ++k) {
    c->d.drive[k][0] = c->d.p[CG_DRIVE_START[k]];
    c->d.drive[k][3] = NAN; /* estimated (cranegen_step); the 4th and 5th derivatives 0 (calloc) */
  }
  /* the solved unknowns: every coordinate but the neutral ones, every multiplier */
  for (i = 0; i < CG_NZ; ++i) {
    int held = 0;
    for (k = 0; k < CG_N_HELD; ++k) held |= (CG_HELD[k] == i);
    if (!held) c->free_[c->n_free++] = i;
  }
  return c;
}

void cranegen_free(cranegen_crane* c) {
  if (!c) return;
  free((void*)c->arg);
  free(c->res);
  free(c->iw);
  free(c->w);
  free(c->U);
  free(c);
}

cranegen_crane* cranegen_copy(const cranegen_crane* c) {
  cranegen_crane* out = cranegen_create(c->d.p);
  if (out) cranegen_assign(out, c);
  return out;
}

void cranegen_assign(cranegen_crane* c, const cranegen_crane* from) {
  c->d = from->d;
  memcpy(c->message, from->message, CG_MSG);
}

size_t cranegen_snapshot_size(void) { return sizeof(cg_dynamic); }
void cranegen_snapshot(const cranegen_crane* c, void* out) { memcpy(out, &c->d, sizeof(cg_dynamic)); }
void cranegen_restore(cranegen_crane* c, const void* in) {
  memcpy(&c->d, in, sizeof(cg_dynamic));
  c->message[0] = 0;
}

int cranegen_set_parameter(cranegen_crane* c, int index, double value) {
  if (index < 0 || index >= CG_NP) return fail(c, CRANEGEN_BAD_ARGUMENT, "parameter index out of range");
  c->d.p[index] = value;
  return CRANEGEN_OK;
}

double cranegen_parameter(const cranegen_crane* c, int index) {
  return (index >= 0 && index < CG_NP) ? c->d.p[index] : NAN;
}

int cranegen_set_step(cranegen_crane* c, double h) {
  if (!(h > 0) || !isfinite(h)) return fail(c, CRANEGEN_BAD_ARGUMENT, "the internal step must be > 0 s");
  c->d.h = h;
  return CRANEGEN_OK;
}

double cranegen_step_size(const cranegen_crane* c) { return c->d.h; }

int cranegen_set_max_residual(cranegen_crane* c, double bound) {
  if (!(bound > 0)) return fail(c, CRANEGEN_BAD_ARGUMENT, "max_residual must be > 0 (m or rad)");
  c->d.max_residual = bound;
  return CRANEGEN_OK;
}

double cranegen_max_residual(const cranegen_crane* c) { return c->d.max_residual; }
int cranegen_work_cycle(const cranegen_crane* c) { return c->d.work_cycle; }
double cranegen_drive(const cranegen_crane* c, int d, int k) {
  return (d >= 0 && d < CG_ND && k >= 0 && k <= CRANEGEN_DRIVE_ORDER) ? c->d.drive[d][k] : NAN;
}

int cranegen_set_work_cycle(cranegen_crane* c, int on) {
  c->d.work_cycle = on ? 1 : 0;
  return CRANEGEN_OK;
}

int cranegen_set_drive(cranegen_crane* c, int d, double r, double r_dot, double r_ddot, double r_dddot) {
  if (d < 0 || d >= CG_ND) return fail(c, CRANEGEN_BAD_ARGUMENT, "drive index out of range");
  c->d.drive[d][0] = r;
  c->d.drive[d][1] = r_dot;
  c->d.drive[d][2] = r_ddot;
  c->d.drive[d][3] = r_dddot;
  c->d.drive[d][4] = 0.0; /* a cubic: the higher terms only from cranegen_set_drive_derivative */
  c->d.drive[d][5] = 0.0;
  return CRANEGEN_OK;
}

int cranegen_set_drive_derivative(cranegen_crane* c, int d, int k, double value) {
  if (d < 0 || d >= CG_ND) return fail(c, CRANEGEN_BAD_ARGUMENT, "drive index out of range");
  if (k < 0 || k > CRANEGEN_DRIVE_ORDER)
    return fail(c, CRANEGEN_BAD_ARGUMENT, "a drive's reference has derivatives 0 to 5 (a quintic per interval)");
  c->d.drive[d][k] = value;
  return CRANEGEN_OK;
}

/* u = [r; r_dot; r_ddot] of every drive at tau (s) after the communication point: the Taylor polynomial
   of degree 5 of the derivatives given there, so a piece of a polynomial profile up to degree 5 (the
   spline profiles of cranegen/study/cycle/profiles.py are quintic) is reproduced exactly within the
   interval.  A cubic (the 4th and 5th derivatives not given) leaves r''''(t) tau^2 / 2 in the acceleration:
   the anti-sway spline's load 2.3e-6 of its E_load away from `simulate --drives` at 1 ms, 4e-11 quintic
   (docs/fmu.md).  Without a jerk given (NAN) it is the backward difference of the accelerations given at
   this point and the last (cranegen_step): holding the acceleration instead would lag it by half an
   interval on average, a bias the position integrates (a drive ramping its acceleration drifts by
   j h t / 2 in velocity, which the Baumgarte terms only partly pull back: 2e-5 m of residual within 2 s
   at 1 ms, 1e-8 with the estimate) */
static void reference_at(const cranegen_crane* c, double tau, double* u) {
  int k;
  for (k = 0; k < CG_ND; ++k) {
    const double* a = c->coef[k];
    /* Horner from the top term: sum a_m tau^m / m!, and its first two derivatives */
    u[k] = a[0] + tau * (a[1] + tau * (a[2] / 2.0 + tau * (a[3] / 6.0 + tau * (a[4] / 24.0 + tau * a[5] / 120.0))));
    u[CG_ND + k] = a[1] + tau * (a[2] + tau * (a[3] / 2.0 + tau * (a[4] / 6.0 + tau * a[5] / 24.0)));
    u[2 * CG_ND + k] = a[2] + tau * (a[3] + tau * (a[4] / 2.0 + tau * a[5] / 6.0));
  }
}

/* this interval's coefficients: the derivatives given, the jerk estimated when not given (NAN) */
static void interval_coefficients(cranegen_crane* c) {
  int k, m;
  for (k = 0; k < CG_ND; ++k) {
    for (m = 0; m <= CRANEGEN_DRIVE_ORDER; ++m) c->coef[k][m] = c->d.drive[k][m];
    if (isnan(c->d.drive[k][3]))
      c->coef[k][3] = c->d.prev_interval > 0 ? (c->d.drive[k][2] - c->d.prev_acc[k]) / c->d.prev_interval : 0.0;
  }
}

static void eval_outputs(cranegen_crane* c) {
  if (c->d.work_cycle) {
    double t = c->d.t0 + (double)c->d.steps * c->d.h;
    c->arg[0] = c->d.x;
    c->arg[1] = &t;
    c->arg[2] = c->d.p;
    c->res[0] = c->d.y;
    c->outputs(c->arg, c->res, c->iw, c->w, 0);
  } else {
    interval_coefficients(c);
    reference_at(c, 0.0, c->U_rec);
    c->arg[0] = c->d.x;
    c->arg[1] = c->U_rec;
    c->arg[2] = c->d.p;
    c->res[0] = c->d.y;
    c->outputs_driven(c->arg, c->res, c->iw, c->w, 0);
  }
}

/* R(z), and with J != NULL its Jacobian dense row-major (CasADi returns it column-compressed) */
static void statics_eval(cranegen_crane* c, const double* z, double* R, double* J) {
  double* values = c->Jvalues;
  const cg_int* sp = CG_FN(statics_sparsity_out)(1);
  cg_int ncol = sp[1], col, k;
  const cg_int* colind = sp + 2;
  const cg_int* row = sp + 2 + ncol + 1;
  c->arg[0] = z;
  c->arg[1] = c->d.p;
  c->res[0] = R;
  c->res[1] = J ? values : NULL;
  CG_FN(statics)(c->arg, c->res, c->iw, c->w, 0);
  if (!J) return;
  memset(J, 0, sizeof(double) * CG_NZ * CG_NZ);
  for (col = 0; col < ncol; ++col)
    for (k = colind[col]; k < colind[col + 1]; ++k) J[row[k] * CG_NZ + col] = values[k];
}

static double scaled_norm(const cranegen_crane* c, const double* R) {
  double norm = 0.0;
  int i;
  for (i = 0; i < c->n_free; ++i) {
    double v = fabs(R[c->free_[i]]) / c->scale[i];
    if (!(v <= norm)) norm = v; /* a NaN propagates, as numpy's max */
  }
  return norm;
}

/* solve A dz = b (n x n, row-major, overwritten) by LU with partial pivoting; 1 if singular */
static int lu_solve(double* A, double* b, int n) {
  int i, j, k;
  for (k = 0; k < n; ++k) {
    int piv = k;
    for (i = k + 1; i < n; ++i)
      if (fabs(A[i * n + k]) > fabs(A[piv * n + k])) piv = i;
    if (A[piv * n + k] == 0.0) return 1;
    if (piv != k) {
      for (j = 0; j < n; ++j) {
        double t = A[k * n + j];
        A[k * n + j] = A[piv * n + j];
        A[piv * n + j] = t;
      }
      {
        double t = b[k];
        b[k] = b[piv];
        b[piv] = t;
      }
    }
    for (i = k + 1; i < n; ++i) {
      double f = A[i * n + k] / A[k * n + k];
      if (f == 0.0) continue;
      for (j = k + 1; j < n; ++j) A[i * n + j] -= f * A[k * n + j];
      b[i] -= f * b[k];
    }
  }
  for (i = n - 1; i >= 0; --i) {
    double s = b[i];
    for (j = i + 1; j < n; ++j) s -= A[i * n + j] * b[j];
    b[i] = s / A[i * n + i];
  }
  return 0;
}

int cranegen_solve_statics(cranegen_crane* c, double t0) {
  const double tol = 1e-9;
  const int max_iter = 50;
  double weight = 0.0, norm = INFINITY;
  int i, j, k, it, nf = c->n_free;
  char text[512];
  if (!isfinite(t0)) return fail(c, CRANEGEN_BAD_ARGUMENT, "the start time must be finite");
  c->d.ready = 0;
  if (!c->d.work_cycle) /* driven: the statics hold the drives where their inputs are (simulate --drives) */
    for (k = 0; k < CG_ND; ++k) c->d.p[CG_DRIVE_START[k]] = c->d.drive[k][0];
  for (k = 0; k < CG_N_MASS; ++k) weight += c->d.p[CG_MASS_PARAMS[k]];
  weight *= c->d.p[CG_GRAVITY];
  for (i = 0; i < nf; ++i) c->scale[i] = c->free_[i] < CG_NQ ? weight : 1.0;
  for (i = 0; i < CG_NZ; ++i) c->z[i] = i < CG_NQ ? CG_INITIAL_GUESS[i] : 0.0;
  for (it = 0; it <= max_iter; ++it) {
    double alpha = 1.0;
    statics_eval(c, c->z, c->R, c->J);
    norm = scaled_norm(c, c->R);
    c->d.statics_iterations = it;
    c->d.statics_norm = norm;
    if (!isfinite(norm) || norm <= tol || it == max_iter) break;
    for (i = 0; i < nf; ++i) {
      for (j = 0; j < nf; ++j) c->A[i * nf + j] = c->J[c->free_[i] * CG_NZ + c->free_[j]];
      c->dz[i] = -c->R[c->free_[i]];
    }
    if (lu_solve(c->A, c->dz, nf)) {
      snprintf(text, sizeof text, "statics: singular Jacobian at Newton iteration %d (max |scaled residual| = %.3e)",
               it, norm);
      return fail(c, CRANEGEN_STATICS_FAILED, text);
    }
    /* halve the step until the scaled residual decreases; if none does, the full step */
    while (alpha > 1e-3) {
      int finite = 1;
      memcpy(c->cand, c->z, sizeof c->cand);
      for (i = 0; i < nf; ++i) c->cand[c->free_[i]] += alpha * c->dz[i];
      statics_eval(c, c->cand, c->Rc, NULL);
      for (i = 0; i < CG_NZ; ++i) finite &= isfinite(c->Rc[i]) != 0;
      if (finite && scaled_norm(c, c->Rc) < norm) break;
      alpha *= 0.5;
    }
    if (!(alpha > 1e-3)) alpha = 1.0;
    for (i = 0; i < nf; ++i) c->z[c->free_[i]] += alpha * c->dz[i];
  }
  if (!(isfinite(norm) && norm <= tol)) {
    snprintf(text, sizeof text, "statics did not converge: max |scaled residual| = %.3e after %d Newton iterations "
             "(tolerance %g; the C step API has plain Newton only, not the pseudo-transient fallback of "
             "cranegen/engine/statics.py)", norm, c->d.statics_iterations, tol);
    return fail(c, CRANEGEN_STATICS_FAILED, text);
  }
  memset(c->d.x, 0, sizeof c->d.x);
  memcpy(c->d.x, c->z, sizeof(double) * CG_NQ);
  c->d.t0 = t0;
  c->d.steps = 0;
  c->d.prev_interval = 0.0;
  {
    /* the tensions at rest, from the law's outputs at t = t0 as engine/statics.py does */
    int was = c->d.work_cycle;
    c->d.work_cycle = 1;
    eval_outputs(c);
    c->d.work_cycle = was;
    for (k = 0; k < CG_N_TENSIONS; ++k)
      if (!(c->d.y[CG_TENSION_FIRST + k] > 0)) {
        snprintf(text, sizeof text, "statics: rope %d (0-based, as ROPES) is slack at the equilibrium found "
                 "(tension %.3e N); the load cannot hang from it", k, c->d.y[CG_TENSION_FIRST + k]);
        return fail(c, CRANEGEN_STATICS_FAILED, text);
      }
  }
  eval_outputs(c);
  c->d.ready = 1;
  c->message[0] = 0;
  return CRANEGEN_OK;
}

void cranegen_statics_info(const cranegen_crane* c, int* iterations, double* scaled_residual) {
  if (iterations) *iterations = c->d.statics_iterations;
  if (scaled_residual) *scaled_residual = c->d.statics_norm;
}

int cranegen_reserve_steps(cranegen_crane* c, long long n) {
  if (n <= c->U_steps) return CRANEGEN_OK;
  {
    double* U = (double*)realloc(c->U, sizeof(double) * 4 * CG_NU * (size_t)n);
    if (!U) return fail(c, CRANEGEN_NO_MEMORY, "out of memory for the driven reference");
    c->U = U;
    c->U_steps = n;
  }
  return CRANEGEN_OK;
}

static const double STAGE[4] = {CG_EDGE, 0.5, 0.5, 1.0 - CG_EDGE};

int cranegen_step(cranegen_crane* c, double interval) {
  double h = c->d.h;
  long long n = llround(interval / h), got, s;
  char text[512];
  if (!c->d.ready) return fail(c, CRANEGEN_BAD_ARGUMENT, c->message[0] ? c->message + strlen(CG_VARIANT_NAME) + 2
                                                                       : "no static equilibrium solved yet");
  if (!(interval > 0) || n < 1 || fabs((double)n * h - interval) > 1e-9 * interval) {
    snprintf(text, sizeof text, "the communication interval %.17g s is not a whole number of internal steps "
             "of %.17g s", interval, h);
    return fail(c, CRANEGEN_BAD_ARGUMENT, text);
  }
  if (c->d.work_cycle) {
    /* the generated block, as cranegen/engine/integrate.py calls it: time from the step count */
    got = c->rk4_block(c->d.x, c->d.t0, c->d.steps, h, n, 1, c->d.p, c->d.max_residual, c->x_out, c->d.y);
  } else {
    int st = cranegen_reserve_steps(c, n), k;
    if (st) return st;
    interval_coefficients(c);
    for (s = 0; s < n; ++s)
      for (k = 0; k < 4; ++k) reference_at(c, ((double)s + STAGE[k]) * h, c->U + (s * 4 + k) * CG_NU);
    reference_at(c, (double)n * h, c->U_rec);
    got = cranegen_rk4_driven_into((void*)c->rhs_driven, (void*)c->outputs_driven, c->arg, c->res, c->iw,
                                   c->w, CG_NX, CG_NU, CG_NY, CG_PHI_FIRST, CG_N_PHI, c->d.x, c->U, h, n, 1,
                                   c->d.p, c->U_rec, c->d.max_residual, c->x_out, c->d.y, c->stages);
  }
  c->d.steps += n;
  {
    int k;
    for (k = 0; k < CG_ND; ++k) c->d.prev_acc[k] = c->d.drive[k][2];
    c->d.prev_interval = interval;
  }
  if (got < 1) {
    snprintf(text, sizeof text, "diverged in the interval ending at t = %.6f s: the state is not finite or a "
             "constraint residual exceeds max_residual = %g (max |Phi| = %.3e)",
             cranegen_time(c), c->d.max_residual, cranegen_max_constraint_residual(c));
    return fail(c, CRANEGEN_DIVERGED, text);
  }
  return CRANEGEN_OK;
}

double cranegen_time(const cranegen_crane* c) { return c->d.t0 + (double)c->d.steps * c->d.h; }
long long cranegen_steps_done(const cranegen_crane* c) { return c->d.steps; }
const double* cranegen_state(const cranegen_crane* c) { return c->d.x; }
const double* cranegen_outputs(const cranegen_crane* c) { return c->d.y; }

double cranegen_max_constraint_residual(const cranegen_crane* c) {
  double m = 0.0;
  int k;
  for (k = 0; k < CG_N_PHI; ++k) {
    double v = fabs(c->d.y[CG_PHI_FIRST + k]);
    if (!(v <= m)) m = v;
  }
  return m;
}

int cranegen_set_state(cranegen_crane* c, const double* x) {
  memcpy(c->d.x, x, sizeof c->d.x);
  eval_outputs(c);
  return CRANEGEN_OK;
}

int cranegen_ready(const cranegen_crane* c) { return c->d.ready; }
const char* cranegen_message(const cranegen_crane* c) { return c->message; }
