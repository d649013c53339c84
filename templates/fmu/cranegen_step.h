/* ------------------------------------------------------------------------
 * cranegen's C step API: one generated crane variant, stepped from C.
 *
 * A library built by `cranegen fmu` holds one variant; its constants (sizes,
 * the parameter defaults, the statics' initial guess, ...) are in
 * cranegen_model.h beside this file, rendered from the generated module's
 * declarations (generated/<variant>.py).  Element orders are those of that
 * module: p as PARAMETERS, x = [q; q_dot; W_constraint; W_dissipated] as
 * STATE, y as OUTPUTS, drives as DRIVE_RECORDS.  SI units throughout.
 *
 * Life of a crane:
 *   cranegen_crane* c = cranegen_create(NULL);        defaults of every parameter
 *   cranegen_set_parameter(c, i, value);               any, before the statics
 *   cranegen_set_step(c, 1e-4);                        the internal RK4 step, s
 *   cranegen_set_work_cycle(c, 1);                     1: the model's own drive law; 0: drive inputs
 *   cranegen_set_drive(c, d, r, r_dot, r_ddot, r_dddot); driven: the reference at the current time
 *   cranegen_set_drive_derivative(c, d, 4, r4);       (and 5: a quintic profile's piece, exactly)
 *   cranegen_solve_statics(c, t0);                     static equilibrium at rest, time t0
 *   while (...) { cranegen_set_drive(...); cranegen_step(c, 1e-3); y = cranegen_outputs(c); }
 *   cranegen_free(c);
 *
 * Nothing is allocated after cranegen_create except the first time a
 * communication interval holds more internal steps than any before
 * (the driven reference's buffer grows then; cranegen_reserve_steps
 * reserves it ahead).  No function writes to stdout or exits: a failure
 * returns a nonzero status and cranegen_message says what happened.
 * ------------------------------------------------------------------------ */
#ifndef CRANEGEN_STEP_H
#define CRANEGEN_STEP_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct cranegen_crane cranegen_crane;

/* status codes */
#define CRANEGEN_OK 0
#define CRANEGEN_BAD_ARGUMENT 1  /* a value or call out of place (the message says which) */
#define CRANEGEN_STATICS_FAILED 2 /* Newton did not converge, a singular Jacobian or a slack rope */
#define CRANEGEN_DIVERGED 3      /* the state stopped being finite or |Phi| exceeded max_residual */
#define CRANEGEN_NO_MEMORY 4

/* the copy of the generated step functions a crane created now runs: "x86-64-v3" (AVX2), "x86-64" (the
   plain copy of a portable build) or "build flags" (a build with one copy: --native, or a compiler
   without the second; cranegen_kernels.h).  The same numbers either way */
const char* cranegen_kernels(void);

/* sizes of the arrays below (the variant's, as in cranegen_model.h) */
int cranegen_n_parameters(void);
int cranegen_n_state(void);
int cranegen_n_outputs(void);
int cranegen_n_drives(void);
int cranegen_n_coordinates(void);

/* A crane with parameters p (cranegen_n_parameters() values, SI) or, for NULL, the defaults; NULL when
   out of memory.  Not for two threads at once; any number of cranes may live side by side. */
cranegen_crane* cranegen_create(const double* p);
void cranegen_free(cranegen_crane* c);
/* a copy of c (state, parameters, inputs): a roll-back point; NULL when out of memory */
cranegen_crane* cranegen_copy(const cranegen_crane* c);
/* c = from (both existing cranes of this library) */
void cranegen_assign(cranegen_crane* c, const cranegen_crane* from);

/* everything a roll-back restores (parameters, state, inputs, time), as bytes: a snapshot is only
   restored into a crane of the same library */
size_t cranegen_snapshot_size(void);
void cranegen_snapshot(const cranegen_crane* c, void* out);
void cranegen_restore(cranegen_crane* c, const void* in);

int cranegen_set_parameter(cranegen_crane* c, int index, double value);
double cranegen_parameter(const cranegen_crane* c, int index);
/* internal RK4 step h > 0 (s) */
int cranegen_set_step(cranegen_crane* c, double h);
double cranegen_step_size(const cranegen_crane* c);
/* a constraint residual |Phi| above this (m or rad) stops a step as diverged (default 1e-6) */
int cranegen_set_max_residual(cranegen_crane* c, double bound);
double cranegen_max_residual(const cranegen_crane* c);
/* 1: the drives follow the model's own law of the parameters (cranegen simulate); 0: cranegen_set_drive */
int cranegen_set_work_cycle(cranegen_crane* c, int on);
/* the highest derivative of a drive's reference: within an interval it is a polynomial of this degree */
#define CRANEGEN_DRIVE_ORDER 5
/* drive d (0-based, as DRIVE_RECORDS) at the current communication point: position r (m or rad), its
   first three derivatives, the 4th and 5th set to 0; within the next interval the reference is the
   Taylor polynomial of the derivatives given.  r_dddot NAN (the default): estimated as the backward
   difference of r_ddot over the last interval */
int cranegen_set_drive(cranegen_crane* c, int d, double r, double r_dot, double r_ddot, double r_dddot);
/* derivative k (0 ... CRANEGEN_DRIVE_ORDER) of drive d's reference at the current communication point,
   the others unchanged: with all six of a quintic profile's piece, the interval follows that piece
   exactly.  Each stays until set again (the jerk NAN: estimated, as above) */
int cranegen_set_drive_derivative(cranegen_crane* c, int d, int k, double value);
int cranegen_work_cycle(const cranegen_crane* c);
/* derivative k (0: position ... 5) of drive d as last set (NAN out of range) */
double cranegen_drive(const cranegen_crane* c, int d, int k);

/* The static equilibrium at rest (Newton-Raphson on the generated statics residual, as
   cranegen/engine/newton.py's plain Newton) and the state x = [q_s; 0; 0; 0] at time t0 (s).
   Driven (work cycle off): the drives' start parameters are first set to the drive positions given. */
int cranegen_solve_statics(cranegen_crane* c, double t0);
/* Newton iterations and the final max |scaled residual| of the last statics solve */
void cranegen_statics_info(const cranegen_crane* c, int* iterations, double* scaled_residual);

/* Advance by one communication interval (s), a whole number of internal steps. */
int cranegen_step(cranegen_crane* c, double interval);
/* reserve the driven reference for intervals of up to n internal steps (no allocation in the steps) */
int cranegen_reserve_steps(cranegen_crane* c, long long n);

double cranegen_time(const cranegen_crane* c);
long long cranegen_steps_done(const cranegen_crane* c);
const double* cranegen_state(const cranegen_crane* c);   /* x, cranegen_n_state() values */
const double* cranegen_outputs(const cranegen_crane* c); /* y at the current time, cranegen_n_outputs() */
double cranegen_max_constraint_residual(const cranegen_crane* c); /* max |Phi| at the current time */
/* overwrite the state (e.g. a tool's restored one); the outputs are recomputed */
int cranegen_set_state(cranegen_crane* c, const double* x);
/* 1 after a successful statics solve until a failure; 0 otherwise */
int cranegen_ready(const cranegen_crane* c);
/* what the last failure was ("" if none) */
const char* cranegen_message(const cranegen_crane* c);

#ifdef __cplusplus
}
#endif
#endif
