"""The QP OSQP solves: the diagonal form (symbolic/quantities.qp_data) with s eliminated.

In the diagonal form x = [qd; s] OSQP's ADMM stalls where P's s block is 0 (lambda = 0): on
binding_static_tpc it stopped at max_iter 4000 in 96-98 of 400 QPs, which the form with s
substituted solved in 175 iterations at most. So OSQP, and only OSQP, gets the same QP with
s = A_T qd - B_T put in (the runtime's osqp_glue.c does the same conversion on every update):

    P_el = P[:nq, :nq] + A_T' diag(D) A_T       (D = diag of P's s block)
    q_el = qlin[:nq] + A_T' (q_s - D * B_T)     (q_s = qlin[nq:])
    A_el = A[:sb, :nq]: task rows, then A_T (the TPC rows), then the rate identity
    TPC rows: B_T + (the s bounds); a bound at +-1e30 stays absent (exactly -+1e30)

and its solution qd gives x = [qd; A_T qd - B_T] (restore_x). A_T = A[nt:b0, :nq] and
B_T = l[nt:b0] are the coupling rows' qd part and their l (= u). The patterns are structural
(explicit zeros kept, since a value can be 0 at one state and not at the next): P_el's is
triu(struct(P[:nq, :nq]) | struct(A_T)' struct(A_T)), A_el's the generated A's entries in
its rows [0, sb) and columns [0, nq), in the same order.

Pure arithmetic on (nq, ns, nt): `layout` is any object with those attributes
(scenario/qp_layout.QPLayout, or Sizes here, which generate/ uses without importing scenario/).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

INFTY = 1e30  # OSQP_INFTY (symbolic/quantities.OSQP_INFTY): a bound at or beyond it is absent


@dataclass(frozen=True)
class Sizes:
    """The diagonal form's layout (as QPLayout): nq joints, ns CSP edges, nt task rows."""

    nq: int
    ns: int
    nt: int


def _offsets(layout) -> tuple[int, int, int, int, int]:
    nq, ns, nt = int(layout.nq), int(layout.ns), int(layout.nt)
    b0 = nt + ns
    sb = b0 + nq
    return nq, ns, nt, b0, sb


def _entries(M: sp.csc_matrix) -> tuple[np.ndarray, np.ndarray]:
    """(row, column) of every stored entry, explicit zeros included, in CSC order."""
    return M.indices.astype(np.int64), np.repeat(np.arange(M.shape[1], dtype=np.int64), np.diff(M.indptr))


def _select(M: sp.csc_matrix, keep: np.ndarray, shape: tuple[int, int]) -> sp.csc_matrix:
    """The stored entries where keep, as a CSC of the given (leading) shape: built from
    (data, indices, indptr), which never prunes a zero, unlike scipy's slicing and arithmetic."""
    _, cols = _entries(M)
    counts = np.bincount(cols[keep], minlength=M.shape[1])[: shape[1]]
    indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return sp.csc_matrix((M.data[keep].astype(float), M.indices[keep].astype(np.int64), indptr), shape=shape)


def _csc(M) -> sp.csc_matrix:
    """A CSC copy with sorted row indices, stored zeros kept (sorting does not prune)."""
    M = sp.csc_matrix(M, copy=True)
    M.sort_indices()
    return M


def _check_form(P: sp.csc_matrix, A: sp.csc_matrix, layout) -> None:
    """The diagonal form's structure that the elimination relies on: P upper triangular with
    only the diagonal in the s columns; A of shape (sb + ns) x (nq + ns) whose s columns hold
    exactly -I in the coupling rows and I in the s-bound rows, and no qd entry in the s-bound
    rows. Anything else would make P_el, q_el wrong without a sign."""
    nq, ns, nt, b0, sb = _offsets(layout)
    n, m = nq + ns, sb + ns
    if P.shape != (n, n) or A.shape != (m, n):
        raise ValueError(f"osqp_form: P {P.shape}, A {A.shape} are not the diagonal form's ({n}, {n}), ({m}, {n})")
    pr, pc = _entries(P)
    if np.any(pr > pc):
        raise ValueError("osqp_form: P must be upper triangular")
    if np.any((pc >= nq) & (pr != pc)):
        raise ValueError("osqp_form: P has an entry off the diagonal in the s columns (qd-s or s-s coupling)")
    ar, ac = _entries(A)
    in_s = ac >= nq
    j = ac - nq
    couple = in_s & (ar == nt + j)
    sbound = in_s & (ar == sb + j)
    if np.any(in_s & ~couple & ~sbound) or np.any((ar >= sb) & ~in_s):
        raise ValueError("osqp_form: A's s columns are not [0; -I; 0; I] (task, coupling, rate, s-bound rows)")
    if np.count_nonzero(couple) != ns or np.count_nonzero(sbound) != ns:
        raise ValueError("osqp_form: A lacks an entry of the coupling rows' -I or the s-bound rows' I")
    if np.any(A.data[couple] != -1.0) or np.any(A.data[sbound] != 1.0):
        raise ValueError("osqp_form: A's s columns hold values other than -1 (coupling) and 1 (s bounds)")


