/* The DAQP backend (src/qp_daqp.c) on QPs read from a file, for callgrind, wall time and the
 * allocation count (tests/test_daqp_backend.py builds it; tipqp.bench.daqp_bench runs it).
 *
 *   tipqp_daqp_driver QPS.bin warm|cold REPS
 *
 * QPS.bin (little-endian): int32 n, m, ms, count; then per QP the doubles H[n*n], f[n],
 * A[(m-ms)*n], lo[m], hi[m], eq[m] (0/1), as qp_daqp.h takes them. Each pass solves the QPs in
 * order (warm: from the previous solve's active set; cold: reset before each); REPS passes.
 * Prints one line per QP of the last pass: "k status iter n_active median_ns", x[n] in a second
 * file QPS.bin.x (doubles), then "allocs N" counted from the backend's assign to the last solve.
 * Linked with -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free so that every heap call
 * of the backend and of DAQP goes through the counters below. */
#define _POSIX_C_SOURCE 199309L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "qp_daqp.h"

static long g_allocs = 0;
void *__real_malloc(size_t n);
void *__real_calloc(size_t k, size_t n);
void *__real_realloc(void *p, size_t n);
void __real_free(void *p);
void *__wrap_malloc(size_t n) {
  g_allocs++;
  return __real_malloc(n);
}
void *__wrap_calloc(size_t k, size_t n) {
  g_allocs++;
  return __real_calloc(k, n);
}
void *__wrap_realloc(void *p, size_t n) {
  g_allocs++;
  return __real_realloc(p, n);
}
void __wrap_free(void *p) {
  if (p != NULL) g_allocs++;
  __real_free(p);
}

static int64_t now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

static int cmp_i64(const void *a, const void *b) {
  int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
  return (x > y) - (x < y);
}

/* Solves QP k: its data copied into the workspace's arrays (as step() will write them). */
static tipqp_daqp_status solve_one(tipqp_daqp *d, const double *qp, int n, int m, int ms, int warm, double *x,
                                   tipqp_daqp_info *info) {
  tipqp_daqp_data a = tipqp_daqp_arrays(d);
  size_t nn = (size_t)n * n, ng = (size_t)(m - ms) * n;
  int i;
  memcpy(a.H, qp, nn * sizeof(double));
  memcpy(a.f, qp + nn, (size_t)n * sizeof(double));
  memcpy(a.A, qp + nn + n, ng * sizeof(double));
  memcpy(a.lo, qp + nn + n + ng, (size_t)m * sizeof(double));
  memcpy(a.hi, qp + nn + n + ng + m, (size_t)m * sizeof(double));
  for (i = 0; i < m; i++) a.eq[i] = qp[nn + n + ng + 2 * (size_t)m + i] != 0.0;
  if (!warm) tipqp_daqp_reset(d);
  return tipqp_daqp_solve(d, warm, x, NULL, info);
}

int main(int argc, char **argv) {
  int32_t hdr[4];
  int n, m, ms, count, warm, reps, r, k;
  long allocs;
  size_t per, size;
  double *qps, *xs;
  int64_t *ns;
  int *st, *it, *na;
  void *mem;
  tipqp_daqp *d;
  FILE *f;
  char xpath[4096];
  if (argc != 4 || (strcmp(argv[2], "warm") != 0 && strcmp(argv[2], "cold") != 0) || atoi(argv[3]) < 1) {
    fprintf(stderr, "usage: %s QPS.bin warm|cold REPS\n", argv[0]);
    return 2;
  }
  warm = strcmp(argv[2], "warm") == 0;
  reps = atoi(argv[3]);
  f = fopen(argv[1], "rb");
  if (f == NULL || fread(hdr, sizeof(int32_t), 4, f) != 4) {
    fprintf(stderr, "%s: cannot read the header\n", argv[1]);
    return 2;
  }
  n = hdr[0], m = hdr[1], ms = hdr[2], count = hdr[3];
  size = tipqp_daqp_size(n, m, ms);
  if (size == 0 || count < 1) {
    fprintf(stderr, "%s: refused dimensions n=%d m=%d ms=%d count=%d\n", argv[1], n, m, ms, count);
    return 2;
  }
  per = (size_t)n * n + n + (size_t)(m - ms) * n + 3 * (size_t)m;
  qps = malloc(per * count * sizeof(double));
  xs = malloc((size_t)n * count * sizeof(double));
  ns = malloc((size_t)reps * count * sizeof(int64_t));
  st = malloc((size_t)count * 3 * sizeof(int));
  mem = malloc(size);
  if (!qps || !xs || !ns || !st || !mem || fread(qps, sizeof(double), per * count, f) != per * count) {
    fprintf(stderr, "%s: cannot read %d QPs\n", argv[1], count);
    return 2;
  }
  fclose(f);
  it = st + count;
  na = it + count;
  g_allocs = 0;
  d = tipqp_daqp_assign(mem, size, n, m, ms, NULL);
  if (d == NULL) {
    fprintf(stderr, "tipqp_daqp_assign refused the block\n");
    return 2;
  }
  for (r = 0; r < reps; r++) {
    tipqp_daqp_reset(d);
    for (k = 0; k < count; k++) {
      tipqp_daqp_info info;
      int64_t t0 = now_ns();
      st[k] = (int)solve_one(d, qps + per * k, n, m, ms, warm, xs + (size_t)n * k, &info);
      ns[(size_t)k * reps + r] = now_ns() - t0;
      it[k] = info.iter;
      na[k] = info.n_active;
    }
  }
  allocs = g_allocs;
  for (k = 0; k < count; k++) {
    qsort(ns + (size_t)k * reps, (size_t)reps, sizeof(int64_t), cmp_i64);
    printf("%d %d %d %d %lld\n", k, st[k], it[k], na[k], (long long)ns[(size_t)k * reps + reps / 2]);
  }
  printf("allocs %ld\n", allocs);
  snprintf(xpath, sizeof(xpath), "%s.x", argv[1]);
  f = fopen(xpath, "wb");
  if (f == NULL || fwrite(xs, sizeof(double), (size_t)n * count, f) != (size_t)n * count) {
    fprintf(stderr, "%s: cannot write the solutions\n", xpath);
    return 2;
  }
  fclose(f);
  free(mem);
  free(st);
  free(ns);
  free(xs);
  free(qps);
  return 0;
}
