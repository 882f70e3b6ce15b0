/* memory_size and init: the planner and all its work arrays (DAQP's two workspaces too) are carved from
 * one caller block, and the generated functions are checked against robot.h and OSQP's generated
 * matrices. */
#include <stdint.h>
#include <string.h>

#include "internal.h"

#define TIPQP_ALIGN 16u /* >= alignment of double, pointers and long long on the targets we build for */

typedef struct cursor {
  unsigned char *base; /* NULL: only measure */
  size_t off;
} cursor;

static void *take(cursor *c, size_t bytes) {
  void *p = c->base ? c->base + c->off : NULL;
  c->off += (bytes + TIPQP_ALIGN - 1) / TIPQP_ALIGN * TIPQP_ALIGN;
  return p;
}

static const tipqp_casadi_fn *fn_of(int i) {
  return i == 0 ? &TIPQP_FN_QP : (i == 1 ? &TIPQP_FN_MONITOR : &TIPQP_FN_FK);
}

/* Walks the layout once: with c->base == NULL it only measures, else it assigns p's pointers. */
static void carve(cursor *c, const tipqp_layout *L, tipqp_planner *p) {
  tipqp_fn_ws *ws[3];
  int i;
  if (p) {
    ws[0] = &p->qp;
    ws[1] = &p->monitor;
    ws[2] = &p->fk;
  }
  for (i = 0; i < 3; i++) {
    const casadi_real **arg = take(c, (size_t)L->sz_arg[i] * sizeof(*arg));
    casadi_real **res = take(c, (size_t)L->sz_res[i] * sizeof(*res));
    casadi_int *iw = take(c, (size_t)L->sz_iw[i] * sizeof(*iw));
    casadi_real *w = take(c, (size_t)L->sz_w[i] * sizeof(*w));
    if (p) *ws[i] = (tipqp_fn_ws){.fn = fn_of(i), .arg = arg, .res = res, .iw = iw, .w = w};
  }
  double *d[] = {
      take(c, TIPQP_P_NNZ * sizeof(double)),   take(c, TIPQP_QP_N * sizeof(double)),
      take(c, TIPQP_A_NNZ * sizeof(double)),   take(c, TIPQP_QP_M * sizeof(double)),
      take(c, TIPQP_QP_M * sizeof(double)),    take(c, TIPQP_NTASK * sizeof(double)),
      take(c, TIPQP_QP_N * sizeof(double)),    take(c, TIPQP_QP_M * sizeof(double)),
      take(c, 3 * TIPQP_NEE * sizeof(double)), take(c, 9 * TIPQP_NEE * sizeof(double)),
      take(c, TIPQP_NQ * sizeof(double)),      take(c, TIPQP_NTASK * TIPQP_NQ * sizeof(double)),
      take(c, TIPQP_QP_N * sizeof(double)),    take(c, TIPQP_QP_N * sizeof(double)),
      take(c, TIPQP_NS * sizeof(double)),
  };
  double *el[] = {/* the QP with s eliminated (tipqp_qp_el, qp_eliminate.c) */
                  take(c, TIPQP_NQ * TIPQP_NQ * sizeof(double)),
                  take(c, TIPQP_EL_P_MAX * sizeof(double)),
                  take(c, TIPQP_A_NNZ * sizeof(double)),
                  take(c, TIPQP_NQ * sizeof(double)),
                  take(c, TIPQP_EL_M * sizeof(double)),
                  take(c, TIPQP_EL_M * sizeof(double)),
                  take(c, TIPQP_NS * TIPQP_NQ * sizeof(double)),
                  take(c, TIPQP_NS * sizeof(double)),
                  take(c, TIPQP_NS * sizeof(double))};
  void *daqp = take(c, TIPQP_API(priv_daqp_bytes)(TIPQP_DAQP_FORM_DIAG));
  void *daqp_el = take(c, TIPQP_API(priv_daqp_bytes)(TIPQP_DAQP_FORM_EL));
  if (p) {
    p->daqp_mem = daqp, p->daqp_bytes = TIPQP_API(priv_daqp_bytes)(TIPQP_DAQP_FORM_DIAG);
    p->daqp_el_mem = daqp_el, p->daqp_el_bytes = TIPQP_API(priv_daqp_bytes)(TIPQP_DAQP_FORM_EL);
    p->Px = d[0], p->qlin = d[1], p->Ax = d[2], p->qp_lo = d[3], p->qp_hi = d[4], p->task_vel = d[5];
    p->x = d[6], p->Ax_qd = d[7], p->ee_p_C = d[8], p->ee_R_C = d[9], p->last_safe = d[10];
    p->Jd = d[11], p->xbest = d[12], p->cmd = d[13], p->tpc_hi = d[14];
    p->el = (tipqp_qp_el){
        .W = el[0], .Px = el[1], .Ax = el[2], .q = el[3], .l = el[4], .u = el[5], .AT = el[6], .BT = el[7], .D = el[8]};
  }
}

