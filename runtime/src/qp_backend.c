/* The QP solver behind every solve of the step (the main solve, the task-scaling probes, the
 * relaxed re-solve, the safe command and the least-tip bisection): the planner's backend,
 * OSQP (osqp_glue.c, its generated static workspace, on the QP with s eliminated) or DAQP
 * (daqp_glue.c, a workspace in the planner's block). Both get the same data from p (the diagonal
 * form) and leave their solution x = [qd; s] in p->x. */
#include "internal.h"

int TIPQP_API(priv_qp_pattern_ok)(const casadi_int *spP, const casadi_int *spA) {
  return TIPQP_API(priv_osqp_pattern_ok)(spP, spA) && TIPQP_API(priv_daqp_pattern_ok)(spA);
}

/* OSQP_INFTY and DAQP_INF are both 1e30 (checked where each solver's header is seen). */
double TIPQP_API(priv_qp_infty)(void) {
  return TIPQP_API(priv_osqp_infty)();
}

void TIPQP_API(priv_qp_tolerance)(const tipqp_planner *p, double *tol_abs, double *tol_rel) {
  if (p->backend == TIPQP_BACKEND_DAQP)
    TIPQP_API(priv_daqp_tolerance)(tol_abs, tol_rel);
  else
    TIPQP_API(priv_osqp_eps)(tol_abs, tol_rel);
}

int TIPQP_API(priv_qp_update)(tipqp_planner *p) {
  if (p->backend == TIPQP_BACKEND_DAQP) return TIPQP_API(priv_daqp_update)(p);
  return TIPQP_API(priv_osqp_update)(p);
}

int TIPQP_API(priv_qp_update_bounds)(tipqp_planner *p) {
  if (p->backend == TIPQP_BACKEND_DAQP) return TIPQP_API(priv_daqp_update_bounds)(p);
  return TIPQP_API(priv_osqp_update_bounds)(p);
}

void TIPQP_API(priv_qp_reset)(tipqp_planner *p) {
  if (p->backend == TIPQP_BACKEND_DAQP)
    TIPQP_API(priv_daqp_reset)(p);
  else
    TIPQP_API(priv_osqp_reset)();
}

void TIPQP_API(priv_qp_solve)(tipqp_planner *p, tipqp_qp_result *r) {
  if (p->backend == TIPQP_BACKEND_DAQP)
    TIPQP_API(priv_daqp_solve)(p, r);
  else
    TIPQP_API(priv_osqp_solve)(p, r);
}

tipqp_status TIPQP_API(priv_qp_status_map)(const tipqp_planner *p, const tipqp_qp_result *r) {
  if (p->backend == TIPQP_BACKEND_DAQP) return TIPQP_API(priv_daqp_status_map)(r);
  return TIPQP_API(priv_osqp_status_map)(r);
}

/* Switching resets both solvers, so the next step starts cold whichever it runs on. */
tipqp_status TIPQP_API(set_backend)(tipqp_planner *p, tipqp_backend b) {
  if (!TIPQP_API(priv_is_live)(p)) return TIPQP_ERR_NULL_ARG;
  if ((int)b < 0 || (int)b >= TIPQP_BACKEND_COUNT) return TIPQP_ERR_INPUT_RANGE;
  p->backend = b;
  TIPQP_API(priv_osqp_reset)();
  TIPQP_API(priv_daqp_reset)(p);
  return TIPQP_OK;
}

tipqp_backend TIPQP_API(backend)(const tipqp_planner *p) {
  return TIPQP_API(priv_is_live)(p) ? p->backend : TIPQP_BACKEND_OSQP;
}
