/* tipqp_scenario_driver: runs a scenario dumped by Python (tipqp.runtime.scenario_dump) through
 * the runtime's run(), without Python, so that AddressSanitizer/UBSan builds and valgrind see
 * only C code (an ASan library cannot be loaded into a normal Python process).
 *
 *   tipqp_scenario_driver [--backend osqp|daqp] ARGS...   any mode below on that QP backend
 *   tipqp_scenario_driver SCENARIO.bin LOG.bin            one run, log as raw float64 rows; the build
 *                                                         tipqp_scenario_driver_counted also prints
 *                                                         "heap calls in run(): N" (heap_count.c)
 *   tipqp_scenario_driver SCENARIO.bin --soak N STATS.txt N steps in a row (chunks of the
 *                                                         scenario, each starting where the last
 *                                                         ended), memory and drift figures; with
 *                                                         continue_on_fault, faulty steps are counted
 *                                                         and the soak goes on
 *   tipqp_scenario_driver SCENARIO.bin --soak N STATS.txt TRACE.bin   the same, and per step the
 *                                                         wheel rates (NWHEEL) and the base pose at
 *                                                         t_k (3) as raw float64 rows, so that the
 *                                                         base integration can be checked offline
 *   tipqp_scenario_driver --se2 N STATS.txt               N steps of the runtime's SE(2) base
 *                                                         integrator under a constant twist vs the
 *                                                         closed form (long double): the drift
 * Exit status: 0 when every step gave OK or a warning (MARGIN_LOW, TASK_RELAXED), 10 + status of
 * the first fault otherwise (also when continue_on_fault let a soak go on), 2 for a bad file.
 * The harness allocates at start-up only; the runtime never allocates. */
#define _POSIX_C_SOURCE 200809L
#include <malloc.h> /* mallinfo2 (glibc): heap bytes in use, to show that nothing is allocated */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h" /* priv_se2_step: the integrator run() uses (geometry.c is linked in) */
#include "tipqp/tools.h"
#ifdef TIPQP_COUNT_HEAP
#include "heap_count.h"
#endif

#define MAGIC 0x3143535051504954LL /* "TIPQPSC1" little-endian */

typedef struct dump {
  int64_t n, tpc_on, continue_on_fault;
  double task_gain, margin_threshold, task_relax_weight, posture_weight, limit_weight;
  double *q0, *qd0, *base0, *g_C, *csp, *lambda, *load, *ref_p, *ref_R, *brake, *posture;
  double *block; /* every array above lives in this one allocation */
} dump;

static int read_dump(const char *path, dump *d) {
  int64_t h[9];
  FILE *f = fopen(path, "rb");
  if (!f) return 0;
  int ok = fread(h, sizeof(int64_t), 9, f) == 9 && h[0] == MAGIC && h[1] == 4 && h[2] > 0 && h[3] == TIPQP_NQ &&
           h[4] == TIPQP_NS && h[5] == TIPQP_NEE && h[6] == TIPQP_NLOAD;
  if (!ok) {
    fclose(f);
    return 0;
  }
  d->n = h[2], d->tpc_on = h[7], d->continue_on_fault = h[8];
  size_t n = (size_t)d->n;
  size_t sizes[] = {5,
                    TIPQP_NQ,
                    TIPQP_NQ,
                    3,
                    3,
                    3 * TIPQP_NS,
                    n,
                    n * TIPQP_NLOAD,
                    (n + 1) * 3 * TIPQP_NEE,
                    (n + 1) * 9 * TIPQP_NEE,
                    TIPQP_NQ,
                    TIPQP_NQ};
  size_t total = 0, i, off = 0;
  for (i = 0; i < sizeof(sizes) / sizeof(sizes[0]); i++) total += sizes[i];
  d->block = malloc(total * sizeof(double));
  ok = d->block && fread(d->block, sizeof(double), total, f) == total && fgetc(f) == EOF;
  fclose(f);
  if (!ok) return 0;
  double **ptr[] = {NULL,       &d->q0,   &d->qd0,   &d->base0, &d->g_C,   &d->csp,
                    &d->lambda, &d->load, &d->ref_p, &d->ref_R, &d->brake, &d->posture};
  for (i = 0; i < sizeof(sizes) / sizeof(sizes[0]); i++) {
    if (ptr[i]) *ptr[i] = d->block + off;
    off += sizes[i];
  }
  d->task_gain = d->block[0], d->margin_threshold = d->block[1], d->task_relax_weight = d->block[2];
  d->posture_weight = d->block[3], d->limit_weight = d->block[4];
  return 1;
}