void TIPQP_API(priv_layout)(tipqp_layout *L) {
  int i;
  for (i = 0; i < 3; i++) {
    L->sz_arg[i] = L->sz_res[i] = L->sz_iw[i] = L->sz_w[i] = 0;
    if (fn_of(i)->work(&L->sz_arg[i], &L->sz_res[i], &L->sz_iw[i], &L->sz_w[i]) != 0)
      L->sz_arg[i] = -1; /* flagged; init reports a pattern mismatch */
  }
  cursor c = {.base = NULL, .off = 0};
  take(&c, sizeof(tipqp_planner));
  for (i = 0; i < 3; i++)
    if (L->sz_arg[i] < 0 || L->sz_res[i] < 0 || L->sz_iw[i] < 0 || L->sz_w[i] < 0) {
      L->bytes = c.off;
      return;
    }
  carve(&c, L, NULL);
  L->bytes = c.off;
}

size_t TIPQP_API(memory_size)(void) {
  tipqp_layout L;
  TIPQP_API(priv_layout)(&L);
  return L.bytes + TIPQP_ALIGN; /* slack to align an arbitrary caller pointer */
}

/* 1 if fn has n_in dense inputs of sizes in[] and its dense outputs (skip[] marks sparse ones) have sizes out[]. */
static int ports_ok(const tipqp_casadi_fn *fn, int n_in, const casadi_int *in, int n_out, const casadi_int *out,
                    const int *skip) {
  int i;
  if (fn->n_in != n_in || fn->n_out != n_out) return 0;
  for (i = 0; i < n_in; i++)
    if (!TIPQP_API(priv_sp_is_dense_vec)(fn->sparsity_in(i), in[i])) return 0;
  for (i = 0; i < n_out; i++)
    if (!skip[i] && !TIPQP_API(priv_sp_is_dense_vec)(fn->sparsity_out(i), out[i])) return 0;
  return 1;
}

static int matrix_ok(const casadi_int *sp, casadi_int nrow, casadi_int ncol, casadi_int nnz, int upper) {
  casadi_int k, r, c;
  if (!sp || sp[0] != nrow || sp[1] != ncol || TIPQP_API(priv_sp_nnz)(sp) != nnz) return 0;
  for (k = 0; upper && k < nnz; k++) {
    TIPQP_API(priv_sp_entry)(sp, k, &r, &c);
    if (r > c) return 0;
  }
  return 1;
}

static int task_dims_ok(void) {
  static const int dims[TIPQP_NEE] = TIPQP_EE_TASK_DIM;
  int i, sum = 0;
  for (i = 0; i < TIPQP_NEE; i++) {
    if (dims[i] != 0 && dims[i] != 3 && dims[i] != 6) return 0; /* task "none", "position", "pose" */
    sum += dims[i];
  }
  return sum == TIPQP_NTASK && TIPQP_QP_N == TIPQP_NQ + TIPQP_NS && TIPQP_QP_M == TIPQP_NTASK + 2 * TIPQP_NS + TIPQP_NQ;
}

/* The diagonal form's structure that the step relies on beyond the sizes (quantities.py qp_data):
 * the task rows have no s column (relax_task forms J'J on qd only), a coupling row's s entry is
 * its own s_j (fallback.c reads s from the coupling rows), and P's pattern holds triu(J'J)'s
 * structure on the qd block, the room relax_task adds 2w J'J into. */
