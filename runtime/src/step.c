/* One control step: fk -> world EE poses -> task twist in C -> qp data -> QP backend -> monitor. */
#include <math.h>
#include <string.h>

#include "internal.h"

#define FIN TIPQP_API(priv_all_finite)

static int eval(tipqp_fn_ws *ws, const double *const *in, double *const *out) {
  casadi_int i;
  for (i = 0; i < ws->fn->n_in; i++) ws->arg[i] = in[i];
  for (i = 0; i < ws->fn->n_out; i++) ws->res[i] = out[i];
  return ws->fn->eval(ws->arg, ws->res, ws->iw, ws->w, 0);
}

static int outputs_present(const tipqp_step_output *o) {
  return o->qd && o->u && o->zmp && o->F_S && o->V_C && o->ee_p && o->ee_R;
}

static int inputs_present(const tipqp_step_input *in) {
  return in->q && in->qd_prev && in->base_pose && in->g_C && (in->load || TIPQP_NLOAD == 0) && in->csp &&
         in->ee_ref_p && in->ee_ref_R && (in->posture || in->posture_weight == 0.0);
}

static void clear_outputs(tipqp_step_output *o) {
  memset(o->qd, 0, TIPQP_NQ * sizeof(double));
  memset(o->u, 0, TIPQP_NS * sizeof(double));
  memset(o->zmp, 0, 3 * sizeof(double));
  memset(o->F_S, 0, 6 * sizeof(double));
  memset(o->V_C, 0, 6 * sizeof(double));
  memset(o->ee_p, 0, 3 * TIPQP_NEE * sizeof(double));
  memset(o->ee_R, 0, 9 * TIPQP_NEE * sizeof(double));
  o->qp_iter = 0, o->osqp_status = 0;
  o->prim_res = o->dual_res = o->max_viol = o->margin = o->task_scale = 0.0;
}

static tipqp_status check_inputs(const tipqp_step_input *in) {
  int i;
  if (!FIN(in->q, TIPQP_NQ) || !FIN(in->qd_prev, TIPQP_NQ) || !FIN(in->base_pose, 3) || !FIN(in->g_C, 3) ||
      (TIPQP_NLOAD > 0 && !FIN(in->load, TIPQP_NLOAD)) || !FIN(in->csp, 3 * TIPQP_NS) ||
      !FIN(in->ee_ref_p, 3 * TIPQP_NEE) || !FIN(in->ee_ref_R, 9 * TIPQP_NEE) || !isfinite(in->lambda) ||
      !isfinite(in->task_gain) || !isfinite(in->margin_threshold) || !isfinite(in->task_relax_weight) ||
      !isfinite(in->posture_weight) || !isfinite(in->limit_weight) || (in->posture && !FIN(in->posture, TIPQP_NQ)) ||
      (in->brake && !FIN(in->brake, TIPQP_NQ)))
    return TIPQP_ERR_NONFINITE_INPUT;
  if (!(in->task_gain > 0.0 && in->task_gain <= 1.0) || (in->tpc_on != 0 && in->tpc_on != 1) ||
      in->margin_threshold < 0.0 || in->task_relax_weight < 0.0 || in->lambda < 0.0 || in->posture_weight < 0.0 ||
      in->limit_weight < 0.0)
    return TIPQP_ERR_INPUT_RANGE;
  for (i = 0; in->brake && i < TIPQP_NQ; i++)
    if (in->brake[i] < 0.0) return TIPQP_ERR_INPUT_RANGE;
  return TIPQP_OK;
}

