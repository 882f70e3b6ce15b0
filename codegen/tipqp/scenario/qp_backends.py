"""The reference planner's QP solvers: OSQP's Python interface or the pip `daqp` package (issue 16).

Both take the generated qp function's form, min 1/2 x'Px + q'x s.t. l <= A x <= u (P upper
triangle and A as CSC), x = [qd; s], rows [task; coupling; rate bounds; s bounds] (qp_layout.py),
and keep the last data, so that a probe can change the bounds only. OSQP solves it with s
eliminated (generate/osqp_form.py, as the runtime's osqp_glue.c), DAQP too where P's s block is 0
(as daqp_glue.c), and both answer in x = [qd; s]. Use: update(...), reset() for
a cold start, solve(). solve() returns an object with .x and .info (status_val: the solver's raw
status, iter, prim_res, dual_res); tipqp_status() maps it to the runtime's code. Neither shares code with the runtime's backends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..generate import osqp_form
from ..interface import (
    BACKENDS,
    DAQP_DUAL_TOL,
    DAQP_ETA_PROX,
    DAQP_ITER_LIMIT,
    DAQP_PRIMAL_TOL,
    DAQP_TASK_BAND_MAX,
    DAQP_TOL_ABS,
    DAQP_TOL_REL,
    STATUS,
)
from .qp_layout import QPLayout

__all__ = ["BACKENDS", "DaqpBackend", "OsqpBackend", "make_backend"]

# OSQP's status values -> the runtime's tipqp_status codes (osqp_glue.c priv_osqp_status_map).
OSQP_TO_TIPQP = {
    1: STATUS["OK"],
    2: STATUS["QP_MAX_ITER"],
    3: STATUS["QP_PRIMAL_INFEASIBLE"],
    4: STATUS["QP_PRIMAL_INFEASIBLE"],
    5: STATUS["QP_DUAL_INFEASIBLE"],
    6: STATUS["QP_DUAL_INFEASIBLE"],
    7: STATUS["QP_MAX_ITER"],
}
# DAQP's exit flags (its constants.h) -> the runtime's codes (the issue 16 contract): infeasible 6,
# unbounded 7, iteration limit or cycling 8, anything else 10. Only the optimal exit (1) solves the
# QP: "optimal inexact" (4) left a row beyond primal_tol.
DAQP_TO_TIPQP = {
    1: STATUS["OK"],
    -1: STATUS["QP_PRIMAL_INFEASIBLE"],
    -2: STATUS["QP_MAX_ITER"],
    -3: STATUS["QP_DUAL_INFEASIBLE"],
    -4: STATUS["QP_MAX_ITER"],
}
DAQP_OPTIMAL = 1
DAQP_OVERDETERMINED = -6  # DAQP_EXIT_OVERDETERMINED_INITIAL: equalities implied only beyond primal_tol
DAQP_EQUALITY = 5  # DAQP's sense bits ACTIVE | IMMUTABLE: a row that stays in the active set
DAQP_INF = 1e30  # DAQP_INF and OSQP_INFTY: a bound at or beyond it is absent
# DAQP's constants.h: its proximal path refines x on the active rows only after more iterations
# than this (DAQP_REFINE_MIN_ITER); qp_daqp.c refine_short_prox refines the shorter solves too
DAQP_REFINE_MIN_ITER = 5
# DAQP's defaults (constants.h): the proximal weight |eps_prox| and zero_tol, which sets its floor
# sqrt(zero_tol) max H_ii and which diagonal entries count as zero (zero_tol max H_ii)
DAQP_EPS_PROX = 1e-6
DAQP_ZERO_TOL = 1e-11


class OsqpBackend:
    """osqp's Python interface at the generated code's settings, warm-started like the runtime's OSQP.

    OSQP solves the QP with s eliminated (generate/osqp_form.py, as osqp_glue.c): on the diagonal
    form its ADMM stalled where P's s block is 0 (lambda = 0; binding_static_tpc: max_iter 4000 in
    96-98 of 400 QPs). update() takes the diagonal form and converts it; an update of l, u only
    changes OSQP's bounds; solve() returns x = [qd; A_T qd - B_T] of length n = nq + ns, with
    OSQP's own info (iterations, residuals on the eliminated rows)."""

    name = "osqp"

    def __init__(self, settings: dict, b0: int | None = None, ntask: int | None = None, layout=None):
        """The diagonal form's layout: given (anything with nq, ns, nt), or from b0 = nt + ns and
        ntask with nq read off the first update's A (n = nq + ns columns)."""
        self.settings = {k: v for k, v in settings.items() if k != "verbose"}
        self.layout = None if layout is None else QPLayout(int(layout.nq), int(layout.ns), int(layout.nt))
        self.b0, self.ntask = b0, ntask
        self.solver = None
        self.P = self.A = self.qlin = self.l = self.u = None  # the diagonal form's last data

    def tol(self, S: float) -> float:
        """step.c tighten_rows: OSQP's unscaled primal tolerance where |A x| <= S."""
        return self.settings["eps_abs"] + self.settings["eps_rel"] * S

    def update(self, P=None, qlin=None, A=None, l=None, u=None):
        """P and A (CSC, the generated pattern) go together; None keeps what the solver holds."""
        if P is not None:
            self.P, self.A = P, A
            if self.layout is None:
                ns = self.b0 - self.ntask
                self.layout = QPLayout(A.shape[1] - ns, ns, self.ntask)
            if A.shape != (self.layout.m, self.layout.n):
                raise ValueError(f"OsqpBackend: A {A.shape} is not the diagonal form of {self.layout}")
        if qlin is not None:
            self.qlin = np.asarray(qlin, dtype=float).ravel()
        B_T_before = None if self.l is None else self.l[self.layout.couple]
        if l is not None:
            self.l = np.asarray(l, dtype=float).ravel()
        if u is not None:
            self.u = np.asarray(u, dtype=float).ravel()
        if self.solver is None:
            import osqp

            self.pattern = osqp_form.p_pattern(self.P, self.A, self.layout)
            Pe, qe, Ae, le, ue = osqp_form.eliminate(
                self.P, self.qlin, self.A, self.l, self.u, self.layout, self.pattern
            )
            # Structural zeros must survive setup so later value updates fit the same pattern.
            P0, A0 = Pe.copy(), Ae.copy()
            P0.data[P0.data == 0.0] = 1e-30
            A0.data[A0.data == 0.0] = 1e-30
            self.n, self.m = Ae.shape[1], Ae.shape[0]
            self.solver = osqp.OSQP()
            self.solver.setup(P0, qe, A0, le, ue, verbose=False, **self.settings)
            if self.solver.update is not None:
                self.solver.update(Px=Pe.data, Ax=Ae.data)
            return
        B_T_same = B_T_before is not None and np.array_equal(B_T_before, self.l[self.layout.couple])
        if P is None and qlin is None and B_T_same:
            # bounds only (task-scaling probes, least-tip shifts of the s bounds): P_el, q_el, A_el
            # stay; B_T, which q_el also holds, is the same
            le, ue = osqp_form.bounds(self.l, self.u, self.layout)
            self.solver.update(l=le, u=ue)
            return
        Pe, qe, Ae, le, ue = osqp_form.eliminate(self.P, self.qlin, self.A, self.l, self.u, self.layout, self.pattern)
        self.solver.update(q=qe, l=le, u=ue, Px=Pe.data, Ax=Ae.data)

    def reset(self):
        """osqp_glue.c priv_osqp_reset: zero iterates and the generated rho."""
        self.solver.warm_start(x=np.zeros(self.n), y=np.zeros(self.m))
        self.solver.update_settings(rho=self.settings["rho"])

    def solve(self):
        """OSQP's result with x = [qd; A_T qd - B_T] (None where OSQP returned no x)."""
        res = self.solver.solve(raise_error=False)
        x = None if res.x is None else osqp_form.restore_x(res.x, self.A, self.l, self.layout)
        return OsqpResult(x, res.y, res.info)

    @staticmethod
    def tipqp_status(res) -> int:
        return OSQP_TO_TIPQP.get(res.info.status_val, STATUS["QP_OTHER"])


