/* tipqp_bench: times the compiled control step and its parts on recorded scenarios.
 *
 *   tipqp_bench INPUT.bin OUTDIR REPS
 *
 * INPUT.bin (written by tipqp.bench.c_bench) is a flat array of doubles: the scenario count,
 * then per scenario a header [nq, ns, nee, nload, n_steps, tpc_on, task_gain] followed by
 * q0, base0, g_C, csp, lambda, load, ee_ref_p, ee_ref_R (the layout of tipqp_scenario).
 * For each repetition and each scenario in turn (interleaved, so machine drift spreads over
 * all of them): init, the whole scenario step by step (step() + integration timed together,
 * heap allocations counted per step), then the parts on the states just visited: fk, qp and
 * monitor alone, and the OSQP update and solve alone on the same QP data, warm-started in the
 * same order. Writes OUTDIR/steps_<s>.bin (doubles, REC_COLS per step and repetition),
 * OUTDIR/qps_<s>.bin (first repetition: Px, qlin, Ax, l, u, x per step) and OUTDIR/meta.json. */
#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c99 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "alloc_count.h"
#include "bench_io.h"
#include "internal.h"

/* columns of one record in steps_<s>.bin */
enum {
  C_REP,
  C_K,
  C_STATUS,
  C_ITER,
  C_ALLOCS,
  C_STEP_NS,
  C_FK_NS,
  C_QP_NS,
  C_MON_NS,
  C_UPD_NS,
  C_SOLVE_NS,
  C_MAXVIOL,
  REC_COLS
};

#define HDR 7
#define MAX_SCN 8

typedef struct bench_scn {
  size_t n;
  int tpc_on;
  double task_gain;
  const double *q0, *base0, *g_C, *csp, *lambda, *load, *ref_p, *ref_R;
} bench_scn;

/* states visited by the step loop, replayed by the parts loop */
typedef struct states {
  double *q, *qd_prev, *qd, *task_vel;
} states;

static long long now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int eval(tipqp_fn_ws *ws, const double *const *in, double *const *out) {
  casadi_int i;
  for (i = 0; i < ws->fn->n_in; i++) ws->arg[i] = in[i];
  for (i = 0; i < ws->fn->n_out; i++) ws->res[i] = out[i];
  return ws->fn->eval(ws->arg, ws->res, ws->iw, ws->w, 0);
}

#define PROG "tipqp_bench"
#define xalloc(n) bench_xalloc(PROG, (n))

static int parse(const double *d, size_t nd, bench_scn *s, size_t *nscn) {
  size_t c = 1, i;
  if (nd < 1) return 0;
  *nscn = (size_t)d[0];
  if (*nscn < 1 || *nscn > MAX_SCN) return 0;
  for (i = 0; i < *nscn; i++) {
    size_t n;
    if (c + HDR > nd) return 0;
    if ((int)d[c] != TIPQP_NQ || (int)d[c + 1] != TIPQP_NS || (int)d[c + 2] != TIPQP_NEE ||
        (int)d[c + 3] != TIPQP_NLOAD)
      return 0;
    n = (size_t)d[c + 4];
    s[i].n = n, s[i].tpc_on = (int)d[c + 5], s[i].task_gain = d[c + 6];
    c += HDR;
    if (c + TIPQP_NQ + 6 + 3 * TIPQP_NS + n * (1 + TIPQP_NLOAD) + (n + 1) * 12 * TIPQP_NEE > nd) return 0;
    s[i].q0 = d + c, c += TIPQP_NQ;
    s[i].base0 = d + c, c += 3;
    s[i].g_C = d + c, c += 3;
    s[i].csp = d + c, c += 3 * TIPQP_NS;
    s[i].lambda = d + c, c += n;
    s[i].load = d + c, c += n * TIPQP_NLOAD;
    s[i].ref_p = d + c, c += (n + 1) * 3 * TIPQP_NEE;
    s[i].ref_R = d + c, c += (n + 1) * 9 * TIPQP_NEE;
  }
  return c == nd;
}

