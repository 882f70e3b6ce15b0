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
