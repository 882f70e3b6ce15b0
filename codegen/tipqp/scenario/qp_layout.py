"""Where things sit in the generated QP (symbolic/quantities.qp_data, the diagonal form).

x = [qd (nq); s (ns)] with s = A_T qd - B_T, the u of eq. 40. Rows of A, in this order:
task [0, nt) (J qd = task, zeros in the s columns), coupling [nt, b0) (A_T qd - s = B_T,
equalities), rate [b0, sb) (the identity on qd), s bounds [sb, m) (the identity on s; s <= 0
when the TPC is on, else unbounded). From b0 on, A is the identity of all n variables. The C
runtime names the same offsets TIPQP_ROW_COUPLE, TIPQP_ROW_RATE, TIPQP_ROW_SBOUND, TIPQP_COL_S.

The planner, the checks that rebuild a step's QP and the benchmarks' QP dumps all index the
QP through this one class, so a layout change is made here once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..symbolic.quantities import OSQP_INFTY


@dataclass(frozen=True)
class QPLayout:
    nq: int
    ns: int
    nt: int

    @classmethod
    def of(cls, cfg) -> QPLayout:
        return cls(cfg.nq, cfg.ns, cfg.ntask)

    @property
    def n(self) -> int:
        return self.nq + self.ns

    @property
    def m(self) -> int:
        return self.nt + 2 * self.ns + self.nq

    @property
    def b0(self) -> int:
        """The first rate row; from here on A is the identity of all n variables."""
        return self.nt + self.ns

    @property
    def sb(self) -> int:
        """The first s-bound row."""
        return self.b0 + self.nq

    @property
    def task(self) -> slice:
        return slice(0, self.nt)

    @property
    def couple(self) -> slice:
        return slice(self.nt, self.b0)

    @property
    def rate(self) -> slice:
        return slice(self.b0, self.sb)

    @property
    def sbound(self) -> slice:
        return slice(self.sb, self.m)

    @property
    def qd(self) -> slice:
        return slice(0, self.nq)

    @property
    def s(self) -> slice:
        return slice(self.nq, self.n)

    def u_of(self, A, l, qd) -> np.ndarray:
        """u = A_T qd - B_T from the coupling rows (A_T: their qd columns, B_T: their l = u),
        whatever s a solver returned: the tip-over indicators of the command itself."""
        A_T = A[self.couple, : self.nq]
        return np.asarray(A_T @ np.asarray(qd, dtype=float)).ravel() - np.asarray(l, dtype=float).ravel()[self.couple]

    def x_of(self, A, l, qd) -> np.ndarray:
        """The QP's x for a command qd: [qd; u], the coupling rows met exactly."""
        return np.concatenate([np.asarray(qd, dtype=float), self.u_of(A, l, qd)])

    def tpc_excess(self, A, l, u, qd) -> np.ndarray:
        """u_j minus its s bound, per edge whose bound is set (the TPC on); empty when it is off.
        <= 0 where the command keeps the tip-over row (u_j <= 0 for the model's own bounds)."""
        hi = np.asarray(u, dtype=float).ravel()[self.sbound]
        on = hi < OSQP_INFTY
        return (self.u_of(A, l, qd) - hi)[on]

    def violations(self, A, l, u, x) -> dict:
        """How far x = [qd; s] is off the rows l <= A x <= u (0: met exactly, no tolerance):
        task_eq the task rows' |J qd - t|, coupling |A_T qd - s - B_T|, tpc the largest excess of
        s over its bound or of the command's own u = A_T qd - B_T over it (a solver's s can meet
        its bound while the coupling rows' residual puts u beyond it), bounds the rate rows'.
        A: dense or scipy sparse."""
        l, u, x = (np.asarray(v, dtype=float).ravel() for v in (l, u, x))
        ax = A @ x
        over = np.maximum(np.maximum(l - ax, ax - u), 0.0)
        tpc = max(
            float(np.max(over[self.sbound], initial=0.0)),
            float(np.max(self.tpc_excess(A, l, u, x[self.qd]), initial=0.0)),
        )
        return {
            "task_eq": float(np.max(np.abs(ax[self.task] - u[self.task]), initial=0.0)),
            "coupling": float(np.max(np.abs(ax[self.couple] - l[self.couple]), initial=0.0)),
            "tpc": tpc,
            "bounds": float(np.max(over[self.rate], initial=0.0)),
        }