/* EE poses in the world (p_W = [x, y, 0] + Rz p_C, R_W = Rz R_C) and the task twist in C. */
static void ee_and_task(tipqp_planner *p, const tipqp_step_input *in, tipqp_step_output *out) {
  static const int dims[TIPQP_NEE] = TIPQP_EE_TASK_DIM;
  double Rz[9], d[3], w[3], E[9];
  double k = in->task_gain / TIPQP_DT;
  int e, i, row = 0;
  TIPQP_API(priv_rz)(in->base_pose[2], Rz);
  for (e = 0; e < TIPQP_NEE; e++) {
    double *pW = out->ee_p + 3 * e, *RW = out->ee_R + 9 * e;
    TIPQP_API(priv_matvec3)(Rz, p->ee_p_C + 3 * e, pW);
    pW[0] += in->base_pose[0];
    pW[1] += in->base_pose[1];
    TIPQP_API(priv_matmul3)(Rz, p->ee_R_C + 9 * e, RW);
    if (dims[e] == 0) continue; /* tracked for the log only: no task rows */
    for (i = 0; i < 3; i++) d[i] = k * (in->ee_ref_p[3 * e + i] - pW[i]);
    TIPQP_API(priv_matTvec3)(Rz, d, p->task_vel + row);
    row += 3;
    if (dims[e] == 6) {
      TIPQP_API(priv_mul_ABt3)(in->ee_ref_R + 9 * e, RW, E); /* world-frame rotation error */
      TIPQP_API(priv_log_so3)(E, w);
      for (i = 0; i < 3; i++) w[i] *= k;
      TIPQP_API(priv_matTvec3)(Rz, w, p->task_vel + row);
      row += 3;
    }
  }
}

static void tighten_rows(tipqp_planner *p);

/* QP data from the generated function, checked, clipped to the solvers' infinity, its safety rows tightened. */
static tipqp_status qp_data(tipqp_planner *p, const tipqp_step_input *in) {
  double tpc = in->tpc_on ? 1.0 : 0.0, inf = TIPQP_API(priv_qp_infty)();
  /* without a posture (weight 0) any finite angles do: q makes the term's data exactly zero */
  const double *posture = in->posture ? in->posture : in->q;
  const double *args[TIPQP_QP_N_IN] = {
      [TIPQP_QP_IN_Q] = in->q,
      [TIPQP_QP_IN_QD_PREV] = in->qd_prev,
      [TIPQP_QP_IN_G_C] = in->g_C,
      [TIPQP_QP_IN_LOAD] = in->load,
      [TIPQP_QP_IN_TASK_VEL] = p->task_vel,
      [TIPQP_QP_IN_LAMBDA] = &in->lambda,
      [TIPQP_QP_IN_TPC_ON] = &tpc,
      [TIPQP_QP_IN_CSP] = in->csp,
      [TIPQP_QP_IN_POSTURE] = posture,
      [TIPQP_QP_IN_POSTURE_WEIGHT] = &in->posture_weight,
      [TIPQP_QP_IN_LIMIT_WEIGHT] = &in->limit_weight,
  };
  double *res[TIPQP_QP_N_OUT] = {[TIPQP_QP_OUT_P] = p->Px,
                                 [TIPQP_QP_OUT_QLIN] = p->qlin,
                                 [TIPQP_QP_OUT_A] = p->Ax,
                                 [TIPQP_QP_OUT_L] = p->qp_lo,
                                 [TIPQP_QP_OUT_U] = p->qp_hi};
  int i;
  if (eval(&p->qp, args, res) != 0) return TIPQP_ERR_EVAL;
  if (!FIN(p->Px, TIPQP_P_NNZ) || !FIN(p->qlin, TIPQP_QP_N) || !FIN(p->Ax, TIPQP_A_NNZ)) return TIPQP_ERR_EVAL;
  for (i = 0; i < TIPQP_QP_M; i++) {
    if (isnan(p->qp_lo[i]) || isnan(p->qp_hi[i]) || p->qp_lo[i] == INFINITY || p->qp_hi[i] == -INFINITY)
      return TIPQP_ERR_EVAL;
    if (p->qp_lo[i] < -inf) p->qp_lo[i] = -inf;
    if (p->qp_hi[i] > inf) p->qp_hi[i] = inf;
    /* OSQP would reject the update; a coupling row whose B_T (l = u) lies beyond the solvers' infinity
     * ends here too, clipped to l > u: the equality cannot be posed to solvers whose bounds end there */
    if (p->qp_lo[i] > p->qp_hi[i]) return TIPQP_ERR_QP_PRIMAL_INFEASIBLE;
  }
  tighten_rows(p);
  return TIPQP_OK;
}