def p_pattern(P: sp.csc_matrix, A: sp.csc_matrix, layout) -> sp.csc_matrix:
    """P_el's pattern, triu(struct(P[:nq, :nq]) | struct(A_T)' struct(A_T)), as a CSC of ones
    with sorted rows. Computed on ones, so no sum can cancel to a pruned zero."""
    nq, _ns, nt, b0, _sb = _offsets(layout)
    P, A = _csc(P), _csc(A)
    pr, pc = _entries(P)
    Pq = _select(P, pc < nq, (nq, nq))
    ar, ac = _entries(A)
    AT = _select(A, (ar >= nt) & (ar < b0) & (ac < nq), (A.shape[0], nq))
    Pq.data[:] = 1.0
    AT.data[:] = 1.0
    AT = sp.csc_matrix(AT[nt:b0])
    S = sp.triu(Pq + sp.csc_matrix(AT.T @ AT), format="csc")
    S.data[:] = 1.0
    S.sort_indices()
    return S


def a_pattern(A: sp.csc_matrix, layout) -> np.ndarray:
    """Which of A's stored entries (CSC order) are A_el's: rows [0, sb), columns [0, nq)."""
    nq, _ns, _nt, _b0, sb = _offsets(layout)
    ar, ac = _entries(A)
    return (ar < sb) & (ac < nq)


def bounds(l, u, layout) -> tuple[np.ndarray, np.ndarray]:
    """l_el, u_el in A_el's row order: the task rows' l, u; the TPC rows B_T + the s bounds
    (clipped to +-1e30; where an s bound is at +-1e30 the TPC bound is absent, exactly -+1e30);
    the rate rows' l, u. B_T = l of the coupling rows. This is all a bounds-only update (task
    scaling, least tip) changes."""
    nq, ns, nt, b0, sb = _offsets(layout)
    l, u = np.asarray(l, dtype=float).ravel(), np.asarray(u, dtype=float).ravel()
    B_T = l[nt:b0]
    ls, us = l[sb : sb + ns], u[sb : sb + ns]
    t_lo = np.where(np.abs(ls) >= INFTY, -INFTY, np.clip(B_T + ls, -INFTY, INFTY))
    t_hi = np.where(np.abs(us) >= INFTY, INFTY, np.clip(B_T + us, -INFTY, INFTY))
    return np.concatenate([l[:nt], t_lo, l[b0:sb]]), np.concatenate([u[:nt], t_hi, u[b0:sb]])


def eliminate(P, qlin, A, l, u, layout, pattern: sp.csc_matrix | None = None):
    """The diagonal form's QP (P upper CSC, qlin, A CSC, l, u) -> OSQP's (P_el, q_el, A_el,
    l_el, u_el), P_el and A_el CSC with exactly the patterns above (explicit zeros kept).
    pattern: p_pattern(P, A, layout) when the caller keeps it (the pattern is fixed)."""
    nq, ns, nt, b0, sb = _offsets(layout)
    P, A = _csc(P), _csc(A)
    _check_form(P, A, layout)
    if pattern is None:
        pattern = p_pattern(P, A, layout)
    qlin, l = np.asarray(qlin, dtype=float).ravel(), np.asarray(l, dtype=float).ravel()
    pr, pc = _entries(P)
    D = np.zeros(ns)
    on_s = pc >= nq  # only the diagonal there (_check_form)
    D[pc[on_s] - nq] = P.data[on_s]
    Pq = np.zeros((nq, nq))
    qd_part = pc < nq
    Pq[pr[qd_part], pc[qd_part]] = P.data[qd_part]
    AT = A[nt:b0, :nq].toarray()
    B_T = l[nt:b0]
    # Sums over the edges j in ascending order of elementwise products, no BLAS: the generated
    # workspace's nominal values then do not depend on the BLAS kernel of the machine, and the
    # order is osqp_glue.c eliminate's (w = sum_j (D_j a_jr) a_jc, then P[qd, qd] + w; q_el
    # accumulated from qlin[:nq]), so both planners give OSQP the same bits.
    G = np.zeros((nq, nq))
    q_el = qlin[:nq].copy()
    for j in range(ns):
        G = G + (D[j] * AT[j])[:, None] * AT[j][None, :]
        q_el = q_el + AT[j] * (qlin[nq + j] - D[j] * B_T[j])
    er, ec = _entries(pattern)
    P_el = sp.csc_matrix((Pq[er, ec] + G[er, ec], pattern.indices.copy(), pattern.indptr.copy()), shape=(nq, nq))
    A_el = _select(A, a_pattern(A, layout), (sb, nq))
    l_el, u_el = bounds(l, u, layout)
    return P_el, q_el, A_el, l_el, u_el


def restore_x(qd, A, l, layout) -> np.ndarray:
    """x = [qd; A_T qd - B_T] from OSQP's qd: the coupling rows met exactly. A: the diagonal
    form's (dense or scipy sparse), l its lower bounds (B_T = l of the coupling rows)."""
    nq, _ns, nt, b0, _sb = _offsets(layout)
    qd = np.asarray(qd, dtype=float).ravel()
    AT = A[nt:b0, :nq]
    s = np.asarray(AT @ qd).ravel() - np.asarray(l, dtype=float).ravel()[nt:b0]
    return np.concatenate([qd, s])