static tipqp_scenario scenario_of(const dump *d, const double *q0, const double *qd0, const double *base0) {
  tipqp_scenario sc = {
      .n_steps = (size_t)d->n,
      .q0 = q0,
      .qd0 = qd0,
      .csp = d->csp,
      .lambda = d->lambda,
      .load = d->load,
      .ee_ref_p = d->ref_p,
      .ee_ref_R = d->ref_R,
      .tpc_on = (int)d->tpc_on,
      .task_gain = d->task_gain,
      .margin_threshold = d->margin_threshold,
      .brake = d->brake,
      .continue_on_fault = (int)d->continue_on_fault,
      .no_timing = 1,
      .task_relax_weight = d->task_relax_weight,
      .posture = d->posture,
      .posture_weight = d->posture_weight, /* the scenario's, also for later soak chunks */
      .limit_weight = d->limit_weight,
  };
  memcpy(sc.base0, base0, sizeof(sc.base0));
  memcpy(sc.g_C, d->g_C, sizeof(sc.g_C));
  return sc;
}

/* Resident set size in kB (Linux /proc), -1 if unknown. */
static long rss_kb(void) {
  long pages = -1, rss = -1;
  FILE *f = fopen("/proc/self/statm", "r");
  if (!f) return -1;
  if (fscanf(f, "%ld %ld", &pages, &rss) != 2) rss = -1;
  fclose(f);
  return rss < 0 ? -1 : rss * 4;
}

static int exit_code(tipqp_status st) {
  return (st == TIPQP_OK || st == TIPQP_WARN_MARGIN_LOW || st == TIPQP_WARN_TASK_RELAXED) ? 0 : 10 + (int)st;
}

/* Column offsets of run()'s log (planner.h). */
enum { C_STATUS = 5 + TIPQP_NS + 2 * TIPQP_NEE, C_QD = C_STATUS + 3, C_Q = C_QD + TIPQP_NQ, C_BASE = C_Q + TIPQP_NQ };

/* N steps as consecutive chunks of the scenario (n+1 steps each; chunk c+1 restarts from row n of
 * chunk c, whose q and base are logged, with qd_prev = row n-1's command). */
