/* Reading CasADi's compressed sparsity arrays: [nrow, ncol, colind[ncol+1], row[nnz]], or the
 * short form [nrow, ncol, 1] that CasADi's code generator emits for dense matrices (colind[0] of
 * the long form is always 0, so a 1 there can only mean "dense"). */
#include "internal.h"

static int is_dense(const casadi_int *sp) {
  return sp[2] == 1;
}

/* 1 if sp is a dense n x 1 column (the shape of every vector port of the generated functions). */
int TIPQP_API(priv_sp_is_dense_vec)(const casadi_int *sp, casadi_int n) {
  if (!sp || sp[0] != n || sp[1] != 1) return 0;
  return is_dense(sp) || sp[3] == n; /* long form: colind = {0, nnz} */
}

casadi_int TIPQP_API(priv_sp_nnz)(const casadi_int *sp) {
  return is_dense(sp) ? sp[0] * sp[1] : sp[2 + sp[1]];
}

/* Column c's stored entries are [priv_sp_col_begin(sp, c), priv_sp_col_begin(sp, c + 1)), in the long
 * and the short dense form: walking a pattern column by column costs O(nnz), where priv_sp_entry
 * scans the columns for every entry. */
casadi_int TIPQP_API(priv_sp_col_begin)(const casadi_int *sp, casadi_int c) {
  return is_dense(sp) ? c * sp[0] : sp[2 + c];
}

casadi_int TIPQP_API(priv_sp_row)(const casadi_int *sp, casadi_int k) {
  return is_dense(sp) ? k % sp[0] : sp[3 + sp[1] + k];
}

/* 1 if (r, c) is a stored entry: init-time checks only (a scan of column c). */
int TIPQP_API(priv_sp_has)(const casadi_int *sp, casadi_int r, casadi_int c) {
  casadi_int k, end = TIPQP_API(priv_sp_col_begin)(sp, c + 1);
  for (k = TIPQP_API(priv_sp_col_begin)(sp, c); k < end; k++)
    if (TIPQP_API(priv_sp_row)(sp, k) == r) return 1;
  return 0;
}

/* Row and column of the k-th stored entry (column-major, as both CasADi and OSQP store them). */
void TIPQP_API(priv_sp_entry)(const casadi_int *sp, casadi_int k, casadi_int *row, casadi_int *col) {
  if (is_dense(sp)) {
    *row = k % sp[0];
    *col = k / sp[0];
    return;
  }
  const casadi_int *colind = sp + 2, *rows = sp + 3 + sp[1];
  casadi_int c = 0;
  while (colind[c + 1] <= k) c++;
  *row = rows[k];
  *col = c;
}

/* y[nrow] = M v for M given by its pattern sp and stored values val. */
void TIPQP_API(priv_sp_mv)(const casadi_int *sp, const double *val, const double *v, double *y) {
  casadi_int nrow = sp[0], ncol = sp[1], r, c, k;
  for (r = 0; r < nrow; r++) y[r] = 0.0;
  if (is_dense(sp)) {
    for (c = 0; c < ncol; c++)
      for (r = 0; r < nrow; r++) y[r] += val[c * nrow + r] * v[c];
    return;
  }
  const casadi_int *colind = sp + 2, *rows = sp + 3 + ncol;
  for (c = 0; c < ncol; c++)
    for (k = colind[c]; k < colind[c + 1]; k++) y[rows[k]] += val[k] * v[c];
}
