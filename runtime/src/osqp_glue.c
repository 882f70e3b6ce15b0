/* The only runtime file that includes OSQP's headers: pattern check, reset, update, solve.
 * It reads OSQP's private workspace types (types.h) to compare the generated CSC patterns with
 * CasADi's; the OSQP include folders are SYSTEM includes so -Werror applies to this file only. */
#include "tipqp_osqp_config.h"

#include "osqp.h"
#include "algebra_impl.h"
#include "types.h"
#include TIPQP_OSQP_WORKSPACE_H

#include "internal.h"

#define S (TIPQP_OSQP_SOLVER)

/* 1 if the CasADi pattern sp equals the CSC matrix M entry for entry (same order). */
static int same_pattern(const casadi_int *sp, const OSQPCscMatrix *M) {
  casadi_int nnz = TIPQP_API(priv_sp_nnz)(sp), k, r, c;
  if (M->m != sp[0] || M->n != sp[1] || M->p[M->n] != nnz) return 0;
  for (k = 0; k < nnz; k++) {
    TIPQP_API(priv_sp_entry)(sp, k, &r, &c);
    if (M->i[k] != r || k < M->p[c] || k >= M->p[c + 1]) return 0;
  }
  return 1;
}

int TIPQP_API(priv_osqp_pattern_ok)(const casadi_int *spP, const casadi_int *spA) {
  const OSQPData *d = S.work->data;
  if (d->n != TIPQP_QP_N || d->m != TIPQP_QP_M) return 0;
  return same_pattern(spP, d->P->csc) && same_pattern(spA, d->A->csc);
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

/* All values of P and A (unscale, replace, rescale, refactor), then q, l, u; OSQP's error code.
 * OSQP's Ruiz scaling also looks at the stored q (cost scaling), which at that point is the
 * previous step's q passed through the old scaling: the solver state would then depend on the
 * history in its last bits. Zeroing q first makes every update a function of this step's data. */
int TIPQP_API(priv_osqp_update)(const double *Px, const double *Ax, const double *q, const double *l, const double *u) {
  static const OSQPFloat zeros[TIPQP_QP_N] = {0.0};
  OSQPInt e = osqp_update_data_vec(&S, zeros, OSQP_NULL, OSQP_NULL);
  if (!e) e = osqp_update_data_mat(&S, Px, OSQP_NULL, TIPQP_P_NNZ, Ax, OSQP_NULL, TIPQP_A_NNZ);
  if (!e) e = osqp_update_data_vec(&S, q, l, u);
  return (int)e;
}

int TIPQP_API(priv_osqp_update_bounds)(const double *l, const double *u) {
  return (int)osqp_update_data_vec(&S, OSQP_NULL, l, u);
}

void TIPQP_API(priv_osqp_solve)(double *x, tipqp_qp_result *r) {
  int i;
  r->solve_flag = (int)osqp_solve(&S);
  r->status_val = (int)S.info->status_val;
  r->iter = (int)S.info->iter;
  r->prim_res = S.info->prim_res;
  r->dual_res = S.info->dual_res;
  for (i = 0; i < TIPQP_QP_N; i++) x[i] = S.solution->x[i];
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
