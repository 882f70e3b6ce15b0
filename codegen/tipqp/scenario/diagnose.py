"""Why a step's QP had no solution: which of its constraint groups contradict each other.

The QP of that step is rebuilt from the symbolic functions and its feasibility is decided
by an LP solver (HiGHS, through scipy) group by group, so the reason reported is a
property of the constraints, not of OSQP's infeasibility detection.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from ..symbolic.quantities import OSQP_INFTY
from . import ref_time
from .qp_layout import QPLayout
from .reference_planner import ReferencePlanner, qp_at_step


def _feasible(A_eq, b_eq, A_ub, b_ub, lo, hi) -> bool:
    n = len(lo)
    res = linprog(np.zeros(n), A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=list(zip(lo, hi)), method="highs")
    return res.status == 0


def _step_data(sym, run, k: int):
    """Step k's task twist and its QP (A dense, l, u) as the planner formed them, from the log."""
    cfg, sc = sym.cfg, run.sc
    q = run.cols_of([f"q_{s}" for s in cfg.suffixes])[k]
    qd_prev = run.cols_of([f"qd_{s}" for s in cfg.suffixes])[k - 1] if k > 0 else np.zeros(cfg.nq)
    pose = run.cols_of(["base_x", "base_y", "base_yaw"])[k]
    T = ref_time.targets_of_log(run.col("ref_t"), cfg.dt, sc.n_steps)[k] if "ref_t" in run.c else k + 1
    ref_p, ref_R = ref_time.ref_at(sc.ee_ref_p, sc.ee_ref_R, T)
    task = ReferencePlanner(sym.functions, cfg, {}).task_twist(q, pose, ref_p, ref_R, sc.task_gain)
    _, _, A, l, u = qp_at_step(sym.functions["qp"], sc, k, q, qd_prev, task, sc.csp.reshape(-1))
    return task, np.array(A), np.array(l).ravel(), np.array(u).ravel()


def _qd_rows(sym, run, k: int):
    """Step k's constraints in qd alone: (task, J, the task rows' values, the rate box lo, hi,
    A_T and B_T of the edges whose TPC is set). The QP's s = A_T qd - B_T is substituted (its
    bound s <= s_hi is A_T qd <= B_T + s_hi), so the LPs below need no s variables."""
    L = QPLayout.of(sym.cfg)
    task, A, l, u = _step_data(sym, run, k)
    s_hi = u[L.sbound]
    on = s_hi < OSQP_INFTY
    A_T, B_T = A[L.couple, L.qd][on], (l[L.couple] + s_hi)[on]
    return task, A[L.task, L.qd], u[L.task], l[L.rate], u[L.rate], A_T, B_T


def path_motion_exists(sym, run, k: int) -> bool:
    """Whether some rate within step k's bounds keeps the TPC rows and moves the end-effectors
    along their task at some speed s >= 0 (J qd = s xdot): an LP over (qd, s), no solver tolerance."""
    cfg = sym.cfg
    task, J, _task_b, lo, hi, A_T, B_T = _qd_rows(sym, run, k)
    if np.any(lo > hi):
        return False
    rows = len(B_T) > 0
    res = linprog(
        np.zeros(cfg.nq + 1),
        A_ub=np.c_[A_T, np.zeros(len(B_T))] if rows else None,
        b_ub=B_T if rows else None,
        A_eq=np.c_[J, -task],
        b_eq=np.zeros(cfg.ntask),
        bounds=list(zip(lo, hi)) + [(0.0, None)],
        method="highs",
    )
    return res.status == 0


def infeasibility_reason(sym, run, k: int) -> str:
    """A sentence on the constraints of step k of `run` (a log_view.Run whose step k failed)."""
    cfg = sym.cfg
    _task, J, task_b, lo, hi, A_T, B_T = _qd_rows(sym, run, k)
    nq = cfg.nq
    crossed = [cfg.suffixes[j] for j in range(nq) if lo[j] > hi[j] + 1e-12]
    if crossed:
        return "the joint-rate bounds contradict each other for " + ", ".join(crossed)
    tpc_rows = len(B_T) > 0
    pinned = [cfg.suffixes[j] for j in range(nq) if hi[j] - lo[j] < 1e-9]
    with_task = _feasible(J, task_b, None, None, lo, hi)
    with_tpc = _feasible(None, None, A_T, B_T, lo, hi) if tpc_rows else True
    everything = _feasible(J, task_b, A_T, B_T, lo, hi) if tpc_rows else with_task
    pinned_txt = f" (joints held at a range limit: {', '.join(pinned)})" if pinned else ""
    if everything:
        return (
            "an LP solver finds the step's constraints feasible, so the failure is the QP solver's "
            "(its infeasibility test or iteration limit)"
        )
    if not with_task:
        return f"the end-effector task cannot be met within the joint-rate bounds{pinned_txt}"
    if not with_tpc:
        return f"no joint rates within the bounds keep the ZMP in the CSP{pinned_txt}"
    return (
        "the task and the tip-over constraint each hold within the joint-rate bounds, but not together"
        f"{pinned_txt}: keeping the ZMP inside the CSP would need the end-effectors to move "
        "(the case where the paper calls for re-planning the mission)"
    )