/* The scenario loop of run.c, timed per step (step + integration) with allocations counted. */
static void step_loop(tipqp_planner *p, const bench_scn *s, states *st, double *rec, int rep) {
  double q[TIPQP_NQ], qd_prev[TIPQP_NQ], base[3], next[3];
  double qd[TIPQP_NQ], u[TIPQP_NS], zmp[3], F_S[6], V_C[6], ee_p[3 * TIPQP_NEE], ee_R[9 * TIPQP_NEE];
  tipqp_step_output out = {.qd = qd, .u = u, .zmp = zmp, .F_S = F_S, .V_C = V_C, .ee_p = ee_p, .ee_R = ee_R};
  size_t k;
  int i;
  memcpy(q, s->q0, sizeof(q));
  memset(qd_prev, 0, sizeof(qd_prev));
  memcpy(base, s->base0, sizeof(base));
  for (k = 0; k < s->n; k++) {
    tipqp_step_input in = {
        .q = q,
        .qd_prev = qd_prev,
        .base_pose = base,
        .g_C = s->g_C,
        .load = TIPQP_NLOAD > 0 ? s->load + k * TIPQP_NLOAD : NULL,
        .csp = s->csp,
        .ee_ref_p = s->ref_p + (k + 1) * 3 * TIPQP_NEE,
        .ee_ref_R = s->ref_R + (k + 1) * 9 * TIPQP_NEE,
        .lambda = s->lambda[k],
        .tpc_on = s->tpc_on,
        .task_gain = s->task_gain,
    };
    double *r = rec + k * REC_COLS;
    unsigned long long a0;
    long long t0, t1;
    tipqp_status status;
    memcpy(st->q + k * TIPQP_NQ, q, sizeof(q));
    memcpy(st->qd_prev + k * TIPQP_NQ, qd_prev, sizeof(qd_prev));
    a0 = bench_alloc_count();
    bench_alloc_count_on();
    t0 = now_ns();
    status = TIPQP_API(step)(p, &in, &out);
    for (i = 0; i < TIPQP_NQ; i++) q[i] += TIPQP_DT * qd[i];
    TIPQP_API(priv_se2_step)(base, V_C[0], V_C[1], V_C[5], TIPQP_DT, next);
    memcpy(base, next, sizeof(base));
    memcpy(qd_prev, qd, sizeof(qd_prev));
    t1 = now_ns();
    bench_alloc_count_off();
    memcpy(st->qd + k * TIPQP_NQ, qd, sizeof(qd));
    memcpy(st->task_vel + k * TIPQP_NTASK, p->task_vel, TIPQP_NTASK * sizeof(double));
    r[C_REP] = rep, r[C_K] = (double)k, r[C_STATUS] = status, r[C_ITER] = out.qp_iter;
    r[C_ALLOCS] = (double)(bench_alloc_count() - a0);
    r[C_STEP_NS] = (double)(t1 - t0);
    r[C_MAXVIOL] = out.max_viol;
  }
}

