/* ------------------------------------------------------------------------
 * FMI 2.0 Co-Simulation on top of cranegen's C step API (cranegen_step.h).
 *
 * Not generated: one file for every variant.  The variables (value
 * reference -> what it is) come from cranegen_fmu_vars.h, rendered by
 * `cranegen fmu` from the same list as modelDescription.xml, so the two
 * cannot disagree.  Reals: parameters (fixed: set before initialisation),
 * the internal step and residual bound, drive inputs (position, velocity,
 * acceleration), wind inputs, and outputs (the coordinates and their rates,
 * every recorded output of the generated module, the largest |Phi|).
 * Boolean 0: work_cycle.
 *
 * Errors go to the tool as an fmi2Status and a logger message; nothing here
 * exits or prints.  After a diverged step the instance is in its error
 * state: every later step returns fmi2Error until fmi2Reset or
 * fmi2SetFMUstate to an earlier state.
 * ------------------------------------------------------------------------ */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cranegen_fmu_vars.h"
#include "cranegen_step.h"
#include "fmi2_decl.h"

/* a variant without wind keeps one unused slot (no zero-length arrays) */
#define WIND_SLOTS (CG_N_WIND > 0 ? CG_N_WIND : 1)

enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED, MODE_ERROR };

typedef struct {
  cranegen_crane* crane;
  char* name;
  fmi2CallbackFunctions cb;
  int logging, mode, dirty;
  double start_time;
  double rate[WIND_SLOTS];   /* the wind inputs' first derivatives */
  double wind[WIND_SLOTS];   /* the wind inputs */
} instance;

/* what fmi2GetFMUstate keeps: the crane's snapshot and the wrapper's own fields */
typedef struct {
  int mode, dirty;
  double start_time, rate[WIND_SLOTS], wind[WIND_SLOTS];
} wrapper_state;

static void logf_(instance* in, fmi2Status status, const char* category, const char* fmt, ...) {
  char text[1400];
  va_list ap;
  if (!in || !in->cb.logger) return;
  if (!in->logging && status == fmi2OK) return;
  va_start(ap, fmt);
  vsnprintf(text, sizeof text, fmt, ap);
  va_end(ap);
  in->cb.logger(in->cb.componentEnvironment, in->name, status, category, "%s", text);
}

static fmi2Status error(instance* in, const char* fmt, const char* what) {
  logf_(in, fmi2Error, "logStatusError", fmt, what);
  return fmi2Error;
}

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
  (void)nCategories;
  (void)categories;
  if (!c) return fmi2Error;
  ((instance*)c)->logging = loggingOn;
  return fmi2OK;
}

static void reset_inputs(instance* in) {
  int k;
  /* the drives' derivatives live in the crane (cranegen_create: the jerk estimated unless given) */
  memset(in->rate, 0, sizeof in->rate);
  for (k = 0; k < CG_N_WIND; ++k) in->wind[k] = cranegen_parameter(in->crane, CG_WIND[k].param);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
  instance* in;
  (void)fmuResourceLocation;
  (void)visible;
  if (!functions || !instanceName) return NULL;
  if (fmuType != fmi2CoSimulation || !fmuGUID || strcmp(fmuGUID, CG_GUID) != 0) {
    if (functions->logger)
      functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                        fmuType != fmi2CoSimulation ? "this FMU is for Co-Simulation only"
                                                    : "the GUID does not match this FMU's modelDescription.xml");
    return NULL;
  }
  in = (instance*)calloc(1, sizeof(instance));
  if (!in) return NULL;
  memcpy((void*)&in->cb, functions, sizeof in->cb);
  in->name = (char*)malloc(strlen(instanceName) + 1);
  in->crane = cranegen_create(NULL);
  if (!in->name || !in->crane) {
    free(in->name);
    cranegen_free(in->crane);
    free(in);
    return NULL;
  }
  strcpy(in->name, instanceName);
  in->logging = loggingOn;
  in->mode = MODE_INSTANTIATED;
  in->dirty = 1;
  reset_inputs(in);
  return in;
}

void fmi2FreeInstance(fmi2Component c) {
  instance* in = (instance*)c;
  if (!in) return;
  cranegen_free(in->crane);
  free(in->name);
  free(in);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
  instance* in = (instance*)c;
  (void)toleranceDefined;
  (void)tolerance;
  (void)stopTimeDefined;
  (void)stopTime;
  if (!in) return fmi2Error;
  if (in->mode != MODE_INSTANTIATED) return error(in, "%s", "fmi2SetupExperiment only before initialisation");
  in->start_time = startTime;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  instance* in = (instance*)c;
  if (!in) return fmi2Error;
  if (in->mode != MODE_INSTANTIATED) return error(in, "%s", "fmi2EnterInitializationMode out of order");
  in->mode = MODE_INIT;
  return fmi2OK;
}

