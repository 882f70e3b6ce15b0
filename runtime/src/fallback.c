/* The commands used when no QP with the task gives one (docs/model.md "When the task and the TPC
 * cannot both hold"), in this order:
 *
 *  1. the safe command: min |qd - b|^2 subject to the coupling rows (s = A_T qd - B_T), the TPC
 *     s <= 0 and every rate bound, no task, b the braking command below clipped into the rate box.
 *     Braking alone ignores the TPC, and where the task failed because the TPC bound, braking is
 *     what pushes the ZMP out of the CSP. P = 2 on qd and 0 on s, which the coupling equalities fix,
 *     so qd's minimiser is unique, and the problem is infeasible only when no rate within the
 *     bounds keeps u <= 0;
 *  2. then the least tip-over: min over (qd, c) of c s.t. s <= c and the other rows. The QP has no
 *     variable for c, so c is found by bisection on the shift of the s bounds' upper ends, each
 *     probe one re-solve with the same P (bounds only). Feasibility is monotone in c,
 *     c = 0 failed in 1, and the clipped braking command certifies an upper end, so the bisection
 *     always has a command to output;
 *  3. braking (priv_fallback) when no QP can be evaluated or even 1 cannot be solved: stopping
 *     every joint at once (qd = 0) would itself be a rate jump far beyond the acceleration limits,
 *     and an abrupt stop of a moving base is what tips a manipulator over. So it starts from the
 *     rates the robot is actually moving with (qd_prev), or, when those are not finite, from the
 *     last command of a solved QP, and removes at most brake[j] from each joint's rate (brake =
 *     gamma * qdd_max * dt, the acceleration rows of eq. 33). Without a usable brake entry the
 *     joint is stopped at once (documented in planner.h), the only choice left.
 * A re-solve's x is accepted by its rows, not by the solver's status (task_scale.c, priv_probe).
 * Every re-solve runs on the planner's backend (qp_backend.c). */
#include <math.h>
#include <string.h>

#include "internal.h"

/* Speed v moved towards zero by at most b (b finite, >= 0). */
static double towards_rest(double v, double b) {
  if (v > b) return v - b;
  if (v < -b) return v + b;
  return 0.0;
}

void TIPQP_API(priv_fallback)(const tipqp_planner *p, const tipqp_step_input *in, double qd[TIPQP_NQ]) {
  int i, from_prev = in->qd_prev && TIPQP_API(priv_all_finite)(in->qd_prev, TIPQP_NQ);
  for (i = 0; i < TIPQP_NQ; i++) {
    double v = from_prev ? in->qd_prev[i] : (p->have_last_safe ? p->last_safe[i] : 0.0);
    double b = in->brake ? in->brake[i] : NAN;
    qd[i] = (isfinite(b) && b >= 0.0) ? towards_rest(v, b) : 0.0;
  }
}

/* P = 2 on the qd diagonal, 0 on every other entry of the pattern (s too: the coupling rows fix
 * it), q = [-2 b; 0]: the cost |qd - b|^2. */
static void distance_cost(tipqp_planner *p, const double *b) {
  const casadi_int *spP = p->qp.fn->sparsity_out(TIPQP_QP_OUT_P);
  casadi_int k, c;
  int i;
  for (c = 0; c < TIPQP_QP_N; c++)
    for (k = SP_COL(spP, c); k < SP_COL(spP, c + 1); k++) p->Px[k] = SP_ROW(spP, k) == c && c < TIPQP_COL_S ? 2.0 : 0.0;
  for (i = 0; i < TIPQP_NQ; i++) p->qlin[i] = -2.0 * b[i];
  for (i = TIPQP_COL_S; i < TIPQP_QP_N; i++) p->qlin[i] = 0.0;
}

/* p->cmd[COL_S..] = A_T cmd_qd - B_T, the s the coupling rows give the clipped braking command
 * (those rows at [cmd_qd; 0] minus their l = B_T), and the return value max_j (s_j - tpc_hi_j):
 * how far the command is above the TPC. */
