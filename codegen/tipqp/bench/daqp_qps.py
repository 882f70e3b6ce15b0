"""The QPs of a scenario as the Python reference planner solves them (its OSQP solution beside
each: OSQP solves them with s eliminated, generate/osqp_form.py, and answers x = [qd; s]), and the same QP in the form the DAQP backend takes (runtime/src/qp_daqp.h): the rows from
b0 on (rate and s bounds, the identity of all n variables) as DAQP's simple bounds, the task and
coupling rows as its general rows, equalities where l == u."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..generate.osqp_code import casadi_to_csc
from ..scenario.qp_backends import DAQP_INF
from ..scenario.qp_layout import QPLayout
from ..scenario.reference_planner import ReferencePlanner


@dataclass
class RefQP:
    """min 1/2 x'Px + q'x s.t. l <= A x <= u (dense P, both triangles), the reference's x = [qd; s]."""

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


def daqp_form(qp: RefQP, layout: QPLayout) -> DaqpQP:
    """The simple bounds are the rows from b0 on (their A must be the identity of all n variables,
    as DaqpBackend and qp_daqp.c require); the general rows, the task and coupling rows, are
    equalities where l == u (in a main solve's QP, all of them)."""
    L = layout
    if qp.A.shape != (L.m, L.n) or not np.array_equal(qp.A[L.b0 :], np.eye(L.n)):
        raise ValueError(f"daqp_form: A is not in the layout {L} (the rows from b0 on the identity of all n)")
    bound_rows, general_rows = np.arange(L.b0, L.m), np.arange(L.b0)
    order = np.concatenate([bound_rows, general_rows])
    eq = np.zeros(len(order), dtype=np.uint8)
    eq[L.n :] = (qp.l[general_rows] == qp.u[general_rows]) & (np.abs(qp.u[general_rows]) < DAQP_INF)
    return DaqpQP(qp.P, qp.q, qp.A[general_rows], qp.l[order], qp.u[order], eq, L.n, bound_rows, general_rows)
