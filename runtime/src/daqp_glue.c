/* The planner's QP in DAQP's dense form (qp_daqp.h), in one of two forms, each with its own
 * workspace in the planner's block.
 *
 * The diagonal form (P's s block not 0: lambda > 0): CasADi's rows are [task; coupling; rate
 * bounds; s bounds] with A the identity of all QP_N variables from TIPQP_ROW_RATE on; DAQP's are
 * [those as simple bounds; task; coupling], so CasADi row r < TIPQP_ROW_RATE is DAQP's general
 * row r and CasADi row TIPQP_ROW_RATE + j is the simple bound of x_j (a rate bound for qd, the
 * TPC for s). H is P's upper triangle mirrored, row-major: diagonal unless the task is relaxed.
 *
 * The eliminated form (every entry of P's s block 0: lambda = 0, the safe command's distance
 * cost): s = A_T qd - B_T substituted (qp_eliminate.c, as OSQP's), n = NQ, H = P_el = P[qd, qd]
 * (the fill A_T' diag(D) A_T is 0), positive definite, rows [rate bounds (simple); task; TPC
 * A_T qd within B_T + the s bounds (general inequalities)], p->x = [qd; A_T qd - B_T]. In the
 * diagonal form that H is singular on s, and DAQP's semi-proximal path took a median of 4
 * iterations per step (binding_static_tpc) where this form takes 1; the optimum is the same.
 *
 * In both the task rows (lo == hi), and the coupling rows of the diagonal form, are DAQP
 * equalities, kept in the active set; a relaxed task (bounds +-1e30) is absent. A warm start
 * belongs to the form it came from: a full update that changes the form resets both workspaces. */
#include <math.h>
#include <string.h>

#include "internal.h"

#define NV TIPQP_QP_N
#define NG (TIPQP_QP_M - TIPQP_QP_N)   /* the diagonal form's general rows: the task and coupling rows */
#define EL_NG (TIPQP_NTASK + TIPQP_NS) /* the eliminated form's general rows: the task and TPC rows */
#define EL_M (TIPQP_NQ + EL_NG)

/* primal_tol: qp_daqp.c's default (1e-12) on DAQP's normalised rows. tol_abs and tol_rel set the
 * tolerance tol = tol_abs + tol_rel S of step.c's tightening (2 tol on the rate bounds, 3 tol on the
 * s bounds) and row_tol = tol, what a re-solve may use: an active row is met to rounding and an inactive one within
 * primal_tol on its normalised row. Measured in the diagonal form (qp_daqp.c refines the short
 * proximal solves of lambda = 0; now solved in the eliminated form), the largest excess of a step over its tightened
 * rows (prim_res) is 7.1e-15 (fig7), 1.4e-14 (fig9_posture), 1.1e-14 (binding_reach_tpc), 7.1e-15 (binding_static_tpc),
 * 800x below row_tol (1.1e-11); the tightening (2.2e-11 on the rate bounds, 3.4e-11 on the s bounds) moves the optimum
 * by less than OSQP's own tolerance (eps 1e-10). tipqp.interface holds the same numbers. */
#define DAQP_PRIMAL_TOL 1e-12
#define DAQP_TOL_ABS 1e-11
#define DAQP_TOL_REL 1e-13
/* solve_widened's band at most: row_tol grows with the data (1e-13 S), and a step solved on the
 * widened rows is to meet its task within 1e-9 as any other solved step. */
#define DAQP_TASK_BAND_MAX 5e-10

int TIPQP_API(priv_daqp_pattern_ok)(const casadi_int *spA) {
  casadi_int k, r, c, seen[NV];
  if (TIPQP_QP_M - TIPQP_ROW_RATE != NV || spA[1] != NV) return 0; /* rate and s bounds: one per variable */
  memset(seen, 0, sizeof seen);
  for (c = 0; c < NV; c++)
    for (k = SP_COL(spA, c); k < SP_COL(spA, c + 1); k++) {
      if ((r = SP_ROW(spA, k)) < TIPQP_ROW_RATE) continue;
      if (r - TIPQP_ROW_RATE != c) return 0; /* a bound row must be the identity row of its variable */
      seen[c]++;
    }
  for (c = 0; c < NV; c++)
    if (seen[c] != 1) return 0;
  return 1;
}

