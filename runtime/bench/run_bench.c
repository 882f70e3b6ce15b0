/* tipqp_bench_run: whole scenarios through the library's own run(), per QP backend, so every
 * input `tipqp run` gives step() (brake, continue_on_fault, the relaxation weight, the posture and
 * limit terms, the reference time a scaled task leaves late) is the same here, and the failing
 * steps run the whole fallback sequence exactly as they do there.
 *
 *   tipqp_bench_run INPUT.bin OUTDIR REPS
 *
 * INPUT.bin (written by tipqp.bench.run_bench) is a flat array of doubles: the scenario count,
 * then per scenario a header [nq, ns, nee, nload, n_steps, tpc_on, task_gain, margin_threshold,
 * continue_on_fault, task_relax_weight, posture_weight, limit_weight, has_qd0, has_brake,
 * has_posture] followed by q0, qd0 (if has_qd0), base0, g_C, csp, lambda, load, ee_ref_p, ee_ref_R,
 * brake (if has_brake), posture (if has_posture): the fields of tipqp_scenario (tools.h).
 * For each repetition, each backend and each scenario in turn (interleaved, so machine drift
 * spreads over all of them): init, select the backend, run(). Writes OUTDIR/log_<b>_<s>.bin
 * (run()'s log rows, REPS blocks of n_steps rows; step_us is CLOCK_MONOTONIC around step()) and
 * OUTDIR/run_meta.json (heap calls made inside run() per block, which include every step's). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "alloc_count.h"
#include "bench_io.h"
#include "internal.h"

#define HDR 15
#define MAX_SCN 16

/* Every backend the library has, in the order of tipqp_backend (planner.h, ABI 3 on). */
#if TIPQP_ABI_VERSION >= 3
#define TIPQP_BENCH_BACKENDS TIPQP_BACKEND_COUNT
static const char *const backend_names[] = {"osqp", "daqp"};
#define TIPQP_BENCH_SELECT(p, b) TIPQP_API(set_backend)((p), (tipqp_backend)(b))
#else
#define TIPQP_BENCH_BACKENDS 1
static const char *const backend_names[] = {"osqp"};
#define TIPQP_BENCH_SELECT(p, b) ((void)(p), (void)(b), TIPQP_OK)
#endif
#define TIPQP_BENCH_NAME(b) backend_names[b]

#define PROG "tipqp_bench_run"
#define xalloc(n) bench_xalloc(PROG, (n))

/* Takes n doubles at *c when the flag is set, else NULL; 0 when the blob is too short. */
static int take(const double *d, size_t nd, size_t *c, size_t n, int flag, const double **out) {
  *out = NULL;
  if (!flag) return 1;
  if (*c + n > nd) return 0;
  *out = d + *c, *c += n;
  return 1;
}

static int parse(const double *d, size_t nd, tipqp_scenario *s, size_t *nscn) {
  size_t c = 1, i;
  if (nd < 1) return 0;
  *nscn = (size_t)d[0];
  if (*nscn < 1 || *nscn > MAX_SCN) return 0;
  for (i = 0; i < *nscn; i++) {
    const double *h = d + c, *v;
    size_t n;
    if (c + HDR > nd) return 0;
    if ((int)h[0] != TIPQP_NQ || (int)h[1] != TIPQP_NS || (int)h[2] != TIPQP_NEE || (int)h[3] != TIPQP_NLOAD) return 0;
    memset(&s[i], 0, sizeof(s[i]));
    n = s[i].n_steps = (size_t)h[4];
    s[i].tpc_on = (int)h[5], s[i].task_gain = h[6], s[i].margin_threshold = h[7];
    s[i].continue_on_fault = (int)h[8], s[i].task_relax_weight = h[9], s[i].posture_weight = h[10];
    s[i].limit_weight = h[11];
    s[i].no_timing = 0;
    c += HDR;
    if (!take(d, nd, &c, TIPQP_NQ, 1, &s[i].q0) || !take(d, nd, &c, TIPQP_NQ, h[12] != 0.0, &s[i].qd0)) return 0;
    if (!take(d, nd, &c, 6, 1, &v)) return 0;
    memcpy(s[i].base0, v, 3 * sizeof(double));
    memcpy(s[i].g_C, v + 3, 3 * sizeof(double));
    if (!take(d, nd, &c, 3 * TIPQP_NS, 1, &s[i].csp) || !take(d, nd, &c, n, 1, &s[i].lambda) ||
        !take(d, nd, &c, n * TIPQP_NLOAD, TIPQP_NLOAD > 0, &s[i].load) ||
        !take(d, nd, &c, (n + 1) * 3 * TIPQP_NEE, 1, &s[i].ee_ref_p) ||
        !take(d, nd, &c, (n + 1) * 9 * TIPQP_NEE, 1, &s[i].ee_ref_R) ||
        !take(d, nd, &c, TIPQP_NQ, h[13] != 0.0, &s[i].brake) ||
        !take(d, nd, &c, TIPQP_NQ, h[14] != 0.0, &s[i].posture))
      return 0;
  }
  return c == nd;
}

/* OUTDIR/log_<b>_<s>.bin */
static int write_log(const char *dir, size_t b, size_t s, const double *v, size_t n) {
  char stem[32];
  snprintf(stem, sizeof(stem), "log_%zu", b);
  return bench_write_doubles(dir, stem, s, v, n);
}

