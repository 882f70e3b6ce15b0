"""Check 6b: every QP solution of a closed-loop run checked without the solver.

The QP data of each step are recomputed from the CasADi functions in Python (the logged q,
qd_prev and base pose give the task twist as the reference planner forms it); then the logged
rates x are tested against l <= A x <= u (task, TPC and joint-bound rows separately) and the
KKT stationarity P x + q + A' y = 0 with multipliers y fitted on the active rows.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..generate.osqp_code import casadi_to_csc
from ..scenario.reference_planner import ReferencePlanner
from .checks import CheckResult

ACTIVE = 1e-7  # a row counts as active when A x is this close (relative) to a bound


def _kkt_residual(Pf, qlin, A, l, u, x):
    """Least-squares multipliers on the active rows, sign-restricted by the side that is active."""
    Ax = A @ x
    scale = np.maximum(1.0, np.abs(Ax))
    at_u = np.abs(Ax - u) <= ACTIVE * scale
    at_l = np.abs(Ax - l) <= ACTIVE * scale
    act = np.flatnonzero(at_u | at_l)
    grad = Pf @ x + qlin
    if act.size == 0:
        return float(np.max(np.abs(grad))), 0
    Aa = A[act].T
    y, *_ = np.linalg.lstsq(Aa, -grad, rcond=None)
    # An upper-active row (not an equality) must push with y >= 0, a lower-active one with y <= 0.
    only_u = at_u[act] & ~at_l[act]
    only_l = at_l[act] & ~at_u[act]
    wrong = int(np.sum(only_u & (y < -1e-6 * max(1.0, np.max(np.abs(y))))) + np.sum(only_l & (y > 1e-6 * max(1.0, np.max(np.abs(y))))))
    r = Aa @ y + grad
    return float(np.max(np.abs(r)) / max(1.0, np.max(np.abs(grad)))), wrong


def check_qp_solutions(sc, sym, osqp_settings, log, cols, tol=1e-6) -> list[CheckResult]:
    cfg = sc.cfg
    ref = ReferencePlanner(sym.functions, cfg, osqp_settings)
    c = {n: i for i, n in enumerate(cols)}
    q_i = [c[f"q_{s}"] for s in cfg.suffixes]
    qd_i = [c[f"qd_{s}"] for s in cfg.suffixes]
    pose_i = [c["base_x"], c["base_y"], c["base_yaw"]]
    ntask, ns = cfg.ntask, cfg.ns
    csp = np.asarray(sc.csp).reshape(-1)
    e = dict(task=0.0, tpc=0.0, bounds=0.0, kkt=0.0, sign=0, prim=0.0, dual=0.0, tpc_active=0)
    qd_prev = np.zeros(cfg.nq)
    n = len(log)
    for k in range(n):
        row = log[k]
        q, x, pose = row[q_i], row[qd_i], row[pose_i]
        task = ref.task_twist(q, pose, sc.ee_ref_p[k + 1], sc.ee_ref_R[k + 1], sc.task_gain)
        P, qlin, A, l, u = sym.functions["qp"](q, qd_prev, sc.g_C, sc.load[k], task, sc.lam[k], float(sc.tpc_on), csp,
                                               sc.posture_target, sc.posture_weight, sc.limit_weight)
        Pu = casadi_to_csc(P)
        Pf = (Pu + sp.triu(Pu, 1).T).toarray()
        A = casadi_to_csc(A).toarray()
        qlin, l, u = (np.array(v).ravel() for v in (qlin, l, u))
        Ax = A @ x
        viol = np.maximum(0.0, np.maximum(Ax - u, l - Ax))
        e["task"] = max(e["task"], float(np.max(viol[:ntask], initial=0.0)))
        e["tpc"] = max(e["tpc"], float(np.max(viol[ntask:ntask + ns], initial=0.0)))
        if ns and np.max(Ax[ntask:ntask + ns] - u[ntask:ntask + ns]) > -ACTIVE * max(1.0, np.max(np.abs(u[ntask:ntask + ns]))):
            e["tpc_active"] += 1
        e["bounds"] = max(e["bounds"], float(np.max(viol[ntask + ns:], initial=0.0)))
        kkt, wrong = _kkt_residual(Pf, qlin, A, l, u, x)
        e["kkt"] = max(e["kkt"], kkt)
        e["sign"] += wrong
        if "prim_res" in c:
            e["prim"] = max(e["prim"], float(row[c["prim_res"]]))
            e["dual"] = max(e["dual"], float(row[c["dual_res"]]))
        qd_prev = x
    name = sc.name
    return [
        CheckResult(f"QP solutions {name}: task equality residual |J qd - xdot|", n, e["task"], tol),
        CheckResult(f"QP solutions {name}: TPC rows, max(A_T qd - B_T, 0)", n, e["tpc"], tol,
                    f"a TPC row active in {e['tpc_active']} steps"),
        CheckResult(f"QP solutions {name}: joint bounds (31)-(35), max violation", n, e["bounds"], tol),
        CheckResult(f"QP solutions {name}: KKT stationarity |Px + q + A'y| (relative, y fitted)", n, e["kkt"], 1e-5,
                    f"{e['sign']} multipliers of the wrong sign; solver-reported max prim_res {e['prim']:.2e}, dual_res {e['dual']:.2e}"),
    ]