@dataclass
class OsqpResult:
    x: np.ndarray | None  # [qd; s] of the diagonal form
    y: np.ndarray | None  # OSQP's multipliers of the eliminated rows
    info: object  # OSQP's info (status_val, iter, prim_res, dual_res, ...)


@dataclass
class DaqpInfo:
    status_val: int  # DAQP's exit flag
    iter: int
    prim_res: float  # the largest violation of the rows given to DAQP (the runtime logs the same)
    dual_res: float  # 0: DAQP reports no dual residual


@dataclass
class DaqpResult:
    x: np.ndarray
    info: DaqpInfo


class DaqpBackend:
    """The pip `daqp` package (daqp.Model) on the runtime's layout of the QP (runtime/src/qp_daqp.h,
    daqp_glue.c), in one of two forms chosen by each full update:
    - the diagonal form (P's s block not 0: lambda > 0): the rows from b0 on (rate bounds and s
      bounds), the identity of all n variables, are DAQP's simple bounds; the task and coupling
      rows its general rows, each with l == u an equality held in the active set;
    - the eliminated form (every entry of P's s block 0: lambda = 0, the safe command's distance
      cost): s = A_T qd - B_T substituted (generate/osqp_form.eliminate, as OSQP's), H = P[qd, qd]
      positive definite, the rate rows DAQP's simple bounds, the task rows (equalities) and the
      TPC rows A_T qd within B_T + the s bounds (inequalities) its general rows; x is restored to
      [qd; A_T qd - B_T] (osqp_form.restore_x). Where the diagonal form's H is singular on s
      DAQP's semi-proximal path took a median of 4 iterations; this form has the same optimum.
    Warm-started from the last optimal solve's active set of the same form (a full update that
    changes the form makes the next solve cold); equality elimination off (it returned wrong
    solutions with warm starts, issue 16) and no presolve, as in the runtime. Where H is still
    singular (the diagonal form with 2 lambda negligible beside P's qd diagonal) DAQP's
    semi-proximal iterations solve it, stopped at eta_prox = interface.DAQP_ETA_PROX, and a short
    one is refined on its active rows as qp_daqp.c refine_short_prox does (_refine)."""

    name = "daqp"

    def __init__(self, b0: int, ntask: int):
        self.b0 = b0  # first simple-bound row (the first rate row), nt + ns in both forms
        self.ntask = ntask  # the task rows: the first general rows, the only ones a re-solve widens
        self.model = None
        self.warm = False  # the model holds the active set of an optimal solve of the same equalities
        self.eq = None
        self.row_tol = 0.0  # step.c's row_tol of the current QP (ReferencePlanner.tightened sets it)
        self.eliminated = None  # the form of the last full update (None before the first)

    @staticmethod
    def tol(S: float) -> float:
        """step.c tighten_rows on the DAQP path: tol_abs + tol_rel S, the runtime's numbers
        (interface.DAQP_TOL_ABS, DAQP_TOL_REL; daqp_glue.c)."""
        return DAQP_TOL_ABS + DAQP_TOL_REL * S

    def update(self, P=None, qlin=None, A=None, l=None, u=None):
        """A full update (P, qlin, A, l, u) chooses the form; l, u alone (task-scaling probes,
        least-tip shifts) are mapped in the form of the last full update."""
        if l is not None:
            self.l = np.asarray(l, dtype=float).ravel().copy()
        if u is not None:
            self.u = np.asarray(u, dtype=float).ravel().copy()
        if P is None:
            if qlin is not None:
                raise ValueError("DaqpBackend: qlin changes only with a full update (P, qlin, A, l, u)")
            if self.eliminated:
                self.lf, self.uf = osqp_form.bounds(self.l, self.u, self.layout)
            else:
                self.lf, self.uf = self.l, self.u
            return
        Pu, Ac = sp.csc_matrix(P), sp.csc_matrix(A)
        self.qlin = np.asarray(qlin, dtype=float).ravel().copy()
        n, b0 = Ac.shape[1], self.b0
        ns = b0 - self.ntask
        self.layout = QPLayout(n - ns, ns, self.ntask)
        self.Afull = Ac.toarray()  # the diagonal form's rows, for the row violation
        # daqp_glue.c priv_daqp_update: every entry of P's s columns exactly 0
        eliminated = bool(np.all(Pu[:, n - ns :].toarray() == 0.0))
        if eliminated != self.eliminated:
            self.warm = False  # the other form's active set is no start for this one
            self.eliminated = eliminated
        if eliminated:
            Pe, qe, Ae, le, ue = osqp_form.eliminate(Pu, self.qlin, Ac, self.l, self.u, self.layout)
            Pu, Ad, self.f, self.lf, self.uf = Pe, Ae.toarray(), qe, le, ue
        else:
            Ad, self.f, self.lf, self.uf = self.Afull, self.qlin, self.l, self.u
        self.H = np.ascontiguousarray((Pu + sp.triu(Pu, 1).T).toarray())
        self.proximal = self._proximal()
        nf = Ad.shape[1]
        if Ad.shape[0] != b0 + nf or not np.array_equal(Ad[b0:], np.eye(nf)):
            raise ValueError("DaqpBackend: the rows from b0 on must be the identity of all n variables")
        self.A = np.ascontiguousarray(Ad[:b0])

    def reset(self):
        self.warm = False

    def _daqp_rows(self):
        """bupper, blower and the equality mask in DAQP's order: [simple bounds; general rows], of
        the form in use (lf, uf: its rows, [task; coupling or TPC; bounds])."""
        b0, lf, uf = self.b0, self.lf, self.uf
        lo = np.maximum(np.concatenate([lf[b0:], lf[:b0]]), -DAQP_INF)
        hi = np.minimum(np.concatenate([uf[b0:], uf[:b0]]), DAQP_INF)
        eq = np.zeros(len(lo), dtype=bool)
        n = len(lo) - b0
        # a general row with l == u (the task rows, also scaled, and the coupling rows) is an equality
        eq[n:] = (lf[:b0] == uf[:b0]) & (np.abs(uf[:b0]) < DAQP_INF)
        return hi, lo, eq

    def solve(self):
        """DAQP's result with x = [qd; s] of the diagonal form (restored in the eliminated form) and
        prim_res its largest violation of the diagonal form's rows, as daqp_glue.c reports."""
        hi, lo, eq = self._daqp_rows()
        res = self._solve_rows(hi, lo, eq)
        if res.info.status_val == DAQP_OVERDETERMINED:
            res = self._solve_widened(hi, lo, eq, res.info.iter)
        if self.eliminated:
            res.x = osqp_form.restore_x(res.x, self.Afull, self.l, self.layout)
        res.info.prim_res = self._violation(res.x)
        return res

    def _solve_widened(self, hi, lo, eq, iters: int) -> DaqpResult:
        """daqp_glue.c solve_widened: DAQP refused dependent equalities (the task rows of a singular
        Jacobian implied only beyond primal_tol); once more, cold, with each task row an inequality
        [t - w, t + w], w = row_tol / 2 at most DAQP_TASK_BAND_MAX (a row with l == u would stay an
        equality). The coupling rows stay equalities: each has its own -s_j, so they cannot depend on
        each other or on the task rows. The next solve is cold: this active set holds inequality rows
        where it has equalities."""
        w = min(0.5 * self.row_tol, DAQP_TASK_BAND_MAX)
        task = np.zeros_like(eq)
        n = len(eq) - self.b0
        task[n : n + self.ntask] = eq[n : n + self.ntask]  # DAQP's order: [simple bounds (n); general rows]
        res = self._solve_rows(np.where(task, hi + w, hi), np.where(task, lo - w, lo), eq & ~task, warm=False)
        self.warm = False
        res.info.iter += iters
        return res

    def _solve_rows(self, hi, lo, eq, warm: bool = True) -> DaqpResult:
        import daqp

        primal_tol, dual_tol, iter_limit = DAQP_PRIMAL_TOL, DAQP_DUAL_TOL, DAQP_ITER_LIMIT
        cold = np.where(eq, DAQP_EQUALITY, 0).astype(np.int32)
        if self.model is not None and warm and self.warm and np.array_equal(eq, self.eq):
            # no sense given: DAQP starts from the last solve's active set
            e = self.model.update(H=self.H, f=self.f, A=self.A, bupper=hi, blower=lo)
        else:
            # Cold: a fresh workspace, whose iterate DAQP zeroes. qp_daqp.c prepare_sense zeroes x
            # on a cold solve: the first centre of the proximal path (H singular on s at lambda = 0),
            # which an update with a sense would keep from the last solve, so that a probe's or a
            # reset's solution depends on its data alone.
            model = daqp.Model()
            model.settings = {
                "primal_tol": primal_tol,
                "dual_tol": dual_tol,
                "iter_limit": iter_limit,
                "eq_reduction": -1,
                "presolve": 0,
                "eta_prox": DAQP_ETA_PROX,
            }
            e, _setup_time = model.setup(self.H, self.f, self.A, hi, lo, cold)
            self.model = model if e >= 0 else None  # a refused setup is tried again on the next data
        self.eq = eq
        n = self.H.shape[0]
        if e < 0:
            # DAQP refused the data (lo > hi: its infeasible flag) and kept the old; solve() would
            # answer the old problem. qp_daqp.c: x zeros, the refusal's flag, no iteration.
            self.warm = False
            return DaqpResult(np.zeros(n), DaqpInfo(int(e), 0, 0.0, 0.0))
        x, _fval, flag, info = self.model.solve()
        x = np.array(x, dtype=float)
        self.warm = flag == DAQP_OPTIMAL
        if self.warm:
            lam_all = np.asarray(info["lam"], dtype=float)
            if int(info["iterations"]) <= DAQP_REFINE_MIN_ITER and self.proximal:
                x = self._refine(x, lam_all, hi, lo, eq)
            # an active simple bound holds exactly (qp_daqp.c snap_active_bounds): DAQP's x meets it
            # only to rounding, which an exact bound check would count
            lam = lam_all[:n]
            x = np.where(lam > 0.0, hi[:n], np.where(lam < 0.0, lo[:n], x))
        return DaqpResult(x, DaqpInfo(int(flag), int(info["iterations"]), 0.0, 0.0))  # prim_res: solve()

    def _proximal(self) -> bool:
        """Whether DAQP takes its proximal path on H (daqp_update_R): a diagonal H with an entry
        within zero_tol max H_ii of 0 (lambda = 0: no cost on s), or a dense one that is not
        positive definite (the relaxed task's J'J beside a zero s block)."""
        H = self.H
        d = np.diag(H)
        hmax = float(np.max(np.abs(d), initial=0.0))
        if np.count_nonzero(H - np.diag(d)) == 0:
            return bool(np.any(d <= DAQP_ZERO_TOL * hmax))
        try:
            np.linalg.cholesky(H)
        except np.linalg.LinAlgError:
            return True
        return False

    def _refine(self, x, lam, hi, lo, eq) -> np.ndarray:
        """qp_daqp.c refine_short_prox, i.e. DAQP's daqp_refine_primal, which its proximal path
        skips after a short solve: one Newton step putting x back on its active rows (the
        equalities and the rows with a multiplier), in the metric of the proximally regularised H,
        H + eps on the zero diagonal entries (all entries for a dense H) with DAQP's eps. Without
        it a warm-started solve at lambda = 0 left an active s bound off by 2.6e-11 and the
        coupling rows by 1.5e-11 (binding_reach_tpc step 254: u_j = +7.7e-12)."""
        n = len(x)
        rows = np.vstack([np.eye(n), self.A])  # DAQP's order: [simple bounds; general rows]
        act = np.flatnonzero(eq | (lam != 0.0))
        if act.size == 0:
            return x
        b = np.where(lam[act] < 0.0, lo[act], hi[act])  # an equality has lo == hi
        r = rows[act] @ x - b
        d = np.diag(self.H)
        hmax = float(np.max(np.abs(d), initial=0.0))
        eps = max(DAQP_EPS_PROX, np.sqrt(DAQP_ZERO_TOL) * hmax)
        diagonal = np.count_nonzero(self.H - np.diag(d)) == 0
        Hr = self.H + np.diag(np.where(d <= DAQP_ZERO_TOL * hmax, eps, 0.0) if diagonal else np.full(n, eps))
        Wt = np.linalg.solve(Hr, rows[act].T)  # Hr^-1 A_W'
        return x - Wt @ np.linalg.solve(rows[act] @ Wt, r)

    def _violation(self, x) -> float:
        """daqp_glue.c row_violation on the diagonal form's rows: 0 for a non-finite x (the step
        reports QP_NONFINITE)."""
        if not np.all(np.isfinite(x)):
            return 0.0
        Ax = self.Afull @ x
        return float(np.max(np.maximum(np.maximum(self.l - Ax, Ax - self.u), 0.0), initial=0.0))

    @staticmethod
    def tipqp_status(res) -> int:
        return DAQP_TO_TIPQP.get(res.info.status_val, STATUS["QP_OTHER"])


def make_backend(name: str, osqp_settings: dict, b0: int, ntask: int, layout=None):
    """b0: the first row of the identity block (rate and s bounds); ntask: the task rows; layout
    (optional for OSQP, which otherwise reads nq off the first QP): the QPLayout."""
    if name == "osqp":
        return OsqpBackend(osqp_settings, b0, ntask, layout)
    if name == "daqp":
        return DaqpBackend(b0, ntask)
    raise ValueError(f"unknown QP backend {name!r} (expected one of {', '.join(BACKENDS)})")
