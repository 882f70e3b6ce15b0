/* The commands used when no QP with the task gives one (docs/model.md "When the task and the TPC
 * cannot both hold"), in this order:
 *
 *  1. the safe command: min |qd - b|^2 subject to the tip-over rows and every rate bound, no task,
 *     b the braking command below clipped into the rate box. Braking alone ignores the TPC, and where the task failed
 * because the TPC bound, braking is what pushes the ZMP out of the CSP. P = 2 I, so the problem is strictly convex, and
 * it is infeasible only when no rate within the bounds keeps u <= 0;
 *  2. then the least tip-over: min over (qd, c) of c s.t. A_T qd <= B_T + c and the bounds. The
 *     QP has no variable for c, so c is found by bisection on the shift of the TPC rows' upper
 *     bounds, each probe one re-solve with the same P (bounds only). Feasibility is monotone in c,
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

/* P = 2 I (the diagonal of the pattern; every other entry 0), q = -2 b: the cost |qd - b|^2. */
static void distance_cost(tipqp_planner *p, const double *b) {
  const casadi_int *spP = p->qp.fn->sparsity_out(TIPQP_QP_OUT_P);
  casadi_int k, r, c;
  int i;
  for (k = 0; k < TIPQP_P_NNZ; k++) {
    TIPQP_API(priv_sp_entry)(spP, k, &r, &c);
    p->Px[k] = r == c ? 2.0 : 0.0;
  }
  for (i = 0; i < TIPQP_QP_N; i++) p->qlin[i] = -2.0 * b[i];
}

/* max_j (A_T x - tpc_hi_j) at x = p->cmd: how far the clipped braking command is above the rows. */
static double tpc_excess_of_cmd(tipqp_planner *p) {
  double worst = -INFINITY;
  int j;
  TIPQP_API(priv_sp_mv)(p->qp.fn->sparsity_out(TIPQP_QP_OUT_A), p->Ax, p->cmd, p->Ax_qd);
  for (j = 0; j < TIPQP_NS; j++)
    if (p->Ax_qd[TIPQP_ROW_TPC + j] - p->tpc_hi[j] > worst) worst = p->Ax_qd[TIPQP_ROW_TPC + j] - p->tpc_hi[j];
  return worst;
}

static void shift_tpc(tipqp_planner *p, double c) {
  int j;
  for (j = 0; j < TIPQP_NS; j++) p->qp_hi[TIPQP_ROW_TPC + j] = p->tpc_hi[j] + c;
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
  for (i = 0; i < TIPQP_QP_N; i++) {
    const double lo = p->qp_lo[TIPQP_ROW_RATE + i], hi = p->qp_hi[TIPQP_ROW_RATE + i];
    p->cmd[i] = p->cmd[i] < lo ? lo : (p->cmd[i] > hi ? hi : p->cmd[i]);
  }
  for (i = 0; i < TIPQP_NTASK; i++) p->qp_lo[i] = -inf, p->qp_hi[i] = inf;
  for (i = 0; i < TIPQP_NS; i++) p->tpc_hi[i] = p->qp_hi[TIPQP_ROW_TPC + i];
  /* The clipped braking command meeting the tip-over rows is the safe problem's minimiser itself
   * (the projection of b on the box, inside the other rows): no solve needed. */
  if ((excess = tpc_excess_of_cmd(p)) <= 0.0) {
    memcpy(p->x, p->cmd, TIPQP_QP_N * sizeof(double));
    return TIPQP_CMD_SAFE;
  }
  distance_cost(p, p->cmd);
  if (TIPQP_API(priv_probe)(p, out, 1) == TIPQP_PROBE_ACCEPTED) return TIPQP_CMD_SAFE;
  if (!(excess < inf)) return TIPQP_CMD_NONE; /* not reached: a TPC row with an infinite bound has no excess */
  least_tip(p, out, excess);
  return TIPQP_CMD_LEAST_TIP;
}
