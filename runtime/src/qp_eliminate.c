/* The diagonal form's QP with s = A_T qd - B_T substituted (generate/osqp_form.py), shared by the
 * OSQP backend, which always solves it (osqp_glue.c: its ADMM stalls where P's s block is 0), and
 * the DAQP backend, which solves it when P's s block is 0 (daqp_glue.c: there H is positive
 * definite in qd alone, where the diagonal form's is singular on s). With A_T = A[coupling rows,
 * qd columns], B_T their l = u, D = P's s diagonal and q_s = qlin[s]:
 *   P_el = P[qd, qd] + A_T' diag(D) A_T,    q_el = qlin[qd] + A_T' (q_s - D B_T),
 *   rows [task; A_T qd within B_T + the s bounds (the TPC); rates], A_el = A[rows < ROW_SBOUND, qd],
 * and x = [qd; A_T qd - B_T] from the solver's qd. The sums run over j in ascending order, as
 * osqp_form.eliminate's, so both planners give the solvers the same bits. */
#include <math.h>
#include <string.h>

#include "internal.h"

#define NQ TIPQP_NQ
#define NS TIPQP_NS
#define NT TIPQP_NTASK

/* B_T + an s bound v, the bound of A_T qd, clipped to the solvers' infinity; an s bound at or
 * beyond infinity (either sign) leaves the TPC row's bound on that side absent (absent = -inf for
 * a lower bound and +inf for an upper one, the contract of generate/osqp_form.py bounds). */
static double shifted(double b, double v, double absent, double inf) {
  if (fabs(v) >= inf) return absent;
  v += b;
  return v > inf ? inf : (v < -inf ? -inf : v);
}

void TIPQP_API(priv_el_bounds)(tipqp_planner *p) {
  tipqp_qp_el *e = &p->el;
  double inf = TIPQP_API(priv_qp_infty)();
  int i;
  for (i = 0; i < NT; i++) e->l[i] = p->qp_lo[i], e->u[i] = p->qp_hi[i];
  for (i = 0; i < NS; i++) {
    e->l[NT + i] = shifted(e->BT[i], p->qp_lo[TIPQP_ROW_SBOUND + i], -inf, inf);
    e->u[NT + i] = shifted(e->BT[i], p->qp_hi[TIPQP_ROW_SBOUND + i], inf, inf);
  }
  for (i = TIPQP_ROW_RATE; i < TIPQP_EL_M; i++) e->l[i] = p->qp_lo[i], e->u[i] = p->qp_hi[i];
}

int TIPQP_API(priv_el_s_cost_zero)(const tipqp_planner *p) {
  const casadi_int *spP = p->qp.fn->sparsity_out(TIPQP_QP_OUT_P);
  casadi_int k, end = SP_COL(spP, TIPQP_QP_N);
  for (k = SP_COL(spP, TIPQP_COL_S); k < end; k++)
    if (p->Px[k] != 0.0) return 0; /* only the diagonal in the s columns (memory.c diag_form_ok) */
  return 1;
}

int TIPQP_API(priv_el_substitute)(tipqp_planner *p) {
  const casadi_int *spP = p->qp.fn->sparsity_out(TIPQP_QP_OUT_P), *spA = p->qp.fn->sparsity_out(TIPQP_QP_OUT_A);
  tipqp_qp_el *e = &p->el;
  casadi_int r, c, k, end, n = 0;
  int j;
  memset(e->AT, 0, NS * NQ * sizeof(double));
  memset(e->W, 0, NQ * NQ * sizeof(double));
  for (c = 0; c < NQ; c++) {
    /* the column ends read once: they are calls into casadi_sparsity.c */
    for (k = SP_COL(spA, c), end = SP_COL(spA, c + 1); k < end && (r = SP_ROW(spA, k)) < TIPQP_EL_M; k++) {
      e->Ax[n++] = p->Ax[k]; /* A_el: the same entries in the same order */
      if (r >= TIPQP_ROW_COUPLE && r < TIPQP_ROW_RATE) e->AT[(r - TIPQP_ROW_COUPLE) * NQ + c] = p->Ax[k];
    }
    for (k = SP_COL(spP, c), end = SP_COL(spP, c + 1); k < end; k++) e->W[SP_ROW(spP, k) * NQ + c] = p->Px[k];
  }
  for (j = 0; j < NS; j++) {
    e->BT[j] = p->qp_lo[TIPQP_ROW_COUPLE + j];
    e->D[j] = 0.0;
    for (k = SP_COL(spP, TIPQP_COL_S + j), end = SP_COL(spP, TIPQP_COL_S + j + 1); k < end; k++)
      e->D[j] += p->Px[k]; /* the diagonal entry alone (memory.c diag_form_ok, osqp_glue.c s_structure_ok) */
  }
  for (c = 0; c < NQ; c++) {
    double qc = p->qlin[c];
    for (j = 0; j < NS; j++) qc += e->AT[j * NQ + c] * (p->qlin[TIPQP_COL_S + j] - e->D[j] * e->BT[j]);
    e->q[c] = qc;
    for (r = 0; r <= c; r++) {
      double w = 0.0;
      for (j = 0; j < NS; j++) w += e->D[j] * e->AT[j * NQ + r] * e->AT[j * NQ + c];
      e->W[r * NQ + c] += w;
    }
  }
  TIPQP_API(priv_el_bounds)(p);
  if (!TIPQP_API(priv_all_finite)(e->q, NQ)) return 0;
  for (c = 0; c < NQ; c++)
    for (r = 0; r <= c; r++)
      if (!isfinite(e->W[r * NQ + c])) return 0;
  return 1;
}

void TIPQP_API(priv_el_restore_x)(tipqp_planner *p, const double *qd) {
  const tipqp_qp_el *e = &p->el;
  int i, j;
  for (i = 0; i < NQ; i++) p->x[i] = qd[i];
  for (j = 0; j < NS; j++) {
    double s = -e->BT[j];
    for (i = 0; i < NQ; i++) s += e->AT[j * NQ + i] * p->x[i];
    p->x[TIPQP_COL_S + j] = s;
  }
}