static double tpc_excess_of_cmd(tipqp_planner *p) {
  double worst = -INFINITY;
  int j;
  for (j = 0; j < TIPQP_NS; j++) p->cmd[TIPQP_COL_S + j] = 0.0;
  TIPQP_API(priv_sp_mv)(p->qp.fn->sparsity_out(TIPQP_QP_OUT_A), p->Ax, p->cmd, p->Ax_qd);
  for (j = 0; j < TIPQP_NS; j++) {
    double s = p->Ax_qd[TIPQP_ROW_COUPLE + j] - p->qp_lo[TIPQP_ROW_COUPLE + j];
    p->cmd[TIPQP_COL_S + j] = s;
    if (s - p->tpc_hi[j] > worst) worst = s - p->tpc_hi[j];
  }
  return worst;
}

static void shift_tpc(tipqp_planner *p, double c) {
  int j;
  for (j = 0; j < TIPQP_NS; j++) p->qp_hi[TIPQP_ROW_SBOUND + j] = p->tpc_hi[j] + c;
}

/* Bisection of the least shift c in [0, hi] (hi certified by p->cmd); p->x and the TPC rows end at the best c. */
static void least_tip(tipqp_planner *p, tipqp_step_output *out, double hi) {
  double lo = 0.0;
  int i;
  memcpy(p->xbest, p->cmd, TIPQP_QP_N * sizeof(double));
  for (i = 0; i < TIPQP_TIP_PROBES; i++) {
    double mid = 0.5 * (lo + hi);
    shift_tpc(p, mid);
    if (TIPQP_API(priv_probe)(p, out, 0) ==
        TIPQP_PROBE_ACCEPTED) { /* the safe P and q are in the solver: bounds only */
      hi = mid;
      memcpy(p->xbest, p->x, TIPQP_QP_N * sizeof(double));
    } else {
      lo = mid;
    }
  }
  shift_tpc(p, hi);
  memcpy(p->x, p->xbest, TIPQP_QP_N * sizeof(double));
}

int TIPQP_API(priv_safe_command)(tipqp_planner *p, const tipqp_step_input *in, tipqp_step_output *out) {
  double inf = TIPQP_API(priv_qp_infty)(), excess;
  int i;
  TIPQP_API(priv_fallback)(p, in, p->cmd);
  for (i = 0; i < TIPQP_NQ; i++) {
    const double lo = p->qp_lo[TIPQP_ROW_RATE + i], hi = p->qp_hi[TIPQP_ROW_RATE + i];
    p->cmd[i] = p->cmd[i] < lo ? lo : (p->cmd[i] > hi ? hi : p->cmd[i]);
  }
  for (i = 0; i < TIPQP_NTASK; i++) p->qp_lo[i] = -inf, p->qp_hi[i] = inf;
  for (i = 0; i < TIPQP_NS; i++) p->tpc_hi[i] = p->qp_hi[TIPQP_ROW_SBOUND + i];
  /* The clipped braking command meeting the TPC is the safe problem's minimiser itself (the
   * projection of b on the box, inside the other rows), with its s from the coupling rows: no
   * solve needed. */
  if ((excess = tpc_excess_of_cmd(p)) <= 0.0) {
    memcpy(p->x, p->cmd, TIPQP_QP_N * sizeof(double));
    return TIPQP_CMD_SAFE;
  }
  distance_cost(p, p->cmd);
  if (TIPQP_API(priv_probe)(p, out, 1) == TIPQP_PROBE_ACCEPTED) return TIPQP_CMD_SAFE;
  if (!(excess < inf)) return TIPQP_CMD_NONE; /* not reached: an s bound at infinity has no excess */
  least_tip(p, out, excess);
  return TIPQP_CMD_LEAST_TIP;
}