/* OSQP stops once every row is within eps_abs + eps_rel * max(|A x|, |z|) of [l, u] (its unscaled
 * primal test), so its solution may leave a tip-over bound or a rate bound by that much: u_j = +3e-10
 * was seen with the TPC binding. The rows are therefore tightened by multiples of tol = tol_abs +
 * tol_rel S, S a bound before the solve on |A x| and |z|: S = max(max_r sum over the qd columns c of
 * |A_rc| max(|lo_c|, |hi_c|) of rate row c, max_j |B_T_j|). The s columns are left out: s is what
 * the coupling rows make it, A_T qd - B_T, bounded by the same two terms. A solved step then meets
 * the original rows exactly (docs/model.md M15):
 *  - rate rows by 2 tol on each side (a range narrower than that: its midpoint);
 *  - s-bound rows (the TPC) by 3 tol from above: u = A_T qd - B_T = s + (coupling residual), and a
 *    solution or an accepted probe meets both the s bound and the coupling row within tol, so
 *    u <= -3 tol + tol + tol = -tol, the slack the old form's 2 tol on A_T qd <= B_T left;
 *  - task and coupling rows (equalities): not at all.
 * row_tol = tol: a re-solve's x within it of every row meets the original rows.
 * DAQP meets its active rows to rounding and the others within its primal_tol on normalised rows;
 * its (tol_abs, tol_rel) cover both (daqp_glue.c). Ax_qd serves as scratch; max_violation
 * overwrites it. */
static void tighten_rows(tipqp_planner *p) {
  const casadi_int *spA = p->qp.fn->sparsity_out(TIPQP_QP_OUT_A);
  const int b0 = TIPQP_ROW_RATE; /* rate row of qd column c: b0 + c */
  double tol_abs, tol_rel, S = 0.0, tol, inf = TIPQP_API(priv_qp_infty)();
  casadi_int k, c;
  int i;
  TIPQP_API(priv_qp_tolerance)(p, &tol_abs, &tol_rel);
  for (i = 0; i < TIPQP_QP_M; i++) p->Ax_qd[i] = 0.0;
  for (c = 0; c < TIPQP_COL_S; c++) {
    double xmax = fmax(fabs(p->qp_lo[b0 + c]), fabs(p->qp_hi[b0 + c]));
    const casadi_int end = SP_COL(spA, c + 1); /* read once: a call into casadi_sparsity.c */
    for (k = SP_COL(spA, c); k < end; k++) p->Ax_qd[SP_ROW(spA, k)] += fabs(p->Ax[k]) * xmax;
  }
  for (i = 0; i < TIPQP_QP_M; i++)
    if (p->Ax_qd[i] > S) S = p->Ax_qd[i];
  for (i = TIPQP_ROW_COUPLE; i < TIPQP_ROW_COUPLE + TIPQP_NS; i++)
    if (fabs(p->qp_lo[i]) > S) S = fabs(p->qp_lo[i]); /* B_T (l = u) */
  tol = tol_abs + tol_rel * S;
  p->row_tol = tol; /* what the solver's own test allows: a re-solve's x within it meets the original rows */
  for (i = b0; i < TIPQP_ROW_SBOUND; i++) {
    double lo = p->qp_lo[i] + 2.0 * tol, hi = p->qp_hi[i] - 2.0 * tol;
    if (lo > hi) lo = hi = 0.5 * (p->qp_lo[i] + p->qp_hi[i]); /* a range narrower than the margin */
    p->qp_lo[i] = lo, p->qp_hi[i] = hi;
  }
  for (i = TIPQP_ROW_SBOUND; i < TIPQP_QP_M; i++)
    if (p->qp_hi[i] < inf) p->qp_hi[i] -= 3.0 * tol;
}

static double max_violation(const tipqp_planner *p) {
  double v = 0.0;
  int i;
  TIPQP_API(priv_sp_mv)(p->qp.fn->sparsity_out(TIPQP_QP_OUT_A), p->Ax, p->x, p->Ax_qd);
  for (i = 0; i < TIPQP_QP_M; i++) {
    if (p->qp_lo[i] - p->Ax_qd[i] > v) v = p->qp_lo[i] - p->Ax_qd[i];
    if (p->Ax_qd[i] - p->qp_hi[i] > v) v = p->Ax_qd[i] - p->qp_hi[i];
  }
  return v;
}

/* The task rows as a penalty: P += 2w J'J on the qd block, q[:NQ] -= 2w J' task, task rows
 * unbounded. P's pattern holds every entry of triu(J'J)'s structure (init checks it:
 * memory.c relax_room_ok), so the sum over P's entries below adds all of J'J. */
