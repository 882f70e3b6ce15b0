"""The QPs of a scenario as the Python reference planner solves them (its OSQP solution beside
each), and the same QP in the form the DAQP backend takes: the joint-bound rows as DAQP's simple
bounds, the task rows as equalities, the tip-over rows as general rows."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..generate.osqp_code import casadi_to_csc
from ..scenario.reference_planner import ReferencePlanner


@dataclass
class RefQP:
    """min 1/2 x'Px + q'x s.t. l <= A x <= u (dense P, both triangles), the reference's x."""

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    l: np.ndarray
    u: np.ndarray
    x_ref: np.ndarray
    osqp_status: int
    osqp_iter: int
    l_raw: np.ndarray  # the bounds before the reference tightened them (the rows as the model states them)
    u_raw: np.ndarray


class _Recorder(ReferencePlanner):
    """The reference planner, keeping each step's main QP (the one its own solve() gets)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.qps: list[RefQP] = []
        self._raw: tuple[np.ndarray, np.ndarray] | None = None

    def tightened(self, A, l, u):
        self._raw = (np.array(l, dtype=float).ravel(), np.array(u, dtype=float).ravel())
        return super().tightened(A, l, u)

    def solve(self, P, qlin, A, l, u):
        res = super().solve(P, qlin, A, l, u)
        Pu = casadi_to_csc(P)
        Pf = (Pu + sp.triu(Pu, 1).T).toarray()
        x = np.full(Pf.shape[0], np.nan) if res.x is None else np.array(res.x, dtype=float)
        vec = [np.array(v, dtype=float).ravel() for v in (qlin, l, u)]
        raw = self._raw if self._raw is not None else (vec[1], vec[2])
        self._raw = None
        Ad = casadi_to_csc(A).toarray()
        self.qps.append(RefQP(Pf, vec[0], Ad, vec[1], vec[2], x, int(res.info.status_val), res.info.iter, *raw))
        return res


def reference_qps(sc, sym, osqp_settings: dict) -> tuple[list[RefQP], int]:
    """Runs the reference planner on OSQP over the scenario; (the QP of every step it solved, its status).
    OSQP by name whatever planner.toml says: the dumps are the OSQP side of every DAQP comparison."""
    rec = _Recorder(sym.functions, sc.cfg, osqp_settings, backend="osqp")
    status, _log, _cols = rec.run(sc)
    return rec.qps, int(status)


@dataclass
class DaqpQP:
    """qp_daqp.h's form: lo/hi and eq over [simple bounds (ms); general rows], A the general rows."""

    H: np.ndarray
    f: np.ndarray
    A: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    eq: np.ndarray
    ms: int
    bound_rows: np.ndarray  # row of the reference QP for each simple bound
    general_rows: np.ndarray  # row of the reference QP for each general row


def daqp_form(qp: RefQP, ntask: int) -> DaqpQP:
    """Rows of A that are unit rows of distinct variables become simple bounds (the joint bounds);
    the task rows (the first ntask, l == u) are the equalities."""
    unit = [i for i in range(qp.A.shape[0]) if np.count_nonzero(qp.A[i]) == 1 and np.max(qp.A[i]) == 1.0]
    var: dict[int, int] = {}
    for i in unit:
        j = int(np.flatnonzero(qp.A[i])[0])
        var.setdefault(j, i)
    bound_rows = np.array(sorted(var.values(), key=lambda i: int(np.flatnonzero(qp.A[i])[0])), dtype=int)
    # DAQP's simple bounds are x_0..x_(ms-1): only a leading run of bounded variables qualifies
    cols = [int(np.flatnonzero(qp.A[i])[0]) for i in bound_rows]
    ms = 0
    while ms < len(cols) and cols[ms] == ms:
        ms += 1
    bound_rows = bound_rows[:ms]
    general_rows = np.array([i for i in range(qp.A.shape[0]) if i not in set(bound_rows.tolist())], dtype=int)
    order = np.concatenate([bound_rows, general_rows])
    eq = np.zeros(len(order), dtype=np.uint8)
    eq[ms:] = [1 if (i < ntask and qp.l[i] == qp.u[i]) else 0 for i in general_rows]
    return DaqpQP(qp.P, qp.q, qp.A[general_rows], qp.l[order], qp.u[order], eq, ms, bound_rows, general_rows)


def violations(qp: RefQP, x: np.ndarray, ntask: int, ns: int) -> dict:
    """Task equality residual, the largest excess over a tip-over row's bound and over a joint
    bound (0 when met exactly: no tolerance)."""
    ax = qp.A @ x
    over = np.maximum(np.maximum(qp.l - ax, ax - qp.u), 0.0)
    b0 = ntask + ns
    return {
        "task_eq": float(np.max(np.abs(ax[:ntask] - qp.u[:ntask]))) if ntask else 0.0,
        "tpc": float(np.max(over[ntask:b0])) if ns else 0.0,
        "bounds": float(np.max(over[b0:])),
    }