static int soak(const dump *d, tipqp_planner *p, long long total, const char *stats_path, const char *trace_path) {
  enum { TW = TIPQP_NWHEEL + 3 }; /* trace row: wheel rates over [t_k, t_k+1], base pose at t_k */
  const size_t cols = TIPQP_API(log_cols)(), n = (size_t)d->n - 1;
  double q0[TIPQP_NQ], qd0[TIPQP_NQ], b0[3], max_base = 0.0, max_pos_err = 0.0;
  double *log = malloc((n + 1) * cols * sizeof(double));
  double *trace = trace_path ? malloc(n * TW * sizeof(double)) : NULL;
  FILE *tf = trace_path ? fopen(trace_path, "wb") : NULL;
  long long done = 0, chunks = 0, margin_low = 0, faults = 0, hist[TIPQP_STATUS_COUNT + 1] = {0};
  long rss_first = -1, rss_last = -1, rss_max = -1;
  long long rss_grew_at = 0; /* the last chunk after which RSS exceeded every earlier reading */
  size_t heap_first = 0, heap_last = 0;
  size_t rows = 0, k;
  int i, code = 0, first_fault = 0; /* exit code of the first faulty chunk (continue_on_fault) */
  if (!log || n < 2 || (trace_path && (!trace || !tf))) {
    free(log);
    free(trace);
    if (tf) fclose(tf);
    return 2;
  }
  memcpy(q0, d->q0, sizeof(q0));
  memcpy(qd0, d->qd0, sizeof(qd0));
  memcpy(b0, d->base0, sizeof(b0));
  while (done < total) {
    tipqp_scenario sc = scenario_of(d, q0, qd0, b0);
    sc.n_steps = n + 1;
    tipqp_status st = TIPQP_API(run)(p, &sc, log, n + 1, &rows);
    if ((code = exit_code(st)) != 0 && !(d->continue_on_fault && rows == n + 1)) break;
    if (code != 0 && first_fault == 0) first_fault = code;
    for (k = 0; k < n; k++) {
      const double *r = log + k * cols;
      const int s = r[C_STATUS] >= 0.0 && r[C_STATUS] < TIPQP_STATUS_COUNT ? (int)r[C_STATUS] : TIPQP_STATUS_COUNT;
      hist[s]++; /* last bin: a status the runtime does not define (never expected) */
      margin_low += s == TIPQP_WARN_MARGIN_LOW;
      faults +=
          s != TIPQP_OK && s != TIPQP_WARN_MARGIN_LOW && s != TIPQP_WARN_TASK_RELAXED; /* warnings: valid commands */
      for (i = 0; i < 2; i++)
        if (fabs(r[C_BASE + i] - d->base0[i]) > max_base) max_base = fabs(r[C_BASE + i] - d->base0[i]);
      for (i = 0; i < TIPQP_NEE; i++)
        if (r[5 + TIPQP_NS + i] > max_pos_err) max_pos_err = r[5 + TIPQP_NS + i];
      if (trace) {
        memcpy(trace + k * TW, r + C_QD, TIPQP_NWHEEL * sizeof(double));
        memcpy(trace + k * TW + TIPQP_NWHEEL, r + C_BASE, 3 * sizeof(double));
      }
    }
    if (tf && fwrite(trace, sizeof(double), n * TW, tf) != n * TW) {
      code = 2;
      break;
    }
    memcpy(q0, log + n * cols + C_Q, sizeof(q0));
    memcpy(qd0, log + (n - 1) * cols + C_QD, sizeof(qd0));
    memcpy(b0, log + n * cols + C_BASE, sizeof(b0));
    done += (long long)n, chunks++;
    code = 0;
    rss_last = rss_kb();
    heap_last = mallinfo2().uordblks;
    if (chunks == 1) rss_first = rss_last, heap_first = heap_last;
    if (rss_last > rss_max) rss_max = rss_last, rss_grew_at = chunks;
  }
  if (code == 0) code = first_fault; /* faults were counted and the soak went on: still not a pass */
  FILE *f = fopen(stats_path, "w");
  if (f) {
    fprintf(f,
            "steps %lld\nchunks %lld\nmargin_low_steps %lld\nfault_steps %lld\nrss_kb_after_first_chunk "
            "%ld\nrss_kb_at_end %ld\n",
            done, chunks, margin_low, faults, rss_first, rss_last);
    fprintf(f, "rss_kb_max_after_a_chunk %ld\nrss_last_growth_after_chunk %lld\n", rss_max, rss_grew_at);
    fprintf(f, "heap_bytes_in_use_after_first_chunk %zu\nheap_bytes_in_use_at_end %zu\n", heap_first, heap_last);
    fprintf(f, "status_histogram");
    for (i = 0; i <= TIPQP_STATUS_COUNT; i++)
      if (hist[i]) fprintf(f, " %d:%lld", i, hist[i]);
    fprintf(f, "\n");
    fprintf(f, "max_base_xy_offset_m %.6e\nfinal_base %.17g %.17g %.17g\nmax_ee_pos_err_m %.6e\nexit %d\n", max_base,
            b0[0], b0[1], b0[2], max_pos_err, code);
    fclose(f);
  }
  if (tf && fclose(tf) != 0) code = 2;
  free(trace);
  free(log);
  return code;
}