/* fk, qp (+ the clipping step.c does), monitor alone; then OSQP update and solve alone. */
static void parts_loop(tipqp_planner *p, const bench_scn *s, const states *st, double *rec, double *dump) {
  double ee_p[3 * TIPQP_NEE], ee_R[9 * TIPQP_NEE], u[TIPQP_NS], zmp[3], F_S[6], V_C[6], x[TIPQP_QP_N];
  double tpc = s->tpc_on ? 1.0 : 0.0, inf = TIPQP_API(priv_osqp_infty)();
  static const double zero = 0.0;
  const size_t per = TIPQP_P_NNZ + TIPQP_QP_N + TIPQP_A_NNZ + 2 * TIPQP_QP_M + TIPQP_QP_N;
  size_t k;
  int i;
  TIPQP_API(priv_osqp_reset)(); /* the same warm-start sequence as the step loop */
  for (k = 0; k < s->n; k++) {
    const double *q = st->q + k * TIPQP_NQ, *qdp = st->qd_prev + k * TIPQP_NQ, *qd = st->qd + k * TIPQP_NQ;
    const double *load = TIPQP_NLOAD > 0 ? s->load + k * TIPQP_NLOAD : NULL;
    const double *fk_in[TIPQP_FK_N_IN] = {[TIPQP_FK_IN_Q] = q};
    double *fk_out[TIPQP_FK_N_OUT] = {[TIPQP_FK_OUT_EE_P] = ee_p, [TIPQP_FK_OUT_EE_R] = ee_R};
    /* the benchmarked experiments have neither posture term nor limit weighting: weights 0 */
    const double *qp_in[TIPQP_QP_N_IN] = {
        [TIPQP_QP_IN_Q] = q,
        [TIPQP_QP_IN_QD_PREV] = qdp,
        [TIPQP_QP_IN_G_C] = s->g_C,
        [TIPQP_QP_IN_LOAD] = load,
        [TIPQP_QP_IN_TASK_VEL] = st->task_vel + k * TIPQP_NTASK,
        [TIPQP_QP_IN_LAMBDA] = s->lambda + k,
        [TIPQP_QP_IN_TPC_ON] = &tpc,
        [TIPQP_QP_IN_CSP] = s->csp,
        [TIPQP_QP_IN_POSTURE] = q,
        [TIPQP_QP_IN_POSTURE_WEIGHT] = &zero,
        [TIPQP_QP_IN_LIMIT_WEIGHT] = &zero,
    };
    double *qp_out[TIPQP_QP_N_OUT] = {[TIPQP_QP_OUT_P] = p->Px,
                                      [TIPQP_QP_OUT_QLIN] = p->qlin,
                                      [TIPQP_QP_OUT_A] = p->Ax,
                                      [TIPQP_QP_OUT_L] = p->qp_lo,
                                      [TIPQP_QP_OUT_U] = p->qp_hi};
    const double *mon_in[TIPQP_MONITOR_N_IN] = {
        [TIPQP_MONITOR_IN_Q] = q,        [TIPQP_MONITOR_IN_QD_PREV] = qdp, [TIPQP_MONITOR_IN_QD] = qd,
        [TIPQP_MONITOR_IN_G_C] = s->g_C, [TIPQP_MONITOR_IN_LOAD] = load,   [TIPQP_MONITOR_IN_CSP] = s->csp,
    };
    double *mon_out[TIPQP_MONITOR_N_OUT] = {[TIPQP_MONITOR_OUT_U] = u,
                                            [TIPQP_MONITOR_OUT_F_S] = F_S,
                                            [TIPQP_MONITOR_OUT_ZMP] = zmp,
                                            [TIPQP_MONITOR_OUT_V_C] = V_C};
    double *r = rec + k * REC_COLS;
    tipqp_qp_result res;
    long long t0, t1, t2, t3, t4, t5;
    t0 = now_ns();
    (void)eval(&p->fk, fk_in, fk_out);
    t1 = now_ns();
    (void)eval(&p->qp, qp_in, qp_out);
    for (i = 0; i < TIPQP_QP_M; i++) {
      if (p->qp_lo[i] < -inf) p->qp_lo[i] = -inf;
      if (p->qp_hi[i] > inf) p->qp_hi[i] = inf;
    }
    t2 = now_ns();
    (void)eval(&p->monitor, mon_in, mon_out);
    t3 = now_ns();
    (void)TIPQP_API(priv_osqp_update)(p); /* with s eliminated, as every OSQP update of the step */
    t4 = now_ns();
    TIPQP_API(priv_osqp_solve)(p, &res);
    t5 = now_ns();
    memcpy(x, p->x, TIPQP_QP_N * sizeof(double));
    r[C_FK_NS] = (double)(t1 - t0), r[C_QP_NS] = (double)(t2 - t1), r[C_MON_NS] = (double)(t3 - t2);
    r[C_UPD_NS] = (double)(t4 - t3), r[C_SOLVE_NS] = (double)(t5 - t4);
    if (dump) {
      double *d = dump + k * per;
      memcpy(d, p->Px, TIPQP_P_NNZ * sizeof(double)), d += TIPQP_P_NNZ;
      memcpy(d, p->qlin, TIPQP_QP_N * sizeof(double)), d += TIPQP_QP_N;
      memcpy(d, p->Ax, TIPQP_A_NNZ * sizeof(double)), d += TIPQP_A_NNZ;
      memcpy(d, p->qp_lo, TIPQP_QP_M * sizeof(double)), d += TIPQP_QP_M;
      memcpy(d, p->qp_hi, TIPQP_QP_M * sizeof(double)), d += TIPQP_QP_M;
      memcpy(d, x, TIPQP_QP_N * sizeof(double));
    }
  }
}

static void write_pattern(FILE *f, const char *name, const casadi_int *sp) {
  casadi_int nnz = TIPQP_API(priv_sp_nnz)(sp), k, r, c;
  fprintf(f, "  \"%s\": {\"shape\": [%lld, %lld], \"row\": [", name, (long long)sp[0], (long long)sp[1]);
  for (k = 0; k < nnz; k++) {
    TIPQP_API(priv_sp_entry)(sp, k, &r, &c);
    fprintf(f, "%s%lld", k ? ", " : "", (long long)r);
  }
  fprintf(f, "], \"col\": [");
  for (k = 0; k < nnz; k++) {
    TIPQP_API(priv_sp_entry)(sp, k, &r, &c);
    fprintf(f, "%s%lld", k ? ", " : "", (long long)c);
  }
  fprintf(f, "]},\n");
}

