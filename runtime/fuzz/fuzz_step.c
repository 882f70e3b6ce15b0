/* tipqp_fuzz_step: a self-contained fuzz driver for the runtime's step() (no libFuzzer: clang is
 * not part of the set-up, and a seeded PRNG makes every failure reproducible from its seed).
 *
 *   tipqp_fuzz_step SEED ITERATIONS [Q0.bin [osqp|daqp]]
 *
 * The last argument picks the QP backend (set_backend); without it, the library's default.
 * Q0.bin (optional, TIPQP_NQ float64: a feasible start configuration, e.g. a scenario's q0) seeds
 * a random walk of feasible states: a plausible iteration steps from the walk's state towards a
 * reference about a millimetre from the current end-effector poses, and a solved step moves the
 * walk on (so the QP is solved and warm-started, not only rejected); the walk restarts from Q0
 * every 200 iterations. Each iteration builds a step input in one of four ways: a plausible
 * state (the walk's, with loads, tilted gravity and random CSP size), the same with some entries replaced by extreme
 * values (+-1e300, 1e-310, NaN, +-Inf, -0), the same with one input array overwritten by random
 * bytes, and garbage scalars (lambda, tpc_on, task_gain, margin_threshold, posture and limit weights). After every
 * step it checks the contract of planner.h: a known status, every output finite, and on an input or
 * evaluation fault (no QP formed) the braking contract (each rate moved towards zero by at most
 * brake[j]); a failed QP outputs the safe command instead, which need not brake. Built with
 * -fsanitize=address,undefined this also catches any memory error or undefined behaviour.
 * Exit status 0 = no violation; 1 = a violation (printed with the seed and iteration). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tipqp/planner.h"

static uint64_t rng_state;

static uint64_t next_u64(void) { /* splitmix64: small, well distributed, reproducible */
  uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
static double uniform(double lo, double hi) {
  return lo + (hi - lo) * (double)(next_u64() >> 11) * 0x1.0p-53;
}
static int below(int n) {
  return (int)(next_u64() % (uint64_t)n);
}

static double extreme(void) {
  static const double v[] = {1e300, -1e300, 1e-310, -0.0, 0.0, 1e30, -1e30, 5e-324};
  int k = below(11);
  if (k == 8) return NAN;
  if (k == 9) return INFINITY;
  if (k == 10) return -INFINITY;
  return v[k];
}

static void garbage(double *a, size_t n) { /* random bit patterns: NaNs, subnormals, huge, anything */
  size_t i;
  for (i = 0; i < n; i++) {
    uint64_t b = next_u64();
    memcpy(&a[i], &b, sizeof(double));
  }
}

enum { N_ARRAYS = 10 };
typedef struct arrays {
  double q[TIPQP_NQ], qd_prev[TIPQP_NQ], base[3], g[3], load[TIPQP_NLOAD + 1], csp[3 * TIPQP_NS], ref_p[3 * TIPQP_NEE],
      ref_R[9 * TIPQP_NEE], brake[TIPQP_NQ], posture[TIPQP_NQ];
} arrays;

typedef struct walk {
  double q0[TIPQP_NQ], q[TIPQP_NQ], qd[TIPQP_NQ];
  int have_q0;
} walk;

static void plausible(arrays *a, const walk *w) {
  int i, e;
  for (i = 0; i < TIPQP_NQ; i++) {
    a->q[i] = w->have_q0 ? w->q[i] : uniform(-3.2, 3.2);
    a->qd_prev[i] = w->have_q0 ? w->qd[i] : uniform(-1.0, 1.0);
  }
  for (i = 0; i < TIPQP_NQ; i++) a->brake[i] = uniform(0.0, 0.2), a->posture[i] = a->q[i] + uniform(-0.5, 0.5);
  a->base[0] = uniform(-10, 10), a->base[1] = uniform(-10, 10), a->base[2] = uniform(-4, 4);
  double tilt = uniform(0.0, 0.3), az = uniform(-3.2, 3.2);
  a->g[0] = 9.81 * sin(tilt) * cos(az), a->g[1] = 9.81 * sin(tilt) * sin(az), a->g[2] = -9.81 * cos(tilt);
  for (i = 0; i < TIPQP_NLOAD; i++) a->load[i] = uniform(0.0, 2000.0);
  for (i = 0; i < TIPQP_NS; i++) { /* a regular polygon (counter-clockwise) of random size */
    double r = uniform(0.2, 0.5), phi = 6.283185307179586 * i / TIPQP_NS;
    a->csp[3 * i] = r * cos(phi), a->csp[3 * i + 1] = r * sin(phi), a->csp[3 * i + 2] = -0.06;
  }
  for (e = 0; e < TIPQP_NEE; e++) {
    double c = cos(uniform(-3.2, 3.2)), s = sin(uniform(-3.2, 3.2));
    for (i = 0; i < 3; i++) a->ref_p[3 * e + i] = uniform(-2.0, 2.0);
    double R[9] = {c, s, 0, -s, c, 0, 0, 0, 1}; /* a rotation about z, column-major */
    memcpy(a->ref_R + 9 * e, R, sizeof(R));
  }
}

