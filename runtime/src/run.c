/* The scenario loop: step, time it, integrate joints and base, write one log row per step. */
#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c99 */
#include <math.h>
#include <string.h>
#include <time.h>

#include "internal.h"

static double now_us(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e6 + (double)ts.tv_nsec * 1e-3;
}

/* Everything one log row needs besides the step output. */
typedef struct row_ctx {
  size_t k;
  const double *q, *base, *ref_p, *ref_R; /* at t_k */
  tipqp_status status;
  double step_us;
} row_ctx;

/* Column order: tools.h at log_cols(), named by codegen/tipqp/interface.py log_columns. */
static void write_row(double *row, const row_ctx *c, const tipqp_step_output *o) {
  double d[3], E[9], un = 0.0;
  int i, e;
  size_t j = 0;
  row[j++] = (double)c->k * TIPQP_DT;
  for (i = 0; i < 3; i++) row[j++] = o->zmp[i];
  for (i = 0; i < TIPQP_NS; i++) un += o->u[i] * o->u[i];
  row[j++] = sqrt(un);
  for (i = 0; i < TIPQP_NS; i++) row[j++] = o->u[i];
  for (e = 0; e < TIPQP_NEE; e++) {
    for (i = 0; i < 3; i++) d[i] = c->ref_p[3 * e + i] - o->ee_p[3 * e + i];
    row[j++] = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  }
  for (e = 0; e < TIPQP_NEE; e++) {
    TIPQP_API(priv_mul_ABt3)(c->ref_R + 9 * e, o->ee_R + 9 * e, E);
    row[j++] = TIPQP_API(priv_rot_angle)(E);
  }
  row[j++] = (double)c->status;
  row[j++] = (double)o->qp_iter;
  row[j++] = c->step_us;
  for (i = 0; i < TIPQP_NQ; i++) row[j++] = o->qd[i];
  for (i = 0; i < TIPQP_NQ; i++) row[j++] = c->q[i];
  for (i = 0; i < 3; i++) row[j++] = c->base[i];
  row[j++] = o->prim_res;
  row[j++] = o->dual_res;
  row[j++] = o->margin;
}

size_t TIPQP_API(log_cols)(void) {
  return (size_t)TIPQP_LOG_COLS;
}

tipqp_status TIPQP_API(run)(tipqp_planner *p, const tipqp_scenario *sc, double *log, size_t log_rows,
                            size_t *rows_written) {
  double q[TIPQP_NQ], qd_prev[TIPQP_NQ], base[3], next[3];
  double qd[TIPQP_NQ], u[TIPQP_NS], zmp[3], F_S[6], V_C[6], ee_p[3 * TIPQP_NEE], ee_R[9 * TIPQP_NEE];
  const size_t cols = TIPQP_API(log_cols)();
  size_t k;
  int i;
  tipqp_status result = TIPQP_OK;
  if (rows_written) *rows_written = 0;
  if (!TIPQP_API(priv_is_live)(p) || !sc || !log || !rows_written || !sc->q0 || !sc->csp || !sc->lambda ||
      !sc->ee_ref_p || !sc->ee_ref_R || (!sc->load && TIPQP_NLOAD > 0))
    return TIPQP_ERR_NULL_ARG;
  if (log_rows < sc->n_steps) return TIPQP_ERR_MEM_TOO_SMALL;
  memcpy(q, sc->q0, sizeof(q));
  for (i = 0; i < TIPQP_NQ; i++) qd_prev[i] = sc->qd0 ? sc->qd0[i] : 0.0;
  memcpy(base, sc->base0, sizeof(base));
  tipqp_step_output out = {.qd = qd, .u = u, .zmp = zmp, .F_S = F_S, .V_C = V_C, .ee_p = ee_p, .ee_R = ee_R};
  for (k = 0; k < sc->n_steps; k++) {
    tipqp_step_input in = {
        .q = q,
        .qd_prev = qd_prev,
        .base_pose = base,
        .g_C = sc->g_C,
        .load = TIPQP_NLOAD > 0 ? sc->load + k * TIPQP_NLOAD : NULL,
        .csp = sc->csp,
        .ee_ref_p = sc->ee_ref_p + (k + 1) * 3 * TIPQP_NEE,
        .ee_ref_R = sc->ee_ref_R + (k + 1) * 9 * TIPQP_NEE,
        .lambda = sc->lambda[k],
        .tpc_on = sc->tpc_on,
        .task_gain = sc->task_gain,
        .margin_threshold = sc->margin_threshold,
        .brake = sc->brake,
        .task_relax_weight = sc->task_relax_weight,
        .posture = sc->posture ? sc->posture : sc->q0,
        .posture_weight = sc->posture_weight,
        .limit_weight = sc->limit_weight,
    };
    double t0 = now_us();
    tipqp_status st = TIPQP_API(step)(p, &in, &out);
    row_ctx c = {.k = k,
                 .q = q,
                 .base = base,
                 .ref_p = sc->ee_ref_p + k * 3 * TIPQP_NEE,
                 .ref_R = sc->ee_ref_R + k * 9 * TIPQP_NEE,
                 .status = st,
                 .step_us = sc->no_timing ? 0.0 : now_us() - t0};
    write_row(log + k * cols, &c, &out);
    *rows_written = k + 1;
    if (st == TIPQP_WARN_MARGIN_LOW || st == TIPQP_WARN_TASK_RELAXED) {
      if (result == TIPQP_OK) result = st;
    } else if (st != TIPQP_OK) {
      if (!sc->continue_on_fault) return st;
      /* the first fault wins over any warning (planner.h: run() returns the first fault's status) */
      if (result == TIPQP_OK || result == TIPQP_WARN_MARGIN_LOW || result == TIPQP_WARN_TASK_RELAXED) result = st;
    }
    for (i = 0; i < TIPQP_NQ; i++) q[i] += TIPQP_DT * qd[i];
    TIPQP_API(priv_se2_step)(base, V_C[0], V_C[1], V_C[5], TIPQP_DT, next);
    memcpy(base, next, sizeof(base));
    memcpy(qd_prev, qd, sizeof(qd_prev));
  }
  return result;
}