/* wind inputs and their rates into the parameters at the current time (codegen/wind.py's pieces) */
static void apply_wind(instance* in) {
  int k;
  for (k = 0; k < CG_N_WIND; ++k) {
    cranegen_set_parameter(in->crane, CG_WIND[k].param, in->wind[k]);
    if (CG_WIND[k].rate >= 0) cranegen_set_parameter(in->crane, CG_WIND[k].rate, in->rate[k]);
  }
  if (CG_WIND_TIME >= 0) cranegen_set_parameter(in->crane, CG_WIND_TIME, cranegen_time(in->crane));
}

static fmi2Status solve(instance* in) {
  apply_wind(in);
  if (CG_WIND_TIME >= 0) cranegen_set_parameter(in->crane, CG_WIND_TIME, in->start_time);
  if (cranegen_solve_statics(in->crane, in->start_time) != CRANEGEN_OK) {
    in->mode = MODE_ERROR;
    return error(in, "%s", cranegen_message(in->crane));
  }
  in->dirty = 0;
  {
    int it;
    double norm;
    cranegen_statics_info(in->crane, &it, &norm);
    logf_(in, fmi2OK, "logEvents", "static equilibrium: %d Newton iterations, max |scaled residual| %.2e", it, norm);
  }
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  instance* in = (instance*)c;
  fmi2Status st = fmi2OK;
  if (!in) return fmi2Error;
  if (in->mode != MODE_INIT) return error(in, "%s", "fmi2ExitInitializationMode out of order");
  if (in->dirty || !cranegen_ready(in->crane)) st = solve(in);
  if (st == fmi2OK) in->mode = MODE_STEP;
  return st;
}

fmi2Status fmi2Terminate(fmi2Component c) {
  instance* in = (instance*)c;
  if (!in) return fmi2Error;
  in->mode = MODE_TERMINATED;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
  instance* in = (instance*)c;
  cranegen_crane* fresh;
  if (!in) return fmi2Error;
  fresh = cranegen_create(NULL);
  if (!fresh) return error(in, "%s", "out of memory");
  cranegen_free(in->crane);
  in->crane = fresh;
  in->mode = MODE_INSTANTIATED;
  in->dirty = 1;
  in->start_time = 0.0;
  reset_inputs(in);
  return fmi2OK;
}

static double get_real(instance* in, const cg_var* v) {
  cranegen_crane* c = in->crane;
  switch (v->kind) {
    case V_PARAM: return cranegen_parameter(c, v->index);
    case V_STEP: return cranegen_step_size(c);
    case V_MAXRES: return cranegen_max_residual(c);
    case V_POS: case V_VEL: case V_ACC: return cranegen_drive(c, v->index, v->kind - V_POS);
    case V_WIND: return in->wind[v->index];
    case V_STATE: return cranegen_state(c)[v->index];
    case V_OUTPUT: return cranegen_outputs(c)[v->index];
    case V_MAXPHI: return cranegen_max_constraint_residual(c);
    default: return NAN;
  }
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
  instance* in = (instance*)c;
  size_t i;
  if (!in) return fmi2Error;
  for (i = 0; i < nvr; ++i) {
    const cg_var* v;
    if (vr[i] >= CG_N_REALS) return error(in, "%s", "fmi2GetReal: unknown value reference");
    v = &CG_REALS[vr[i]];
    /* an output asked for during initialisation: the equilibrium of the values set so far */
    if (in->mode == MODE_INIT && v->kind >= V_STATE && (in->dirty || !cranegen_ready(in->crane)))
      if (solve(in) != fmi2OK) return fmi2Error;
    value[i] = get_real(in, v);
  }
  return fmi2OK;
}