int main(int argc, char **argv) {
  tipqp_scenario scn[MAX_SCN];
  double *log[TIPQP_BENCH_BACKENDS][MAX_SCN], *data;
  unsigned long long heap[TIPQP_BENCH_BACKENDS][MAX_SCN] = {{0}}, self_test;
  size_t rows[TIPQP_BENCH_BACKENDS][MAX_SCN] = {{0}};
  int result[TIPQP_BENCH_BACKENDS][MAX_SCN] = {{0}};
  size_t nscn = 0, nd, s, b;
  const size_t cols = TIPQP_API(log_cols)();
  long reps, rep;
  FILE *f;
  char path[4096];
  void *mem;
  tipqp_planner *p = NULL;
  if (argc != 4 || (reps = strtol(argv[3], NULL, 10)) < 1) {
    fprintf(stderr, "usage: tipqp_bench_run INPUT.bin OUTDIR REPS\n");
    return 2;
  }
  data = bench_read_doubles(PROG, argv[1], &nd);
  if (!parse(data, nd, scn, &nscn)) {
    fprintf(stderr, PROG ": %s does not match this robot's sizes or layout\n", argv[1]);
    return 2;
  }
  for (b = 0; b < TIPQP_BENCH_BACKENDS; b++)
    for (s = 0; s < nscn; s++) log[b][s] = xalloc((size_t)reps * scn[s].n_steps * cols * sizeof(double));
  mem = xalloc(TIPQP_API(memory_size)());
  /* the counter must see an allocation made while it is on, or a zero below would prove nothing */
  {
    void *volatile probe; /* volatile: the compiler may not elide the malloc/free pair */
    bench_alloc_count_on();
    probe = malloc(16);
    free(probe);
    bench_alloc_count_off();
  }
  self_test = bench_alloc_count() + bench_free_count();
  for (rep = 0; rep < reps; rep++) {
    for (b = 0; b < TIPQP_BENCH_BACKENDS; b++) {
      for (s = 0; s < nscn; s++) {
        size_t n = scn[s].n_steps, written = 0;
        double *blk = log[b][s] + (size_t)rep * n * cols;
        unsigned long long h0;
        tipqp_status st = TIPQP_API(init)(mem, TIPQP_API(memory_size)(), &p);
        if (st == TIPQP_OK) st = TIPQP_BENCH_SELECT(p, b);
        if (st != TIPQP_OK) {
          fprintf(stderr, "tipqp_bench_run: init/backend %zu failed: %s\n", b, TIPQP_API(status_str)(st));
          return 1;
        }
        h0 = bench_alloc_count() + bench_free_count();
        bench_alloc_count_on();
        result[b][s] = (int)TIPQP_API(run)(p, &scn[s], blk, n, &written);
        bench_alloc_count_off();
        heap[b][s] += bench_alloc_count() + bench_free_count() - h0;
        /* a run that stopped early (continue_on_fault off) leaves its rows unwritten: the reader
         * keeps the first rows[b][s] of every block (the same in every repetition: the run is
         * deterministic) */
        rows[b][s] = written;
        TIPQP_API(release)(p);
      }
    }
  }
  for (b = 0; b < TIPQP_BENCH_BACKENDS; b++)
    for (s = 0; s < nscn; s++)
      if (!write_log(argv[2], b, s, log[b][s], (size_t)reps * scn[s].n_steps * cols)) {
        fprintf(stderr, "tipqp_bench_run: cannot write into %s\n", argv[2]);
        return 2;
      }
  snprintf(path, sizeof(path), "%s/run_meta.json", argv[2]);
  f = fopen(path, "w");
  if (!f) return 2;
  fprintf(f, "{\n  \"robot\": \"%s\",\n  \"manifest_hash\": \"%s\",\n", TIPQP_ROBOT_NAME, TIPQP_MANIFEST_HASH);
  fprintf(f, "  \"alloc_self_test\": %llu,\n  \"reps\": %ld,\n  \"log_cols\": %zu,\n", self_test, reps, cols);
  fprintf(f, "  \"backends\": [");
  for (b = 0; b < TIPQP_BENCH_BACKENDS; b++) fprintf(f, "%s\"%s\"", b ? ", " : "", TIPQP_BENCH_NAME(b));
  fprintf(f, "],\n  \"runs\": [\n");
  for (b = 0; b < TIPQP_BENCH_BACKENDS; b++)
    for (s = 0; s < nscn; s++)
      fprintf(f, "    {\"backend\": %zu, \"scenario\": %zu, \"rows\": %zu, \"status\": %d, \"heap_calls\": %llu}%s\n",
              b, s, rows[b][s], result[b][s], heap[b][s], b + 1 == TIPQP_BENCH_BACKENDS && s + 1 == nscn ? "" : ",");
  fprintf(f, "  ],\n  \"memory_size\": %zu\n}\n", TIPQP_API(memory_size)());
  fclose(f);
  for (b = 0; b < TIPQP_BENCH_BACKENDS; b++)
    for (s = 0; s < nscn; s++) free(log[b][s]);
  free(mem);
  free(data);
  return 0;
}
