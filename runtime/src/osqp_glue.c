/* The only runtime file that includes OSQP's headers: pattern check, reset, update, solve.
 * It reads OSQP's private workspace types (types.h) to compare the generated CSC patterns with
 * CasADi's; the OSQP include folders are SYSTEM includes so -Werror applies to this file only.
 *
 * OSQP solves the diagonal form with s eliminated (qp_eliminate.c, shared with DAQP's
 * eliminated form). In x = [qd; s] P's s block is 2 lambda, 0 at
 * lambda = 0, and there OSQP's ADMM stalls (binding_static_tpc: max_iter 4000 in 96-98 of 400
 * QPs, where the old form solved all 400). With s = A_T qd - B_T substituted the QP is the old
 * form's, in qd only (A_T = A[coupling rows, qd columns], B_T their l = u, D = P's s diagonal,
 * q_s = qlin[s]):
 *   P_el = P[qd, qd] + A_T' diag(D) A_T,    q_el = qlin[qd] + A_T' (q_s - D B_T),
 *   rows [task; A_T qd within B_T + the s bounds (the TPC); rates], A_el = A[rows < ROW_SBOUND, qd],
 * and p->x = [qd; A_T qd - B_T] from OSQP's qd: the coupling rows hold to rounding, the s bounds
 * within OSQP's tolerance on the TPC rows. The rest of the runtime sees only the diagonal form.
 * P_el's pattern is triu(struct P[qd, qd] + struct(A_T)' struct(A_T)), A_el's the CasADi entries of
 * those rows and columns in their order; generate writes OSQP's workspace with them
 * (generate/osqp_form.py) and init checks them here. */
#include <math.h>
#include <string.h>

#include "tipqp_osqp_config.h"

#include "osqp.h"
#include "algebra_impl.h"
#include "types.h"
#include TIPQP_OSQP_WORKSPACE_H

#include "internal.h"

#define S (TIPQP_OSQP_SOLVER)
#define NQ TIPQP_NQ
#define NS TIPQP_NS
#define NT TIPQP_NTASK

/* 1 if (r, c), r <= c < NQ, is in P_el's pattern: P's own qd entry or a coupling row in both columns. */
static int el_has(const casadi_int *spP, const casadi_int *spA, casadi_int r, casadi_int c) {
  int j;
  if (TIPQP_API(priv_sp_has)(spP, r, c)) return 1;
  for (j = 0; j < NS; j++)
    if (TIPQP_API(priv_sp_has)(spA, NT + j, r) && TIPQP_API(priv_sp_has)(spA, NT + j, c)) return 1;
  return 0;
}

/* What the substitution relies on beyond memory.c's checks: s enters the cost through P's diagonal
 * only (no qd-s or s-s cross term to carry over) and every coupling row holds its own -s_j. */
static int s_structure_ok(const casadi_int *spP, const casadi_int *spA) {
  casadi_int c, k;
  int j;
  for (c = TIPQP_COL_S; c < TIPQP_QP_N; c++)
    for (k = SP_COL(spP, c); k < SP_COL(spP, c + 1); k++)
      if (SP_ROW(spP, k) != c) return 0;
  for (j = 0; j < NS; j++)
    if (!TIPQP_API(priv_sp_has)(spA, TIPQP_ROW_COUPLE + j, TIPQP_COL_S + j)) return 0;
  return 1;
}

/* OSQP's workspace holds exactly P_el's and A_el's patterns, computed from CasADi's spP and spA. */
int TIPQP_API(priv_osqp_pattern_ok)(const casadi_int *spP, const casadi_int *spA) {
  const OSQPData *d = S.work->data;
  const OSQPCscMatrix *P = d->P->csc, *A = d->A->csc;
  casadi_int r, c, k, ka;
  if (d->n != NQ || d->m != TIPQP_OSQP_M || P->m != NQ || P->n != NQ || A->m != TIPQP_OSQP_M || A->n != NQ) return 0;
  if (spP[0] != TIPQP_QP_N || spP[1] != TIPQP_QP_N || spA[0] != TIPQP_QP_M || spA[1] != TIPQP_QP_N) return 0;
  if (!s_structure_ok(spP, spA) || P->p[0] != 0 || A->p[0] != 0) return 0;
  for (c = 0; c < NQ; c++) {
    k = P->p[c];
    for (r = 0; r <= c; r++) {
      if (!el_has(spP, spA, r, c)) continue;
      if (k >= P->p[c + 1] || P->i[k] != r) return 0;
      k++;
    }
    if (k != P->p[c + 1]) return 0;
    k = A->p[c];
    for (ka = SP_COL(spA, c); ka < SP_COL(spA, c + 1) && SP_ROW(spA, ka) < TIPQP_OSQP_M; ka++) {
      if (k >= A->p[c + 1] || A->i[k] != SP_ROW(spA, ka)) return 0;
      k++;
    }
    if (k != A->p[c + 1]) return 0;
  }
  return 1;
}

