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

/* Steps of the reference one step asks for: 1 on time, up to 2 when late (catching up at up to
 * twice the speed), down to 1/2 when ahead (a task scaled above 1 where braking as the reference
 * does would tip the robot). */
#define TIPQP_CATCH_UP 2.0
#define TIPQP_WAIT 0.5

/* Everything one log row needs besides the step output. */
typedef struct row_ctx {
  size_t k;
  const double *q, *base, *ref_p, *ref_R; /* q and base at t_k, the reference at tau_k */
  tipqp_status status;
  double step_us, ref_t;
} row_ctx;

/* R = exp([w]x) (Rodrigues), column-major. */
static void exp_so3(const double w[3], double R[9]) {
  double th = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]), a, b;
  if (th < 1e-4) { /* series: the next terms th^4/120, th^4/720 are below 1e-17 */
    a = 1.0 - th * th / 6.0, b = 0.5 - th * th / 24.0;
  } else {
    a = sin(th) / th, b = (1.0 - cos(th)) / (th * th);
  }
  /* R = I + a W + b W^2, W = [w]x; column-major R[c * 3 + r] */
  R[0] = 1.0 - b * (w[1] * w[1] + w[2] * w[2]), R[3] = -a * w[2] + b * w[0] * w[1], R[6] = a * w[1] + b * w[0] * w[2];
  R[1] = a * w[2] + b * w[0] * w[1], R[4] = 1.0 - b * (w[0] * w[0] + w[2] * w[2]), R[7] = -a * w[0] + b * w[1] * w[2];
  R[2] = -a * w[1] + b * w[0] * w[2], R[5] = a * w[0] + b * w[1] * w[2], R[8] = 1.0 - b * (w[0] * w[0] + w[1] * w[1]);
}

/* The reference at step time T in [0, n]: rows i = floor(T) and i + 1 of the tables, linear in
 * position and along the geodesic exp(f log(R_{i+1} R_i^T)) R_i in rotation; row T itself when
 * T is whole (always, unless a scaled task left the reference late). */
static void ref_at(const tipqp_scenario *sc, double T, double *p, double *R) {
  size_t i = (size_t)T;
  double f = T - (double)i, E[9], w[3], Ef[9];
  const double *p0 = sc->ee_ref_p + i * 3 * TIPQP_NEE, *R0 = sc->ee_ref_R + i * 9 * TIPQP_NEE;
  int e, j;
  if (f == 0.0 || i >= sc->n_steps) {
    memcpy(p, p0, 3 * TIPQP_NEE * sizeof(double));
    memcpy(R, R0, 9 * TIPQP_NEE * sizeof(double));
    return;
  }
  for (e = 0; e < TIPQP_NEE; e++) {
    const double *pa = p0 + 3 * e, *pb = pa + 3 * TIPQP_NEE, *Ra = R0 + 9 * e, *Rb = Ra + 9 * TIPQP_NEE;
    for (j = 0; j < 3; j++) p[3 * e + j] = pa[j] + f * (pb[j] - pa[j]);
    TIPQP_API(priv_mul_ABt3)(Rb, Ra, E);
    TIPQP_API(priv_log_so3)(E, w);
    for (j = 0; j < 3; j++) w[j] *= f;
    exp_so3(w, Ef);
    TIPQP_API(priv_matmul3)(Ef, Ra, R + 9 * e);
  }
}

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
  row[j++] = o->task_scale;
  row[j++] = c->ref_t;
}

size_t TIPQP_API(log_cols)(void) {
  return (size_t)TIPQP_LOG_COLS;
}

tipqp_status TIPQP_API(run)(tipqp_planner *p, const tipqp_scenario *sc, double *log, size_t log_rows,
                            size_t *rows_written) {
  double q[TIPQP_NQ], qd_prev[TIPQP_NQ], base[3], next[3];
  double qd[TIPQP_NQ], u[TIPQP_NS], zmp[3], F_S[6], V_C[6], ee_p[3 * TIPQP_NEE], ee_R[9 * TIPQP_NEE];
  double ref_p[3 * TIPQP_NEE], ref_R[9 * TIPQP_NEE], next_p[3 * TIPQP_NEE], next_R[9 * TIPQP_NEE];
  double tau = 0.0; /* the reference time, in steps: k unless a scaled task left it late */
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
    double T = tau + fmax(fmin((double)(k + 1) - tau, TIPQP_CATCH_UP), TIPQP_WAIT); /* k + 1 when on time */
    if (T > (double)sc->n_steps) T = (double)sc->n_steps;
    ref_at(sc, tau, ref_p, ref_R);
    ref_at(sc, T, next_p, next_R);
    tipqp_step_input in = {
        .q = q,
        .qd_prev = qd_prev,
        .base_pose = base,
        .g_C = sc->g_C,
        .load = TIPQP_NLOAD > 0 ? sc->load + k * TIPQP_NLOAD : NULL,
        .csp = sc->csp,
        .ee_ref_p = next_p,
        .ee_ref_R = next_R,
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
                 .ref_p = ref_p,
                 .ref_R = ref_R,
                 .status = st,
                 .step_us = sc->no_timing ? 0.0 : now_us() - t0,
                 .ref_t = tau * TIPQP_DT};
    write_row(log + k * cols, &c, &out);
    *rows_written = k + 1;
    /* the reference moves by the part of the asked-for stretch the command covers */
    tau = out.task_scale == 1.0 ? T : tau + out.task_scale * (T - tau);
    if (st == TIPQP_WARN_MARGIN_LOW || st == TIPQP_WARN_TASK_RELAXED || st == TIPQP_WARN_TASK_SCALED) {
      if (result == TIPQP_OK) result = st;
    } else if (st != TIPQP_OK) {
      if (!sc->continue_on_fault) return st;
      /* the first fault wins over any warning (planner.h: run() returns the first fault's status) */
      if (result == TIPQP_OK || result == TIPQP_WARN_MARGIN_LOW || result == TIPQP_WARN_TASK_RELAXED ||
          result == TIPQP_WARN_TASK_SCALED)
        result = st;
    }
    for (i = 0; i < TIPQP_NQ; i++) q[i] += TIPQP_DT * qd[i];
    TIPQP_API(priv_se2_step)(base, V_C[0], V_C[1], V_C[5], TIPQP_DT, next);
    memcpy(base, next, sizeof(base));
    memcpy(qd_prev, qd, sizeof(qd_prev));
  }
  return result;
}