int main(int argc, char **argv) {
  bench_scn scn[MAX_SCN];
  states st[MAX_SCN];
  double *rec[MAX_SCN], *dump[MAX_SCN], *data;
  size_t nscn = 0, nd, s;
  long reps, rep;
  FILE *f;
  char path[4096];
  void *mem;
  tipqp_planner *p = NULL;
  unsigned long long self_test;
  const size_t per = TIPQP_P_NNZ + TIPQP_QP_N + TIPQP_A_NNZ + 2 * TIPQP_QP_M + TIPQP_QP_N;
  if (argc != 4 || (reps = strtol(argv[3], NULL, 10)) < 1) {
    fprintf(stderr, "usage: tipqp_bench INPUT.bin OUTDIR REPS\n");
    return 2;
  }
  data = bench_read_doubles(PROG, argv[1], &nd);
  if (!parse(data, nd, scn, &nscn)) {
    fprintf(stderr, PROG ": %s does not match this robot's sizes or layout\n", argv[1]);
    return 2;
  }
  for (s = 0; s < nscn; s++) {
    size_t n = scn[s].n;
    st[s].q = xalloc(n * TIPQP_NQ * sizeof(double));
    st[s].qd_prev = xalloc(n * TIPQP_NQ * sizeof(double));
    st[s].qd = xalloc(n * TIPQP_NQ * sizeof(double));
    st[s].task_vel = xalloc(n * TIPQP_NTASK * sizeof(double));
    rec[s] = xalloc((size_t)reps * n * REC_COLS * sizeof(double));
    dump[s] = xalloc(n * per * sizeof(double));
  }
  mem = xalloc(TIPQP_API(memory_size)());
  /* the counter must see an allocation made while it is on, or a zero below would prove nothing */
  {
    void *volatile probe; /* volatile: the compiler may not elide the malloc/free pair */
    bench_alloc_count_on();
    probe = malloc(16);
    free(probe);
    bench_alloc_count_off();
  }
  self_test = bench_alloc_count();
  for (rep = 0; rep < reps; rep++) {
    for (s = 0; s < nscn; s++) {
      double *r = rec[s] + (size_t)rep * scn[s].n * REC_COLS;
      tipqp_status is = TIPQP_API(init)(mem, TIPQP_API(memory_size)(), &p);
      if (is != TIPQP_OK) {
        fprintf(stderr, "tipqp_bench: init failed: %s\n", TIPQP_API(status_str)(is));
        return 1;
      }
      step_loop(p, &scn[s], &st[s], r, (int)rep);
      parts_loop(p, &scn[s], &st[s], r, rep == 0 ? dump[s] : NULL);
    }
  }
  for (s = 0; s < nscn; s++) {
    if (!bench_write_doubles(argv[2], "steps", s, rec[s], (size_t)reps * scn[s].n * REC_COLS) ||
        !bench_write_doubles(argv[2], "qps", s, dump[s], scn[s].n * per)) {
      fprintf(stderr, "tipqp_bench: cannot write into %s\n", argv[2]);
      return 2;
    }
  }
  snprintf(path, sizeof(path), "%s/meta.json", argv[2]);
  f = fopen(path, "w");
  if (!f) return 2;
  fprintf(f, "{\n  \"robot\": \"%s\",\n  \"manifest_hash\": \"%s\",\n", TIPQP_ROBOT_NAME, TIPQP_MANIFEST_HASH);
  fprintf(f, "  \"alloc_self_test\": %llu,\n  \"reps\": %ld,\n  \"scenarios\": %zu,\n", self_test, reps, nscn);
  /* the backend step() ran (planner.toml's default); the parts loop times OSQP alone whichever it is */
  fprintf(f, "  \"step_backend\": \"%s\",\n", p->backend == TIPQP_BACKEND_DAQP ? "daqp" : "osqp");
  fprintf(f,
          "  \"rec_cols\": [\"rep\", \"k\", \"status\", \"iter\", \"allocs\", \"step_ns\", \"fk_ns\", \"qp_ns\", "
          "\"monitor_ns\", \"update_ns\", \"solve_ns\", \"max_viol\"],\n");
  fprintf(f, "  \"qp_n\": %d, \"qp_m\": %d, \"p_nnz\": %d, \"a_nnz\": %d,\n", TIPQP_QP_N, TIPQP_QP_M, TIPQP_P_NNZ,
          TIPQP_A_NNZ);
  write_pattern(f, "P", TIPQP_FN_QP.sparsity_out(TIPQP_QP_OUT_P));
  write_pattern(f, "A", TIPQP_FN_QP.sparsity_out(TIPQP_QP_OUT_A));
  fprintf(f, "  \"memory_size\": %zu\n}\n", TIPQP_API(memory_size)());
  fclose(f);
  for (s = 0; s < nscn; s++) {
    free(st[s].q), free(st[s].qd_prev), free(st[s].qd), free(st[s].task_vel), free(rec[s]), free(dump[s]);
  }
  free(mem);
  free(data);
  return 0;
}