/* Zero iterates and the generated rho, so every init starts from the same solver state. */
void TIPQP_API(priv_osqp_reset)(void) {
  osqp_cold_start(&S);
  if (S.settings->rho != TIPQP_OSQP_RHO) (void)osqp_update_rho(&S, TIPQP_OSQP_RHO);
}

double TIPQP_API(priv_osqp_infty)(void) {
  return OSQP_INFTY;
}

void TIPQP_API(priv_osqp_eps)(double *eps_abs, double *eps_rel) {
  *eps_abs = S.settings->eps_abs;
  *eps_rel = S.settings->eps_rel;
}

/* P_el's values in OSQP's CSC order from the dense upper triangle qp_eliminate.c forms. */
static void gather_P(tipqp_planner *p) {
  const OSQPCscMatrix *Pel = S.work->data->P->csc;
  tipqp_qp_el *e = &p->el;
  casadi_int c, k;
  for (c = 0; c < NQ; c++)
    for (k = Pel->p[c]; k < Pel->p[c + 1]; k++) e->Px[k] = e->W[Pel->i[k] * NQ + c];
}

/* All values of P and A (unscale, replace, rescale, refactor), then q, l, u; OSQP's error code,
 * or -1 when the substitution overflowed (D = 2 lambda near the double range times A_T'A_T or
 * B_T): finite diagonal-form data can give an infinite P_el or q_el, which OSQP is not given.
 * OSQP's Ruiz scaling also looks at the stored q (cost scaling), which at that point is the
 * previous step's q passed through the old scaling: the solver state would then depend on the
 * history in its last bits. Zeroing q first makes every update a function of this step's data. */
int TIPQP_API(priv_osqp_update)(tipqp_planner *p) {
  static const OSQPFloat zeros[NQ] = {0.0};
  const OSQPData *d = S.work->data;
  OSQPInt e;
  if (!TIPQP_API(priv_el_substitute)(p)) return -1;
  gather_P(p);
  e = osqp_update_data_vec(&S, zeros, OSQP_NULL, OSQP_NULL);
  if (!e) e = osqp_update_data_mat(&S, p->el.Px, OSQP_NULL, d->P->csc->p[NQ], p->el.Ax, OSQP_NULL, d->A->csc->p[NQ]);
  if (!e) e = osqp_update_data_vec(&S, p->el.q, p->el.l, p->el.u);
  return (int)e;
}

int TIPQP_API(priv_osqp_update_bounds)(tipqp_planner *p) {
  TIPQP_API(priv_el_bounds)(p);
  return (int)osqp_update_data_vec(&S, OSQP_NULL, p->el.l, p->el.u);
}

void TIPQP_API(priv_osqp_solve)(tipqp_planner *p, tipqp_qp_result *r) {
  r->solve_flag = (int)osqp_solve(&S);
  r->status_val = (int)S.info->status_val;
  r->iter = (int)S.info->iter;
  r->prim_res = S.info->prim_res;
  r->dual_res = S.info->dual_res;
  TIPQP_API(priv_el_restore_x)(p, S.solution->x);
}

/* Only OSQP_SOLVED is accepted: "solved inaccurate" meets only 10x the tolerances. */
tipqp_status TIPQP_API(priv_osqp_status_map)(const tipqp_qp_result *r) {
  if (r->solve_flag != 0) return TIPQP_ERR_QP_OTHER;
  switch (r->status_val) {
    case OSQP_SOLVED:
      return TIPQP_OK;
    case OSQP_SOLVED_INACCURATE:
    case OSQP_MAX_ITER_REACHED:
      return TIPQP_ERR_QP_MAX_ITER;
    case OSQP_PRIMAL_INFEASIBLE:
    case OSQP_PRIMAL_INFEASIBLE_INACCURATE:
      return TIPQP_ERR_QP_PRIMAL_INFEASIBLE;
    case OSQP_DUAL_INFEASIBLE:
    case OSQP_DUAL_INFEASIBLE_INACCURATE:
      return TIPQP_ERR_QP_DUAL_INFEASIBLE;
    default:
      return TIPQP_ERR_QP_OTHER;
  }
}
