/* Task scaling: when the QP with the task fails, the s nearest to 1 with J qd = s xdot and the
 * tip-over and rate rows hard (docs/model.md "When the task and the TPC cannot both hold").
 *
 * The feasible s form an interval (the constraints are linear in (qd, s) jointly) without 1. When
 * s = 0 is in it (the usual case: slowing down keeps the robot upright), the largest s < 1 is found
 * by bisection on [0, 1]. When it is not, stopping is itself what the bounds forbid: accelerating
 * slower than the reference, or braking harder than the TPC allows (the end of a fast reach), and
 * the interval lies on one side of 1; probes at growing distances from 1 find a point of it, and
 * the bisection then runs between that point and 1, so s may exceed 1 (up to TIPQP_SCALE_MAX): the
 * end-effectors stay on their path, ahead of their schedule. Only the task rows' bounds change
 * between probes: for OSQP the same pattern and factorisation, no refactorisation.
 *
 * A probe is judged by its solution, not by the solver's verdict: OSQP's infeasibility test (eps_prim_inf)
 * fires on problems that are only nearly infeasible, and an iteration limit says nothing about
 * feasibility. x is accepted when it meets every row within row_tol (half the margin by which the
 * safety rows are tightened), so an accepted x meets the untightened tip-over and rate rows. Every
 * probe is cold-started, so its outcome depends on its data only (the Python reference planner
 * repeats the same sequence). */
#include <string.h>

#include "internal.h"

/* 1 if p->x is finite and meets qp_lo <= A x <= qp_hi within row_tol. */
static int meets_rows(tipqp_planner *p) {
  int i;
  if (!TIPQP_API(priv_all_finite)(p->x, TIPQP_QP_N)) return 0;
  TIPQP_API(priv_sp_mv)(p->qp.fn->sparsity_out(TIPQP_QP_OUT_A), p->Ax, p->x, p->Ax_qd);
  for (i = 0; i < TIPQP_QP_M; i++)
    if (p->Ax_qd[i] < p->qp_lo[i] - p->row_tol || p->Ax_qd[i] > p->qp_hi[i] + p->row_tol) return 0;
  return 1;
}

int TIPQP_API(priv_probe)(tipqp_planner *p, tipqp_step_output *out, int full) {
  tipqp_qp_result r;
  int e = full ? TIPQP_API(priv_qp_update)(p) : TIPQP_API(priv_qp_update_bounds)(p);
  if (e != 0) return TIPQP_PROBE_REJECTED;
  TIPQP_API(priv_qp_reset)(p);
  TIPQP_API(priv_qp_solve)(p, &r);
  out->qp_iter += r.iter, out->osqp_status = r.status_val;
  out->prim_res = r.prim_res, out->dual_res = r.dual_res;
  if (meets_rows(p)) return TIPQP_PROBE_ACCEPTED;
  return TIPQP_API(priv_qp_status_map)(p, &r) == TIPQP_ERR_QP_MAX_ITER ? TIPQP_PROBE_STALLED : TIPQP_PROBE_REJECTED;
}

static void set_task(tipqp_planner *p, double s) {
  int i;
  for (i = 0; i < TIPQP_NTASK; i++) p->qp_lo[i] = p->qp_hi[i] = s * p->task_vel[i];
}

/* Probes s; on success keeps x and its residuals as the best so far. Returns priv_probe's verdict. */
static int try_scale(tipqp_planner *p, tipqp_step_output *out, double s, int *os, double *pr, double *dr) {
  int v;
  set_task(p, s);
  if ((v = TIPQP_API(priv_probe)(p, out, 0)) != TIPQP_PROBE_ACCEPTED) return v;
  memcpy(p->xbest, p->x, TIPQP_QP_N * sizeof(double));
  *os = out->osqp_status, *pr = out->prim_res, *dr = out->dual_res;
  return v;
}

int TIPQP_API(priv_scale_task)(tipqp_planner *p, tipqp_step_output *out, double *s) {
  /* distances from 1 of the probes that look for a feasible s when 0 is not one, nearest first */
  static const double reach[] = {1.0 / 16.0, 1.0 / 8.0, 1.0 / 4.0, 1.0 / 2.0, 1.0};
  double good = -1.0, bad = 1.0, pr = 0.0, dr = 0.0;
  int i, j, os = 0, v;
  /* The first probe stalled at the iteration limit marks an ill-conditioned QP rather than a
   * geometric conflict (holding the end-effectors still is the easy case): the other probes would
   * spend the same limit, so the search ends there. Later stalls count as rejections. */
  if ((v = try_scale(p, out, 0.0, &os, &pr, &dr)) == TIPQP_PROBE_ACCEPTED) {
    good = 0.0;
  } else if (v == TIPQP_PROBE_STALLED) {
    return 0;
  } else {
    /* holding the end-effectors still is itself infeasible (a stop too abrupt for the acceleration
     * rows or the TPC): the feasible s lie away from 0, on either side of 1 */
    for (i = 0; good < 0.0 && i < (int)(sizeof reach / sizeof reach[0]); i++)
      for (j = 0; good < 0.0 && j < 2; j++) {
        double c = j == 0 ? 1.0 - reach[i] : 1.0 + reach[i];
        if (c > 0.0 && c <= TIPQP_SCALE_MAX && try_scale(p, out, c, &os, &pr, &dr) == TIPQP_PROBE_ACCEPTED) good = c;
      }
    if (good < 0.0) return 0;
  }
  /* the feasible s nearest to 1 lies between good and 1 (1 failed; the feasible set is an interval) */
  for (i = 0; i < TIPQP_SCALE_PROBES; i++) {
    double mid = 0.5 * (good + bad);
    if (try_scale(p, out, mid, &os, &pr, &dr) == TIPQP_PROBE_ACCEPTED)
      good = mid;
    else
      bad = mid;
  }
  /* the output, its residuals and max_viol describe the accepted probe */
  set_task(p, good);
  memcpy(p->x, p->xbest, TIPQP_QP_N * sizeof(double));
  out->osqp_status = os, out->prim_res = pr, out->dual_res = dr;
  *s = good;
  return 1;
}