static fmi2Status set_real(instance* in, const cg_var* v, double x) {
  cranegen_crane* c = in->crane;
  int fixed = v->kind == V_PARAM || v->kind == V_STEP || v->kind == V_MAXRES;
  if (fixed && in->mode != MODE_INSTANTIATED && in->mode != MODE_INIT)
    return error(in, "%s", "fmi2SetReal: parameters are fixed after initialisation");
  if (v->kind >= V_STATE) return error(in, "%s", "fmi2SetReal: outputs cannot be set");
  if (in->mode == MODE_TERMINATED) return error(in, "%s", "fmi2SetReal after fmi2Terminate");
  switch (v->kind) {
    case V_PARAM: cranegen_set_parameter(c, v->index, x); break;
    case V_STEP:
      if (cranegen_set_step(c, x)) return error(in, "%s", cranegen_message(c));
      break;
    case V_MAXRES:
      if (cranegen_set_max_residual(c, x)) return error(in, "%s", cranegen_message(c));
      break;
    case V_POS: case V_VEL: case V_ACC: cranegen_set_drive_derivative(c, v->index, v->kind - V_POS, x); break;
    case V_WIND: in->wind[v->index] = x; break;
    default: break;
  }
  if (in->mode != MODE_STEP) in->dirty = 1;
  return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
  instance* in = (instance*)c;
  size_t i;
  if (!in) return fmi2Error;
  for (i = 0; i < nvr; ++i) {
    if (vr[i] >= CG_N_REALS) return error(in, "%s", "fmi2SetReal: unknown value reference");
    if (set_real(in, &CG_REALS[vr[i]], value[i]) != fmi2OK) return fmi2Error;
  }
  return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
  (void)vr;
  (void)value;
  return nvr ? error((instance*)c, "%s", "this FMU has no Integer variables") : fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
  (void)vr;
  (void)value;
  return nvr ? error((instance*)c, "%s", "this FMU has no Integer variables") : fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
  instance* in = (instance*)c;
  size_t i;
  if (!in) return fmi2Error;
  for (i = 0; i < nvr; ++i) {
    if (vr[i] != CG_VR_WORK_CYCLE) return error(in, "%s", "fmi2GetBoolean: unknown value reference");
    value[i] = cranegen_work_cycle(in->crane);
  }
  return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
  instance* in = (instance*)c;
  size_t i;
  if (!in) return fmi2Error;
  for (i = 0; i < nvr; ++i) {
    if (vr[i] != CG_VR_WORK_CYCLE) return error(in, "%s", "fmi2SetBoolean: unknown value reference");
    if (in->mode != MODE_INSTANTIATED && in->mode != MODE_INIT)
      return error(in, "%s", "fmi2SetBoolean: work_cycle is fixed after initialisation");
    cranegen_set_work_cycle(in->crane, value[i]);
    in->dirty = 1;
  }
  return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
  (void)vr;
  (void)value;
  return nvr ? error((instance*)c, "%s", "this FMU has no String variables") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
  (void)vr;
  (void)value;
  return nvr ? error((instance*)c, "%s", "this FMU has no String variables") : fmi2OK;
}

/* -- FMU state: a snapshot of the crane and the wrapper's fields, as one block of bytes -------------- */
static size_t state_size(void) { return sizeof(wrapper_state) + cranegen_snapshot_size(); }

static void save(const instance* in, char* out) {
  wrapper_state w;
  memset(&w, 0, sizeof w);
  w.mode = in->mode;
  w.dirty = in->dirty;
  w.start_time = in->start_time;
  memcpy(w.rate, in->rate, sizeof w.rate);
  memcpy(w.wind, in->wind, sizeof w.wind);
  memcpy(out, &w, sizeof w);
  cranegen_snapshot(in->crane, out + sizeof w);
}

static void load(instance* in, const char* from) {
  wrapper_state w;
  memcpy(&w, from, sizeof w);
  in->mode = w.mode;
  in->dirty = w.dirty;
  in->start_time = w.start_time;
  memcpy(in->rate, w.rate, sizeof w.rate);
  memcpy(in->wind, w.wind, sizeof w.wind);
  cranegen_restore(in->crane, from + sizeof w);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* state) {
  instance* in = (instance*)c;
  if (!in || !state) return fmi2Error;
  if (!*state) *state = malloc(state_size());
  if (!*state) return error(in, "%s", "out of memory for the FMU state");
  save(in, (char*)*state);
  return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
  instance* in = (instance*)c;
  if (!in || !state) return fmi2Error;
  load(in, (const char*)state);
  return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* state) {
  (void)c;
  if (state) {
    free(*state);
    *state = NULL;
  }
  return fmi2OK;
}

/* serialized: CG_GUID's first 32 characters (a state of another FMU is refused), then the block */
#define SERIAL_TAG 32

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t* size) {
  (void)c;
  (void)state;
  *size = SERIAL_TAG + state_size();
  return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte serializedState[], size_t size) {
  instance* in = (instance*)c;
  if (!in || !state || size < SERIAL_TAG + state_size()) return error(in, "%s", "fmi2SerializeFMUstate: buffer too small");
  memcpy(serializedState, CG_GUID, SERIAL_TAG); /* "{" and 31 hex digits and dashes of the GUID */
  memcpy(serializedState + SERIAL_TAG, state, state_size());
  return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate* state) {
  instance* in = (instance*)c;
  char tag[SERIAL_TAG];
  if (!in) return fmi2Error;
  memcpy(tag, CG_GUID, SERIAL_TAG);
  if (size != SERIAL_TAG + state_size() || memcmp(tag, serializedState, SERIAL_TAG) != 0)
    return error(in, "%s", "fmi2DeSerializeFMUstate: not a state of this FMU");
  if (!*state) *state = malloc(state_size());
  if (!*state) return error(in, "%s", "out of memory for the FMU state");
  memcpy(*state, serializedState + SERIAL_TAG, state_size());
  return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
  (void)vUnknown_ref;
  (void)nUnknown;
  (void)vKnown_ref;
  (void)nKnown;
  (void)dvKnown;
  (void)dvUnknown;
  return error((instance*)c, "%s", "directional derivatives are not provided (providesDirectionalDerivative=false)");
}