static double *array_k(arrays *a, int k, size_t *n) {
  double *p[N_ARRAYS] = {a->q, a->qd_prev, a->base, a->g, a->load, a->csp, a->ref_p, a->ref_R, a->brake, a->posture};
  size_t s[N_ARRAYS] = {TIPQP_NQ,      TIPQP_NQ,      3,        3,       TIPQP_NLOAD, 3 * TIPQP_NS,
                        3 * TIPQP_NEE, 9 * TIPQP_NEE, TIPQP_NQ, TIPQP_NQ};
  *n = s[k];
  return p[k];
}

static int all_finite(const double *v, size_t n) {
  size_t i;
  for (i = 0; i < n; i++)
    if (!isfinite(v[i])) return 0;
  return 1;
}

/* planner.h: these statuses carry a command of a solved QP. */
static int solved(tipqp_status st) {
  return st == TIPQP_OK || st == TIPQP_WARN_MARGIN_LOW || st == TIPQP_WARN_TASK_RELAXED || st == TIPQP_WARN_TASK_SCALED;
}

/* planner.h: a fault before any QP was formed outputs the braking command. */
static int brakes(tipqp_status st) {
  return st == TIPQP_ERR_NONFINITE_INPUT || st == TIPQP_ERR_INPUT_RANGE || st == TIPQP_ERR_EVAL;
}

static int brake_usable(const double *b) {
  int i;
  for (i = 0; i < TIPQP_NQ; i++)
    if (!isfinite(b[i]) || b[i] < 0.0) return 0;
  return 1;
}