static void relax_task(tipqp_planner *p, double w) {
  const casadi_int *spA = p->qp.fn->sparsity_out(TIPQP_QP_OUT_A), *spP = p->qp.fn->sparsity_out(TIPQP_QP_OUT_P);
  double inf = TIPQP_API(priv_qp_infty)();
  casadi_int k, r, c, i;
  memset(p->Jd, 0, TIPQP_NTASK * TIPQP_NQ * sizeof(double));
  for (c = 0; c < TIPQP_NQ; c++)
    for (k = SP_COL(spA, c); k < SP_COL(spA, c + 1); k++)
      if ((r = SP_ROW(spA, k)) < TIPQP_NTASK) p->Jd[r * TIPQP_NQ + c] = p->Ax[k];
  for (c = 0; c < TIPQP_NQ; c++) /* the s block: J has no s columns */
    for (k = SP_COL(spP, c); k < SP_COL(spP, c + 1); k++) {
      double s = 0.0;
      r = SP_ROW(spP, k);
      for (i = 0; i < TIPQP_NTASK; i++) s += p->Jd[i * TIPQP_NQ + r] * p->Jd[i * TIPQP_NQ + c];
      p->Px[k] += 2.0 * w * s;
    }
  for (c = 0; c < TIPQP_NQ; c++) {
    double s = 0.0;
    for (i = 0; i < TIPQP_NTASK; i++) s += p->Jd[i * TIPQP_NQ + c] * p->task_vel[i];
    p->qlin[c] -= 2.0 * w * s;
  }
  for (i = 0; i < TIPQP_NTASK; i++) p->qp_lo[i] = -inf, p->qp_hi[i] = inf;
}

static tipqp_status solve(tipqp_planner *p, tipqp_step_output *out) {
  tipqp_qp_result r;
  tipqp_status st;
  if (TIPQP_API(priv_qp_update)(p) != 0) return TIPQP_ERR_QP_OTHER;
  TIPQP_API(priv_qp_solve)(p, &r);
  out->qp_iter += r.iter, out->osqp_status = r.status_val;
  out->prim_res = r.prim_res, out->dual_res = r.dual_res;
  if ((st = TIPQP_API(priv_qp_status_map)(p, &r)) != TIPQP_OK) return st;
  if (!FIN(p->x, TIPQP_QP_N)) return TIPQP_ERR_QP_NONFINITE;
  return TIPQP_OK;
}

static int qp_failure(tipqp_status st) {
  return st >= TIPQP_ERR_QP_PRIMAL_INFEASIBLE && st <= TIPQP_ERR_QP_OTHER;
}

/* *have_cmd: out->qd holds a command (solved, or the safe / least-tip one of a QP failure). */
static tipqp_status plan(tipqp_planner *p, const tipqp_step_input *in, tipqp_step_output *out, int *have_cmd) {
  const double *fk_in[TIPQP_FK_N_IN] = {[TIPQP_FK_IN_Q] = in->q};
  double *fk_out[TIPQP_FK_N_OUT] = {[TIPQP_FK_OUT_EE_P] = p->ee_p_C, [TIPQP_FK_OUT_EE_R] = p->ee_R_C};
  tipqp_status st, failed;
  double s;
  int cmd;
  *have_cmd = 0;
  if (eval(&p->fk, fk_in, fk_out) != 0 || !FIN(p->ee_p_C, 3 * TIPQP_NEE) || !FIN(p->ee_R_C, 9 * TIPQP_NEE))
    return TIPQP_ERR_EVAL;
  ee_and_task(p, in, out);
  if ((st = qp_data(p, in)) != TIPQP_OK) return st;
  if ((st = solve(p, out)) == TIPQP_OK) {
    out->task_scale = 1.0;
    goto command;
  }
  if (!qp_failure(st)) return st;
  failed = st;
  /* upright first, then the path, then the schedule: slow down along the path before leaving it */
  if (TIPQP_API(priv_scale_task)(p, out, &s)) {
    out->task_scale = s;
    st = TIPQP_WARN_TASK_SCALED;
    goto command;
  }
  if (failed == TIPQP_ERR_QP_PRIMAL_INFEASIBLE && in->task_relax_weight > 0.0) {
    relax_task(p, in->task_relax_weight);
    /* From a cold start: the failed iterate is no guide. */
    TIPQP_API(priv_qp_reset)(p);
    if (solve(p, out) == TIPQP_OK) {
      st = TIPQP_WARN_TASK_RELAXED;
      goto command;
    }
  }
  if ((cmd = TIPQP_API(priv_safe_command)(p, in, out)) == TIPQP_CMD_NONE) return failed;
  st = cmd == TIPQP_CMD_SAFE ? failed : TIPQP_ERR_TIP_UNAVOIDABLE;
command:
  out->max_viol = max_violation(p);
  memcpy(out->qd, p->x, TIPQP_NQ * sizeof(double));
  *have_cmd = 1;
  return st;
}