/* A drive's reference within the next interval is the Taylor polynomial of degree CRANEGEN_DRIVE_ORDER (5)
   of its derivatives at the communication point: derivative k is the position input for k = 0, the
   velocity input 1, the acceleration input 2, and derivative `order` of an input is derivative
   (its own + order), so the jerk is order 1 of the acceleration (or 2 of the velocity, 3 of the
   position) and the 5th derivative order 3 of the acceleration.  FMI 2.0 declares no highest order
   (only canInterpolateInputs): a derivative past the 5th is refused.  Each value stays until set again,
   the last one set wins.  Order 1 of a wind input is its rate of change. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
  instance* in = (instance*)c;
  size_t i;
  if (!in) return fmi2Error;
  for (i = 0; i < nvr; ++i) {
    const cg_var* v;
    if (vr[i] >= CG_N_REALS) return error(in, "%s", "fmi2SetRealInputDerivatives: unknown value reference");
    v = &CG_REALS[vr[i]];
    if (v->kind == V_POS || v->kind == V_VEL || v->kind == V_ACC) {
      int k = v->kind - V_POS + order[i];
      if (order[i] < 1 || k > CRANEGEN_DRIVE_ORDER)
        return error(in, "%s", "fmi2SetRealInputDerivatives: order out of range (a drive's reference has "
                     "derivatives up to the 5th: order 1-5 of a position, 1-4 of a velocity, 1-3 of an "
                     "acceleration)");
      cranegen_set_drive_derivative(in->crane, v->index, k, value[i]);
    } else if (v->kind == V_WIND && order[i] == 1) {
      in->rate[v->index] = value[i];
    } else {
      return error(in, "%s", "fmi2SetRealInputDerivatives: not a continuous input, or order out of range");
    }
  }
  return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
  (void)vr;
  (void)order;
  (void)value;
  return nvr ? error((instance*)c, "%s", "output derivatives are not provided (maxOutputDerivativeOrder=0)")
             : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
  instance* in = (instance*)c;
  double t;
  (void)noSetFMUStatePriorToCurrentPoint;
  if (!in) return fmi2Error;
  if (in->mode == MODE_ERROR)
    return error(in, "%s", "fmi2DoStep after an error: fmi2Reset, or fmi2SetFMUstate to an earlier state");
  if (in->mode != MODE_STEP) return error(in, "%s", "fmi2DoStep before fmi2ExitInitializationMode");
  t = cranegen_time(in->crane);
  /* the crane keeps time as a count of internal steps; a tool's time may carry its own rounding */
  if (fabs(currentCommunicationPoint - t) > 1e-9 * (fabs(t) + 1.0) + 1e-6 * communicationStepSize) {
    char text[200];
    snprintf(text, sizeof text, "fmi2DoStep at t = %.17g s, but the FMU is at t = %.17g s (to go back, "
             "fmi2SetFMUstate)", currentCommunicationPoint, t);
    return error(in, "%s", text);
  }
  apply_wind(in);
  if (cranegen_step(in->crane, communicationStepSize) != CRANEGEN_OK) {
    if (!cranegen_ready(in->crane)) in->mode = MODE_ERROR;
    return error(in, "%s", cranegen_message(in->crane));
  }
  return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
  return error((instance*)c, "%s", "fmi2CancelStep: fmi2DoStep never returns fmi2Pending here");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) {
  instance* in = (instance*)c;
  if (!in) return fmi2Error;
  if (s == fmi2DoStepStatus) {
    *value = in->mode == MODE_ERROR ? fmi2Error : fmi2OK;
    return fmi2OK;
  }
  return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
  instance* in = (instance*)c;
  if (!in) return fmi2Error;
  if (s == fmi2LastSuccessfulTime) {
    *value = cranegen_time(in->crane);
    return fmi2OK;
  }
  return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) {
  (void)c;
  (void)s;
  (void)value;
  return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value) {
  instance* in = (instance*)c;
  if (!in) return fmi2Error;
  if (s == fmi2Terminated) {
    *value = in->mode == MODE_TERMINATED;
    return fmi2OK;
  }
  return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) {
  (void)c;
  (void)s;
  (void)value;
  return fmi2Discard;
}