static int diag_form_ok(const casadi_int *spP, const casadi_int *spA) {
  casadi_int c, c2, k, k2, r;
  for (c = TIPQP_COL_S; c < TIPQP_QP_N; c++)
    for (k = SP_COL(spA, c); k < SP_COL(spA, c + 1); k++) {
      r = SP_ROW(spA, k);
      if (r < TIPQP_ROW_COUPLE) return 0;
      if (r < TIPQP_ROW_RATE && r - TIPQP_ROW_COUPLE != c - TIPQP_COL_S) return 0;
    }
  /* (J'J)_{c,c2} is structurally nonzero when some task row has entries in both columns */
  for (c = 0; c < TIPQP_NQ; c++)
    for (k = SP_COL(spA, c); k < SP_COL(spA, c + 1) && (r = SP_ROW(spA, k)) < TIPQP_NTASK; k++)
      for (c2 = c; c2 < TIPQP_NQ; c2++)
        for (k2 = SP_COL(spA, c2); k2 < SP_COL(spA, c2 + 1); k2++)
          if (SP_ROW(spA, k2) == r && !TIPQP_API(priv_sp_has)(spP, c, c2)) return 0;
  return 1;
}

static int patterns_ok(void) {
  const casadi_int qp_in[TIPQP_QP_N_IN] = {
      [TIPQP_QP_IN_Q] = TIPQP_NQ,       [TIPQP_QP_IN_QD_PREV] = TIPQP_NQ,     [TIPQP_QP_IN_G_C] = 3,
      [TIPQP_QP_IN_LOAD] = TIPQP_NLOAD, [TIPQP_QP_IN_TASK_VEL] = TIPQP_NTASK, [TIPQP_QP_IN_LAMBDA] = 1,
      [TIPQP_QP_IN_TPC_ON] = 1,         [TIPQP_QP_IN_CSP] = 3 * TIPQP_NS,     [TIPQP_QP_IN_POSTURE] = TIPQP_NQ,
      [TIPQP_QP_IN_POSTURE_WEIGHT] = 1, [TIPQP_QP_IN_LIMIT_WEIGHT] = 1,
  };
  const casadi_int qp_out[TIPQP_QP_N_OUT] = {
      [TIPQP_QP_OUT_QLIN] = TIPQP_QP_N, [TIPQP_QP_OUT_L] = TIPQP_QP_M, [TIPQP_QP_OUT_U] = TIPQP_QP_M};
  const int qp_skip[TIPQP_QP_N_OUT] = {[TIPQP_QP_OUT_P] = 1, [TIPQP_QP_OUT_A] = 1}; /* sparse: matrix_ok below */
  const casadi_int mon_in[TIPQP_MONITOR_N_IN] = {
      [TIPQP_MONITOR_IN_Q] = TIPQP_NQ, [TIPQP_MONITOR_IN_QD_PREV] = TIPQP_NQ, [TIPQP_MONITOR_IN_QD] = TIPQP_NQ,
      [TIPQP_MONITOR_IN_G_C] = 3,      [TIPQP_MONITOR_IN_LOAD] = TIPQP_NLOAD, [TIPQP_MONITOR_IN_CSP] = 3 * TIPQP_NS,
  };
  const casadi_int mon_out[TIPQP_MONITOR_N_OUT] = {[TIPQP_MONITOR_OUT_U] = TIPQP_NS,
                                                   [TIPQP_MONITOR_OUT_F_S] = 6,
                                                   [TIPQP_MONITOR_OUT_ZMP] = 3,
                                                   [TIPQP_MONITOR_OUT_V_C] = 6};
  const casadi_int fk_in[TIPQP_FK_N_IN] = {[TIPQP_FK_IN_Q] = TIPQP_NQ};
  const casadi_int fk_out[TIPQP_FK_N_OUT] = {[TIPQP_FK_OUT_EE_P] = 3 * TIPQP_NEE, [TIPQP_FK_OUT_EE_R] = 9 * TIPQP_NEE};
  const int none[] = {0, 0, 0, 0};
  const tipqp_casadi_fn *qp = &TIPQP_FN_QP;
  if (!task_dims_ok()) return 0;
  if (!ports_ok(qp, TIPQP_QP_N_IN, qp_in, TIPQP_QP_N_OUT, qp_out, qp_skip)) return 0;
  if (!ports_ok(&TIPQP_FN_MONITOR, TIPQP_MONITOR_N_IN, mon_in, TIPQP_MONITOR_N_OUT, mon_out, none)) return 0;
  if (!ports_ok(&TIPQP_FN_FK, TIPQP_FK_N_IN, fk_in, TIPQP_FK_N_OUT, fk_out, none)) return 0;
  if (!matrix_ok(qp->sparsity_out(TIPQP_QP_OUT_P), TIPQP_QP_N, TIPQP_QP_N, TIPQP_P_NNZ, 1)) return 0;
  if (!matrix_ok(qp->sparsity_out(TIPQP_QP_OUT_A), TIPQP_QP_M, TIPQP_QP_N, TIPQP_A_NNZ, 0)) return 0;
  if (!diag_form_ok(qp->sparsity_out(TIPQP_QP_OUT_P), qp->sparsity_out(TIPQP_QP_OUT_A))) return 0;
  return TIPQP_API(priv_qp_pattern_ok)(qp->sparsity_out(TIPQP_QP_OUT_P), qp->sparsity_out(TIPQP_QP_OUT_A));
}

