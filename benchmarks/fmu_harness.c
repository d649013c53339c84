/* ------------------------------------------------------------------------
 * Real-time harness for a cranegen FMU (`make fmu-harness`, docs/fmu.md).
 *
 *   fmu_harness DIR [SECONDS] [STEP] [free | rt]
 *
 * DIR is an unzipped FMU (modelDescription.xml, binaries/linux64/<id>.so).
 * The harness loads the library with dlopen, instantiates it through its FMI
 * 2.0 functions, runs the model's own work cycle (work_cycle = true) and
 * steps it on the wall clock: communication step STEP (default 1 ms), each
 * fmi2DoStep started at its deadline (clock_nanosleep, CLOCK_MONOTONIC).
 * It prints one JSON line: the real-time factor (simulated time over the
 * time the steps took), the worst and median step latency, and the deadlines
 * missed (a step that ended after the next one was due), and which copy of
 * the step functions ran (cranegen_kernels: x86-64-v3 or x86-64, the
 * library's C step API beside its FMI functions).  With `free` the
 * steps run back to back, no wall clock (the step time beside the engine's
 * own, benchmarks/bench.py --fmu); the real-time factor is then the same
 * simulated time over the steps' time.  With `rt` the paced loop asks for
 * real-time scheduling (SCHED_FIFO, priority 10, memory locked), as a
 * hardware-in-the-loop host runs it: no other job preempts a step, so the
 * worst latency is the step's own; where the system refuses, it runs as
 * usual and says so ("scheduling": "other").
 * ------------------------------------------------------------------------ */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <sched.h>
#include <sys/mman.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void* (*instantiate_fn)(const char*, int, const char*, const char*, const void*, int, int);
typedef int (*component_fn)(void*);
typedef int (*setup_fn)(void*, int, double, double, int, double);
typedef int (*dostep_fn)(void*, double, double, int);
typedef int (*setbool_fn)(void*, const unsigned int*, size_t, const int*);
typedef void (*free_fn)(void*);

static void logger(void* env, const char* name, int status, const char* category, const char* fmt, ...) {
  va_list ap;
  (void)env;
  fprintf(stderr, "[%s %d %s] ", name, status, category);
  va_start(ap, fmt);
  vfprintf(stderr, fmt, ap);
  va_end(ap);
  fputc('\n', stderr);
}

struct callbacks {
  void* logger;
  void* allocate;
  void* free_;
  void* step_finished;
  void* env;
};

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

static void* sym(void* lib, const char* name) {
  void* f = dlsym(lib, name);
  if (!f) {
    fprintf(stderr, "fmu_harness: %s not found in the FMU's library\n", name);
    exit(2);
  }
  return f;
}