size_t TIPQP_API(priv_daqp_bytes)(int form) {
  return form == TIPQP_DAQP_FORM_EL ? tipqp_daqp_size(TIPQP_NQ, EL_M, TIPQP_NQ) : tipqp_daqp_size(NV, TIPQP_QP_M, NV);
}

int TIPQP_API(priv_daqp_assign)(tipqp_planner *p) {
  tipqp_daqp_settings s;
  tipqp_daqp_default_settings(&s);
  s.primal_tol = DAQP_PRIMAL_TOL;
  p->daqp = tipqp_daqp_assign(p->daqp_mem, p->daqp_bytes, NV, TIPQP_QP_M, NV, &s);
  p->daqp_el = tipqp_daqp_assign(p->daqp_el_mem, p->daqp_el_bytes, TIPQP_NQ, EL_M, TIPQP_NQ, &s);
  p->daqp_form = TIPQP_DAQP_FORM_NONE;
  return p->daqp != NULL && p->daqp_el != NULL;
}

void TIPQP_API(priv_daqp_unassign)(tipqp_planner *p) {
  if (p->daqp_mem) tipqp_daqp_unassign(p->daqp_mem, p->daqp_bytes);
  if (p->daqp_el_mem) tipqp_daqp_unassign(p->daqp_el_mem, p->daqp_el_bytes);
  p->daqp = p->daqp_el = NULL;
}

/* The workspace of the form of the last full update. */
static tipqp_daqp *workspace(const tipqp_planner *p) {
  return p->daqp_form == TIPQP_DAQP_FORM_EL ? p->daqp_el : p->daqp;
}

void TIPQP_API(priv_daqp_tolerance)(double *tol_abs, double *tol_rel) {
  *tol_abs = DAQP_TOL_ABS;
  *tol_rel = DAQP_TOL_REL;
}

/* DAQP's bounds of general row i from its lo, hi: an equality when lo == hi is finite. */
static void general_row(tipqp_daqp_data *d, int i, double lo, double hi, double inf) {
  d->lo[i] = lo, d->hi[i] = hi;
  d->eq[i] = lo == hi && fabs(lo) < inf;
}

/* The eliminated form's bounds from p->el's (rows [task; TPC; rates]): the rates are the simple
 * bounds, the task and TPC rows the general rows. */
static void el_daqp_bounds(tipqp_planner *p) {
  tipqp_daqp_data d = tipqp_daqp_arrays(p->daqp_el);
  const tipqp_qp_el *e = &p->el;
  double inf = TIPQP_API(priv_qp_infty)();
  int i;
  for (i = 0; i < TIPQP_NQ; i++) d.lo[i] = e->l[TIPQP_ROW_RATE + i], d.hi[i] = e->u[TIPQP_ROW_RATE + i];
  for (i = 0; i < EL_NG; i++) general_row(&d, TIPQP_NQ + i, e->l[i], e->u[i], inf);
}

/* Only l and u changed (task-scaling probes, least-tip shifts of the s bounds): mapped in the form
 * of the last full update (in the eliminated form B_T, which a bounds-only change never moves,
 * is the last substitution's). */
int TIPQP_API(priv_daqp_update_bounds)(tipqp_planner *p) {
  tipqp_daqp_data d;
  double inf = TIPQP_API(priv_qp_infty)();
  int i;
  if (p->daqp_form == TIPQP_DAQP_FORM_EL) {
    TIPQP_API(priv_el_bounds)(p);
    el_daqp_bounds(p);
    return 0;
  }
  d = tipqp_daqp_arrays(p->daqp);
  for (i = 0; i < NV; i++) d.lo[i] = p->qp_lo[TIPQP_ROW_RATE + i], d.hi[i] = p->qp_hi[TIPQP_ROW_RATE + i];
  for (i = 0; i < NG; i++) general_row(&d, NV + i, p->qp_lo[i], p->qp_hi[i], inf);
  return 0;
}