int main(int argc, char **argv) {
  walk w = {.have_q0 = 0};
  int backend = -1;
  if (argc < 3 || argc > 5) {
    fprintf(stderr, "usage: %s SEED ITERATIONS [Q0.bin [osqp|daqp]]\n", argv[0]);
    return 2;
  }
  if (argc == 5) {
    backend =
        strcmp(argv[4], "osqp") == 0 ? TIPQP_BACKEND_OSQP : (strcmp(argv[4], "daqp") == 0 ? TIPQP_BACKEND_DAQP : -1);
    if (backend < 0) {
      fprintf(stderr, "backend: expected osqp or daqp, found %s\n", argv[4]);
      return 2;
    }
  }
  if (argc >= 4) {
    FILE *f = fopen(argv[3], "rb");
    w.have_q0 = f && fread(w.q0, sizeof(double), TIPQP_NQ, f) == TIPQP_NQ;
    if (f) fclose(f);
    if (!w.have_q0) {
      fprintf(stderr, "cannot read %d float64 from %s\n", TIPQP_NQ, argv[3]);
      return 2;
    }
  }
  uint64_t seed = strtoull(argv[1], NULL, 10);
  long iters = atol(argv[2]), it, counts[TIPQP_STATUS_COUNT] = {0};
  rng_state = seed;
  size_t size = TIPQP_API(memory_size)();
  void *mem = malloc(size);
  tipqp_planner *p = NULL;
  if (!mem || TIPQP_API(init)(mem, size, &p) != TIPQP_OK ||
      (backend >= 0 && TIPQP_API(set_backend)(p, (tipqp_backend)backend) != TIPQP_OK)) {
    fprintf(stderr, "init failed\n");
    free(mem);
    return 2;
  }
  for (it = 0; it < iters; it++) {
    arrays a;
    double qd[TIPQP_NQ], u[TIPQP_NS], zmp[3], F_S[6], V_C[6], ee_p[3 * TIPQP_NEE], ee_R[9 * TIPQP_NEE];
    size_t n, i;
    int mode = below(4), k;
    if (w.have_q0 && it % 200 == 0) {
      memcpy(w.q, w.q0, sizeof(w.q));
      memset(w.qd, 0, sizeof(w.qd));
    }
    plausible(&a, &w);
    tipqp_step_input in = {.q = a.q,
                           .qd_prev = a.qd_prev,
                           .base_pose = a.base,
                           .g_C = a.g,
                           .load = a.load,
                           .csp = a.csp,
                           .ee_ref_p = a.ref_p,
                           .ee_ref_R = a.ref_R,
                           .lambda = uniform(0, 1),
                           .tpc_on = below(2),
                           .task_gain = uniform(0.01, 1.0),
                           .margin_threshold = uniform(0, 1),
                           .brake = below(8) ? a.brake : NULL,
                           .posture = below(4) ? a.posture : NULL};
    /* a NULL posture needs weight 0 (else NULL_ARG, a caller error the fuzz does not aim at) */
    in.posture_weight = in.posture && below(2) ? uniform(0.0, 2000.0) : 0.0;
    in.limit_weight = below(2) ? uniform(0.0, 100.0) : 0.0;
    tipqp_step_output out = {.qd = qd, .u = u, .zmp = zmp, .F_S = F_S, .V_C = V_C, .ee_p = ee_p, .ee_R = ee_R};
    if (w.have_q0) { /* probe the current world EE poses (fk runs before the QP), aim about a millimetre away */
      in.lambda = uniform(0, 0.5), in.tpc_on = 1, in.task_gain = uniform(0.02, 0.3), in.margin_threshold = 0;
      for (i = 0; i < TIPQP_NLOAD; i++) a.load[i] = uniform(0.0, 50.0);
      a.g[0] = 0.0, a.g[1] = 0.0, a.g[2] = -9.81;
      TIPQP_API(step)(p, &in, &out);
      for (i = 0; i < 3 * (size_t)TIPQP_NEE; i++) a.ref_p[i] = ee_p[i] + uniform(-0.001, 0.001);
      memcpy(a.ref_R, ee_R, sizeof(a.ref_R));
    }
    if (mode == 1) /* extreme values in a few entries of a few arrays */
      for (k = below(4); k >= 0; k--) {
        double *arr = array_k(&a, below(N_ARRAYS), &n);
        if (n) arr[below((int)n)] = extreme();
      }
    if (mode == 2) { /* one whole array of garbage bytes */
      double *arr = array_k(&a, below(N_ARRAYS), &n);
      garbage(arr, n);
    }
    if (mode == 3) { /* garbage scalars */
      double g[5];
      garbage(g, 5);
      in.lambda = below(2) ? g[0] : extreme(), in.task_gain = below(2) ? g[1] : extreme();
      in.margin_threshold = below(2) ? g[2] : extreme();
      if (in.posture) in.posture_weight = below(2) ? g[3] : extreme();
      in.limit_weight = below(2) ? g[4] : extreme();
      in.tpc_on = (int)(next_u64() & 0xffffffffu);
    }
    double qd_prev_copy[TIPQP_NQ], brake_copy[TIPQP_NQ];
    memcpy(qd_prev_copy, a.qd_prev, sizeof(qd_prev_copy));
    memcpy(brake_copy, a.brake, sizeof(brake_copy));
    tipqp_status st = TIPQP_API(step)(p, &in, &out);
    const char *bad = NULL;
    if ((int)st < 0 || st >= TIPQP_STATUS_COUNT || st == TIPQP_ERR_NULL_ARG || st == TIPQP_ERR_MEM_TOO_SMALL ||
        st == TIPQP_ERR_PATTERN_MISMATCH || st == TIPQP_ERR_ALREADY_INITIALISED)
      bad = "unexpected status";
    else if (!all_finite(qd, TIPQP_NQ) || !all_finite(u, TIPQP_NS) || !all_finite(zmp, 3) || !all_finite(F_S, 6) ||
             !all_finite(V_C, 6) || !all_finite(ee_p, 3 * TIPQP_NEE) || !all_finite(ee_R, 9 * TIPQP_NEE) ||
             !isfinite(out.margin) || !isfinite(out.prim_res) || !isfinite(out.dual_res) || !isfinite(out.max_viol))
      bad = "non-finite output";
    else if (brakes(st) && in.brake && brake_usable(brake_copy) && all_finite(qd_prev_copy, TIPQP_NQ))
      for (i = 0; i < TIPQP_NQ && !bad; i++)
        if (fabs(qd[i]) > fabs(qd_prev_copy[i]) ||
            fabs(qd[i] - qd_prev_copy[i]) > brake_copy[i] + 4e-16 * fabs(qd_prev_copy[i]) ||
            qd[i] * qd_prev_copy[i] < 0.0)
          bad = "fallback command does not brake within the limits";
    if (bad) {
      fprintf(stderr, "fuzz_step: %s (status %d) at seed %llu iteration %ld mode %d\n", bad, (int)st,
              (unsigned long long)seed, it, mode);
      TIPQP_API(release)(p);
      free(mem);
      return 1;
    }
    counts[st]++;
    if (mode == 0 && w.have_q0 && solved(st)) { /* walk on */
      for (i = 0; i < TIPQP_NQ; i++) w.q[i] += TIPQP_DT * qd[i], w.qd[i] = qd[i];
    }
  }
  printf("fuzz_step: seed %llu, %ld steps, backend %s, no violation; statuses:", (unsigned long long)seed, iters,
         TIPQP_API(backend)(p) == TIPQP_BACKEND_DAQP ? "daqp" : "osqp");
  for (it = 0; it < TIPQP_STATUS_COUNT; it++)
    if (counts[it]) printf(" %ld=%ld", it, counts[it]);
  printf("\n");
  TIPQP_API(release)(p); /* DAQP's guards (under ASan) unpoisoned before the block is freed */
  free(mem);
  return 0;
}