int main(int argc, char** argv) {
  char path[4096], guid[128] = "", id[128] = "", *xml, *p;
  double seconds = argc > 2 ? atof(argv[2]) : 5.0, step = argc > 3 ? atof(argv[3]) : 1e-3;
  long n, i, missed = 0;
  double *lat, busy = 0.0, t0;
  struct timespec due;
  FILE* f;
  long size;
  void* lib;
  void* c;
  struct callbacks cb = {(void*)logger, (void*)calloc, (void*)free, NULL, NULL};
  unsigned int vr_cycle = 0;
  const char* kernels = "unknown";
  int on = 1, paced = !(argc > 4 && strcmp(argv[4], "free") == 0), fifo = 0;
  if (argc < 2) {
    fprintf(stderr, "usage: fmu_harness UNZIPPED_FMU_DIR [SECONDS] [STEP] [free]\n");
    return 2;
  }
  snprintf(path, sizeof path, "%s/modelDescription.xml", argv[1]);
  f = fopen(path, "rb");
  if (!f) {
    fprintf(stderr, "fmu_harness: cannot open %s\n", path);
    return 2;
  }
  fseek(f, 0, SEEK_END);
  size = ftell(f);
  fseek(f, 0, SEEK_SET);
  xml = (char*)calloc((size_t)size + 1, 1);
  if (fread(xml, 1, (size_t)size, f) != (size_t)size) return 2;
  fclose(f);
  /* the two attributes the harness needs; the rest of the description is the tool's business */
  if ((p = strstr(xml, "guid=\""))) sscanf(p + 6, "%127[^\"]", guid);
  if ((p = strstr(xml, "modelIdentifier=\""))) sscanf(p + 17, "%127[^\"]", id);
  if ((p = strstr(xml, "name=\"work_cycle\" valueReference=\""))) vr_cycle = (unsigned)atoi(p + 34);
  snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], id);
  lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
  if (!lib) {
    fprintf(stderr, "fmu_harness: %s\n", dlerror());
    return 2;
  }
  {
    /* not an FMI function: present in a library cranegen built, looked up without failing */
    const char* (*which)(void) = (const char* (*)(void))dlsym(lib, "cranegen_kernels");
    if (which) kernels = which();
  }
  c = ((instantiate_fn)sym(lib, "fmi2Instantiate"))("harness", 1, guid, "", &cb, 0, 0);
  if (!c) return 3;
  if (((setup_fn)sym(lib, "fmi2SetupExperiment"))(c, 0, 0.0, 0.0, 0, 0.0)) return 3;
  if (((setbool_fn)sym(lib, "fmi2SetBoolean"))(c, &vr_cycle, 1, &on)) return 3;
  if (((component_fn)sym(lib, "fmi2EnterInitializationMode"))(c)) return 3;
  if (((component_fn)sym(lib, "fmi2ExitInitializationMode"))(c)) return 3;
  n = (long)(seconds / step + 0.5);
  if (argc > 4 && strcmp(argv[4], "rt") == 0) {
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = 10;
    fifo = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
    if (fifo) mlockall(MCL_CURRENT | MCL_FUTURE);
  }
  lat = (double*)calloc((size_t)n, sizeof(double));
  {
    dostep_fn dostep = (dostep_fn)sym(lib, "fmi2DoStep");
    clock_gettime(CLOCK_MONOTONIC, &due);
    t0 = now();
    for (i = 0; i < n; ++i) {
      double a, b;
      if (paced) clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &due, NULL);
      a = now();
      if (dostep(c, (double)i * step, step, 1)) {
        fprintf(stderr, "fmu_harness: fmi2DoStep failed at t = %g s\n", (double)i * step);
        return 3;
      }
      b = now();
      lat[i] = b - a;
      busy += lat[i];
      due.tv_nsec += (long)(step * 1e9 + 0.5);
      while (due.tv_nsec >= 1000000000L) {
        due.tv_nsec -= 1000000000L;
        due.tv_sec += 1;
      }
      if (paced && b > (double)due.tv_sec + 1e-9 * (double)due.tv_nsec) ++missed;
    }
  }
  {
    double wall = now() - t0, worst = 0.0;
    for (i = 0; i < n; ++i)
      if (lat[i] > worst) worst = lat[i];
    qsort(lat, (size_t)n, sizeof(double), cmp);
    printf("{\"fmu\": \"%s\", \"steps\": %ld, \"communication_step_s\": %g, \"simulated_s\": %g, \"wall_s\": %.6f, "
           "\"real_time_factor\": %.3f, \"step_median_us\": %.2f, \"step_p99_us\": %.2f, \"step_worst_us\": %.2f, "
           "\"deadlines_missed\": %ld, \"paced\": %s, \"kernels\": \"%s\", \"scheduling\": \"%s\"}\n",
           id, n, step, (double)n * step, wall, (double)n * step / busy, 1e6 * lat[n / 2],
           1e6 * lat[(long)(0.99 * (double)(n - 1))], 1e6 * worst, missed, paced ? "true" : "false", kernels, fifo ? "fifo" : "other");
  }
  ((free_fn)sym(lib, "fmi2FreeInstance"))(c);
  return 0;
}