static int monitor(tipqp_planner *p, const tipqp_step_input *in, tipqp_step_output *out) {
  const double *args[TIPQP_MONITOR_N_IN] = {
      [TIPQP_MONITOR_IN_Q] = in->q,     [TIPQP_MONITOR_IN_QD_PREV] = in->qd_prev, [TIPQP_MONITOR_IN_QD] = out->qd,
      [TIPQP_MONITOR_IN_G_C] = in->g_C, [TIPQP_MONITOR_IN_LOAD] = in->load,       [TIPQP_MONITOR_IN_CSP] = in->csp,
  };
  double *res[TIPQP_MONITOR_N_OUT] = {[TIPQP_MONITOR_OUT_U] = out->u,
                                      [TIPQP_MONITOR_OUT_F_S] = out->F_S,
                                      [TIPQP_MONITOR_OUT_ZMP] = out->zmp,
                                      [TIPQP_MONITOR_OUT_V_C] = out->V_C};
  return eval(&p->monitor, args, res) == 0 && FIN(out->u, TIPQP_NS) && FIN(out->F_S, 6) && FIN(out->zmp, 3) &&
         FIN(out->V_C, 6);
}

/* Distance of the worst tip-over indicator to its bound: -max_j u_j (the smallest |u_j| while all u_j <= 0). */
static double margin_of(const double *u) {
  double m = -u[0];
  int j;
  for (j = 1; j < TIPQP_NS; j++)
    if (-u[j] < m) m = -u[j];
  return m;
}

tipqp_status TIPQP_API(step)(tipqp_planner *p, const tipqp_step_input *in, tipqp_step_output *out) {
  tipqp_status st;
  int have_cmd;
  if (!TIPQP_API(priv_is_live)(p) || !in || !out || !outputs_present(out)) return TIPQP_ERR_NULL_ARG;
  clear_outputs(out);
  if (!inputs_present(in)) return TIPQP_ERR_NULL_ARG;
  if ((st = check_inputs(in)) != TIPQP_OK) {
    TIPQP_API(priv_fallback)(p, in, out->qd); /* inputs unusable: no generated function is run */
    return st;
  }
  st = plan(p, in, out, &have_cmd);
  if (st == TIPQP_OK || st == TIPQP_WARN_TASK_RELAXED || st == TIPQP_WARN_TASK_SCALED) {
    memcpy(p->last_safe, out->qd, TIPQP_NQ * sizeof(double));
    p->have_last_safe = 1;
  } else {
    if (!have_cmd) {
      TIPQP_API(priv_fallback)(p, in, out->qd);
      out->max_viol = 0.0;
    }
    if (qp_failure(st) || st == TIPQP_ERR_TIP_UNAVOIDABLE)
      TIPQP_API(priv_qp_reset)(p); /* do not warm-start the next step from a failed solve */
  }
  if (st == TIPQP_WARN_TASK_SCALED)
    TIPQP_API(priv_qp_reset)(p); /* the solver holds the last probe, maybe a rejected one */
  /* the monitor reports what the output command does, also for the fallback command */
  if (monitor(p, in, out)) {
    out->margin = margin_of(out->u);
    if (st == TIPQP_OK && in->tpc_on && in->margin_threshold > 0.0 && out->margin < in->margin_threshold)
      st = TIPQP_WARN_MARGIN_LOW;
  } else {
    memset(out->u, 0, TIPQP_NS * sizeof(double));
    memset(out->F_S, 0, 6 * sizeof(double));
    memset(out->zmp, 0, 3 * sizeof(double));
    memset(out->V_C, 0, 6 * sizeof(double));
    if (st == TIPQP_OK) {
      TIPQP_API(priv_fallback)(p, in, out->qd);
      st = TIPQP_ERR_EVAL;
    }
  }
  return st;
}
