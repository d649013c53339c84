
/* ------------------------------------------------------------------------
 * Time stepping for variant "${variant}" (rendered from templates/rk4_block.in.c).
 *
 * Classical fourth-order Runge-Kutta at a constant step h:
 *   k1 = F(x, t)            k2 = F(x + h/2 k1, t + h/2)
 *   k3 = F(x + h/2 k2, t + h/2)   k4 = F(x + h k3, t + h)
 *   x(t + h) = x + h/6 (k1 + 2 k2 + 2 k3 + k4)
 * with F = ${variant}_rhs.  One call advances n_out recording intervals of
 * `substeps` steps each and writes the state and ${variant}_outputs at the end
 * of every interval, so Python calls compiled code once per block.
 *
 * Time is t0 + (i * substeps + s) * h, computed from integers at each step,
 * so it does not accumulate rounding error.  The k1 and k4 stages are
 * evaluated CRANEGEN_EDGE h inside the step (the right limit of its start, the left
 * limit of its end): with drive windows [t_start, t_end) on the step grid, a
 * jump of a drive's acceleration then falls between two steps and costs RK4
 * no order of accuracy.
 * ------------------------------------------------------------------------ */

#define CRANEGEN_NX ${nx}
#define CRANEGEN_EDGE ${stage_offset}  /* the first and last RK4 stages sit this fraction of h inside the step
                                   (RK4_STAGE_OFFSET of cranegen/codegen/emit.py) */
#define CRANEGEN_NY ${ny}

typedef struct {
  const casadi_real* arg[${sz_arg}];
  casadi_real* res[${sz_res}];
  casadi_int iw[${sz_iw}];
  casadi_real w[${sz_w}];
} cranegen_${variant}_work;

static void cranegen_${variant}_eval_rhs(cranegen_${variant}_work* wk, const casadi_real* x,
                                         casadi_real t, const casadi_real* p, casadi_real* xdot) {
  wk->arg[0] = x;
  wk->arg[1] = &t;
  wk->arg[2] = p;
  wk->res[0] = xdot;
  ${variant}_rhs(wk->arg, wk->res, wk->iw, wk->w, 0);
}

static void cranegen_${variant}_eval_outputs(cranegen_${variant}_work* wk, const casadi_real* x,
                                             casadi_real t, const casadi_real* p, casadi_real* y) {
  wk->arg[0] = x;
  wk->arg[1] = &t;
  wk->arg[2] = p;
  wk->res[0] = y;
  ${variant}_outputs(wk->arg, wk->res, wk->iw, wk->w, 0);
}

CASADI_SYMBOL_EXPORT int ${variant}_state_size(void) { return CRANEGEN_NX; }
CASADI_SYMBOL_EXPORT int ${variant}_output_size(void) { return CRANEGEN_NY; }

/* Advance x (in place) by n_out * substeps RK4 steps of size h from time
 * t0 + step0 * h.  Row i of x_out / y_out receives the state / outputs after
 * interval i.  Returns the number of intervals completed: fewer than n_out
 * when the state stops being finite or |Phi| exceeds max_residual (the
 * offending interval is still written, so the caller can name it). */
CASADI_SYMBOL_EXPORT long long ${variant}_rk4_block(casadi_real* x, casadi_real t0, long long step0,
                                                     casadi_real h, long long substeps, long long n_out,
                                                     const casadi_real* p, casadi_real max_residual,
                                                     casadi_real* x_out, casadi_real* y_out) {
  cranegen_${variant}_work wk;
  casadi_real k1[CRANEGEN_NX], k2[CRANEGEN_NX], k3[CRANEGEN_NX], k4[CRANEGEN_NX], xs[CRANEGEN_NX];
  long long i, s, j;
  for (i = 0; i < n_out; ++i) {
    int bad = 0;
    for (s = 0; s < substeps; ++s) {
      casadi_real t = t0 + (casadi_real)(step0 + i * substeps + s) * h;
      /* the first stage at the right limit of the step's start, the last at the left limit of its
         end (CRANEGEN_EDGE * h inside the step: far above the rounding of t, far below any
         physics): a law whose acceleration jumps where a drive window [t_start, t_end) begins or
         ends (harmonic) is integrated with one-sided values on both sides of the jump */
      casadi_real t_first = t + CRANEGEN_EDGE * h;
      casadi_real t_last = t0 + (casadi_real)(step0 + i * substeps + s + 1) * h - CRANEGEN_EDGE * h;
      cranegen_${variant}_eval_rhs(&wk, x, t_first, p, k1);
      for (j = 0; j < CRANEGEN_NX; ++j) xs[j] = x[j] + 0.5 * h * k1[j];
      cranegen_${variant}_eval_rhs(&wk, xs, t + 0.5 * h, p, k2);
      for (j = 0; j < CRANEGEN_NX; ++j) xs[j] = x[j] + 0.5 * h * k2[j];
      cranegen_${variant}_eval_rhs(&wk, xs, t + 0.5 * h, p, k3);
      for (j = 0; j < CRANEGEN_NX; ++j) xs[j] = x[j] + h * k3[j];
      cranegen_${variant}_eval_rhs(&wk, xs, t_last, p, k4);
      for (j = 0; j < CRANEGEN_NX; ++j) x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
    {
      casadi_real t_end = t0 + (casadi_real)(step0 + (i + 1) * substeps) * h;
      casadi_real* y = y_out + i * CRANEGEN_NY;
      cranegen_${variant}_eval_outputs(&wk, x, t_end, p, y);
      for (j = 0; j < CRANEGEN_NX; ++j) {
        x_out[i * CRANEGEN_NX + j] = x[j];
        if (!isfinite(x[j])) bad = 1;
      }
      for (j = ${phi_first}; j < ${phi_first} + ${n_phi}; ++j) {
        if (!(fabs(y[j]) <= max_residual)) bad = 1;
      }
    }
    if (bad) return i;
  }
  return n_out;
}