/* The planner that owns OSQP's static workspace, or NULL. A second planner would share that
 * workspace unseen (its update overwrites the first one's matrices and warm start), so the slot
 * is taken by init and freed by release. */
static tipqp_planner *live = NULL;

int TIPQP_API(priv_is_live)(const tipqp_planner *p) {
  return p && p == live && p->magic == TIPQP_MAGIC;
}

tipqp_status TIPQP_API(init)(void *mem, size_t size, tipqp_planner **out) {
  tipqp_layout L;
  if (!mem || !out) return TIPQP_ERR_NULL_ARG;
  *out = NULL;
  TIPQP_API(priv_layout)(&L);
  size_t pad = (size_t)((TIPQP_ALIGN - (uintptr_t)mem % TIPQP_ALIGN) % TIPQP_ALIGN);
  if (size < pad || size - pad < L.bytes) return TIPQP_ERR_MEM_TOO_SMALL;
  unsigned char *base = (unsigned char *)mem + pad;
  /* the live planner's own block may be initialised again: that is a reset, not a second planner */
  if (live && (unsigned char *)live != base) return TIPQP_ERR_ALREADY_INITIALISED;
  if (L.sz_arg[0] < 0 || L.sz_arg[1] < 0 || L.sz_arg[2] < 0 || !patterns_ok() ||
      TIPQP_API(priv_daqp_bytes)(TIPQP_DAQP_FORM_DIAG) == 0 || TIPQP_API(priv_daqp_bytes)(TIPQP_DAQP_FORM_EL) == 0)
    return TIPQP_ERR_PATTERN_MISMATCH;
  if (live) TIPQP_API(priv_daqp_unassign)(live); /* a reset: DAQP's guards (ASan) before the memset */
  memset(base, 0, L.bytes); /* all-zero bytes are 0.0 / NULL on the IEEE-754 targets we build for */
  tipqp_planner *p = (tipqp_planner *)base;
  cursor c = {.base = base, .off = 0};
  take(&c, sizeof(tipqp_planner));
  carve(&c, &L, p);
  p->have_last_safe = 0;
  if (!TIPQP_API(priv_daqp_assign)(p)) return TIPQP_ERR_PATTERN_MISMATCH;
  p->backend = TIPQP_QP_BACKEND_DEFAULT;
  TIPQP_API(priv_osqp_reset)();
  p->magic = TIPQP_MAGIC;
  live = p;
  *out = p;
  return TIPQP_OK;
}

tipqp_status TIPQP_API(release)(tipqp_planner *p) {
  if (!TIPQP_API(priv_is_live)(p)) return TIPQP_ERR_NULL_ARG;
  p->magic = 0; /* a step() through a stale pointer is then refused, not run on a foreign workspace */
  TIPQP_API(priv_daqp_unassign)(p);
  live = NULL;
  return TIPQP_OK;
}