/* Constant body twist for N steps with the runtime's integrator, against the exact pose. */
static int se2_drift(long long steps, const char *stats_path) {
  const double vx = 0.3, vy = -0.1, wz = 0.2; /* m/s, m/s, rad/s: a base driving a circle */
  double pose[3] = {0.0, 0.0, 0.0}, next[3];
  long long k;
  for (k = 0; k < steps; k++) {
    TIPQP_API(priv_se2_step)(pose, vx, vy, wz, TIPQP_DT, next);
    memcpy(pose, next, sizeof(pose));
  }
  long double T = (long double)steps * TIPQP_DT, th = wz * T;
  long double sx = sinl(th) / wz, cx = (1.0L - cosl(th)) / wz;
  long double x = sx * vx - cx * vy, y = cx * vx + sx * vy;
  double err_xy = (double)sqrtl((pose[0] - x) * (pose[0] - x) + (pose[1] - y) * (pose[1] - y));
  double err_yaw = (double)fabsl(pose[2] - th);
  FILE *f = fopen(stats_path, "w");
  if (!f) return 2;
  fprintf(f, "steps %lld\nexact_x %.17Lg\nexact_y %.17Lg\nexact_yaw %.17Lg\n", steps, x, y, th);
  fprintf(f, "integrated %.17g %.17g %.17g\nposition_error_m %.3e\nyaw_error_rad %.3e\n", pose[0], pose[1], pose[2],
          err_xy, err_yaw);
  fclose(f);
  return 0;
}

int main(int argc, char **argv) {
  dump d = {0};
  int backend = -1;
  if (argc >= 3 && strcmp(argv[1], "--backend") == 0) {
    backend =
        strcmp(argv[2], "osqp") == 0 ? TIPQP_BACKEND_OSQP : (strcmp(argv[2], "daqp") == 0 ? TIPQP_BACKEND_DAQP : -1);
    if (backend < 0) {
      fprintf(stderr, "--backend: expected osqp or daqp, found %s\n", argv[2]);
      return 2;
    }
    argc -= 2, argv += 2;
  }
  if (argc == 4 && strcmp(argv[1], "--se2") == 0) return se2_drift(atoll(argv[2]), argv[3]);
  if (argc < 3 || !read_dump(argv[1], &d)) {
    fprintf(stderr, "usage: %s SCENARIO.bin LOG.bin | SCENARIO.bin --soak N STATS.txt (bad or mismatched file)\n",
            argv[0]);
    free(d.block);
    return 2;
  }
  size_t size = TIPQP_API(memory_size)();
  void *mem = malloc(size);
  tipqp_planner *p = NULL;
  int code = 2;
  if (mem && TIPQP_API(init)(mem, size, &p) == TIPQP_OK &&
      (backend < 0 || TIPQP_API(set_backend)(p, (tipqp_backend)backend) == TIPQP_OK)) {
    if (strcmp(argv[2], "--soak") == 0 && (argc == 5 || argc == 6)) {
      code = soak(&d, p, atoll(argv[3]), argv[4], argc == 6 ? argv[5] : NULL);
    } else if (argc == 3) {
      const size_t cols = TIPQP_API(log_cols)();
      double *log = malloc((size_t)d.n * cols * sizeof(double));
      size_t rows = 0;
      tipqp_scenario sc = scenario_of(&d, d.q0, d.qd0, d.base0);
#ifdef TIPQP_COUNT_HEAP
      void *volatile probe; /* volatile: the compiler may not drop the pair */
      heap_count_on();      /* the counter's self-test: a malloc and a free it must see */
      probe = malloc(16);
      free(probe);
      heap_count_off();
      printf("heap calls of the self-test: %llu\n", heap_count());
      heap_count_on();
#endif
      tipqp_status st = log ? TIPQP_API(run)(p, &sc, log, (size_t)d.n, &rows) : TIPQP_ERR_MEM_TOO_SMALL;
#ifdef TIPQP_COUNT_HEAP
      heap_count_off();
      printf("heap calls in run(): %llu\n", heap_count());
#endif
      FILE *f = log ? fopen(argv[2], "wb") : NULL;
      code = f && fwrite(log, sizeof(double), rows * cols, f) == rows * cols ? exit_code(st) : 2;
      if (f) fclose(f);
      free(log);
    }
  }
  if (p) TIPQP_API(release)(p); /* DAQP's guards (under ASan) unpoisoned before the block is freed */
  free(mem);
  free(d.block);
  return code;
}