/* 1 if A's rows from TIPQP_ROW_RATE on are not the identity's values (DAQP takes them as simple bounds). */
static int update_diag(tipqp_planner *p) {
  const casadi_int *spP = p->qp.fn->sparsity_out(TIPQP_QP_OUT_P), *spA = p->qp.fn->sparsity_out(TIPQP_QP_OUT_A);
  tipqp_daqp_data d = tipqp_daqp_arrays(p->daqp);
  casadi_int k, r, c, end;
  memset(d.H, 0, (size_t)NV * NV * sizeof(double));
  for (c = 0; c < NV; c++)
    for (k = SP_COL(spP, c), end = SP_COL(spP, c + 1); k < end; k++) {
      r = SP_ROW(spP, k);
      d.H[r * NV + c] = d.H[c * NV + r] = p->Px[k];
    }
  memcpy(d.f, p->qlin, NV * sizeof(double));
  memset(d.A, 0, (size_t)NG * NV * sizeof(double));
  for (c = 0; c < NV; c++)
    for (k = SP_COL(spA, c), end = SP_COL(spA, c + 1); k < end; k++) {
      if ((r = SP_ROW(spA, k)) < TIPQP_ROW_RATE)
        d.A[r * NV + c] = p->Ax[k];
      else if (p->Ax[k] != 1.0)
        return 1;
    }
  return TIPQP_API(priv_daqp_update_bounds)(p);
}

/* H = P_el mirrored, f = q_el, A = [task rows; A_T] on qd (CasADi's rows below TIPQP_ROW_RATE in
 * the qd columns, the same indices); 1 if the rate rows are not the identity's values or the
 * substitution overflowed (finite data, as osqp_glue.c refuses it). */
static int update_el(tipqp_planner *p) {
  const casadi_int *spA = p->qp.fn->sparsity_out(TIPQP_QP_OUT_A);
  tipqp_daqp_data d = tipqp_daqp_arrays(p->daqp_el);
  const double *W = p->el.W;
  casadi_int k, r, c, end;
  if (!TIPQP_API(priv_el_substitute)(p)) return 1;
  for (r = 0; r < TIPQP_NQ; r++)
    for (c = r; c < TIPQP_NQ; c++) d.H[r * TIPQP_NQ + c] = d.H[c * TIPQP_NQ + r] = W[r * TIPQP_NQ + c];
  memcpy(d.f, p->el.q, TIPQP_NQ * sizeof(double));
  memset(d.A, 0, (size_t)EL_NG * TIPQP_NQ * sizeof(double));
  for (c = 0; c < TIPQP_NQ; c++)
    for (k = SP_COL(spA, c), end = SP_COL(spA, c + 1); k < end; k++) {
      if ((r = SP_ROW(spA, k)) < TIPQP_ROW_RATE)
        d.A[r * TIPQP_NQ + c] = p->Ax[k];
      else if (p->Ax[k] != 1.0)
        return 1;
    }
  el_daqp_bounds(p);
  return 0;
}

int TIPQP_API(priv_daqp_update)(tipqp_planner *p) {
  int form = TIPQP_API(priv_el_s_cost_zero)(p) ? TIPQP_DAQP_FORM_EL : TIPQP_DAQP_FORM_DIAG;
  if (form != p->daqp_form) { /* the other form's active set is no start for this one */
    tipqp_daqp_reset(p->daqp);
    tipqp_daqp_reset(p->daqp_el);
    p->daqp_form = form;
  }
  return form == TIPQP_DAQP_FORM_EL ? update_el(p) : update_diag(p);
}

void TIPQP_API(priv_daqp_reset)(tipqp_planner *p) {
  tipqp_daqp_reset(p->daqp);
  tipqp_daqp_reset(p->daqp_el);
}

/* The largest violation of qp_lo <= A x <= qp_hi (CasADi's rows, as OSQP's prim_res measures them);
 * 0 when x is not finite (no residual to report; the step reports QP_NONFINITE). */
static double row_violation(tipqp_planner *p) {
  double v = 0.0;
  int i;
  if (!TIPQP_API(priv_all_finite)(p->x, NV)) return 0.0;
  TIPQP_API(priv_sp_mv)(p->qp.fn->sparsity_out(TIPQP_QP_OUT_A), p->Ax, p->x, p->Ax_qd);
  for (i = 0; i < TIPQP_QP_M; i++) v = fmax(v, fmax(p->qp_lo[i] - p->Ax_qd[i], p->Ax_qd[i] - p->qp_hi[i]));
  return v;
}

/* DAQP refuses equalities that its active ones imply only beyond primal_tol (1e-12 on its
 * normalised rows): DAQP_EXIT_OVERDETERMINED_INITIAL from daqp_activate_constraints. A singular
 * task Jacobian gives that for a twist consistent to rounding or a little more (an omms
 * configuration with rank(J) = 11 of 12: a twist J v solves, the same twist off J's range by
 * 1e-13 is refused; OSQP solves it to 1.7e-11 up to an inconsistency of about 1e-10). Flagged
 * or not, a row with lo == hi stays an equality (DAQP marks it AUTO_EQUALITY), so the re-solve
 * widens each task row to [t - w, t + w], w = row_tol / 2 (at most DAQP_TASK_BAND_MAX): an
 * inequality row, which DAQP's dual active set takes in or leaves like any other. A solution
 * meets it within w where it is active, within w and primal_tol where not (5.0e-12 and 5.6e-12
 * of row_tol 1.0e-11 measured): inside the row_tol every probe is accepted by. Cold, as a probe;
 * the next solve is cold too (this active set has inequality rows where the next has equalities).
 * Only the task rows are widened, the first general rows in either form (ms = the simple bounds):
 * each coupling row has its own -s_j, so they are independent of each other and of the task rows
 * whatever J is, and the eliminated form's TPC rows are inequalities. Returns DAQP's status. */
static tipqp_daqp_status solve_widened(tipqp_planner *p, int ms, tipqp_daqp_info *info) {
  tipqp_daqp *ws = workspace(p);
  tipqp_daqp_data d = tipqp_daqp_arrays(ws);
  double w = fmin(0.5 * p->row_tol, DAQP_TASK_BAND_MAX);
  tipqp_daqp_status st;
  int i;
  for (i = ms; i < ms + TIPQP_NTASK; i++)
    if (d.eq[i]) d.lo[i] -= w, d.hi[i] += w, d.eq[i] = 0;
  st = tipqp_daqp_solve(ws, 0, p->x, NULL, info);
  TIPQP_API(priv_daqp_update_bounds)(p);
  tipqp_daqp_reset(ws);
  return st;
}

/* Warm from the last optimal solve's active set of the same form unless reset since (qp_daqp.c
 * keeps it). The eliminated form's x is qd (DAQP writes p->x[:NQ]); p->x is then [qd; A_T qd - B_T]. */
void TIPQP_API(priv_daqp_solve)(tipqp_planner *p, tipqp_qp_result *r) {
  tipqp_daqp_info info = {0, 0, 0, 0};
  int iter, el = p->daqp_form == TIPQP_DAQP_FORM_EL;
  r->mapped = (int)tipqp_daqp_solve(workspace(p), 1, p->x, NULL, &info);
  iter = info.iter;
  if (r->mapped == TIPQP_DAQP_OVERDETERMINED) {
    r->mapped = (int)solve_widened(p, el ? TIPQP_NQ : NV, &info);
    iter += info.iter;
  }
  if (el) TIPQP_API(priv_el_restore_x)(p, p->x);
  r->solve_flag = 0;
  r->status_val = info.exitflag;
  r->iter = iter;
  r->prim_res = row_violation(p);
  r->dual_res = 0.0;
}

/* planner.h's QP statuses for DAQP's outcomes (the issue 16 contract; "optimal inexact", a row left
 * beyond primal_tol, is "other"); a non-finite x is step()'s check (QP_NONFINITE). */
tipqp_status TIPQP_API(priv_daqp_status_map)(const tipqp_qp_result *r) {
  switch ((tipqp_daqp_status)r->mapped) {
    case TIPQP_DAQP_OPTIMAL:
      return TIPQP_OK;
    case TIPQP_DAQP_INFEASIBLE:
      return TIPQP_ERR_QP_PRIMAL_INFEASIBLE;
    case TIPQP_DAQP_UNBOUNDED:
      return TIPQP_ERR_QP_DUAL_INFEASIBLE;
    case TIPQP_DAQP_ITER_LIMIT:
    case TIPQP_DAQP_CYCLING:
      return TIPQP_ERR_QP_MAX_ITER;
    default:
      return TIPQP_ERR_QP_OTHER;
  }
}
