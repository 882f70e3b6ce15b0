"""Check 6b: every QP solution of a closed-loop run checked without the solver.

The QP data of each step are recomputed from the CasADi functions in Python (the logged q,
qd_prev and base pose give the task twist as the reference planner forms it). The log holds the
command qd; the QP's x = [qd; s] is completed with s = A_T qd - B_T from the coupling rows
(qp_layout.QPLayout.x_of), the u_j of the command itself, whatever s the solver held: so the
coupling rows hold exactly and the s-bound rows are the tip-over rows u_j <= 0 of the command.
Then x is tested against l <= A x <= u (task, TPC and joint-bound rows separately) and the KKT
stationarity P x + q + A' y = 0 with multipliers y fitted on the active rows.

Every solved step is checked (OK, MARGIN_LOW, TASK_RELAXED, TASK_SCALED: the statuses
interface.is_solved accepts); a TASK_RELAXED step against the QP the runtime solved there, the task
as a penalty (reference_planner.relaxed), a TASK_SCALED one against its task rows scaled by the
logged task_scale, at the reference time the step asked for (ref_t). The active tip-over rows are counted, and their multipliers are
fitted a second time with every sign imposed (y >= 0 on an s bound active at its upper bound): the
stationarity of that fit is the KKT check of the TPC at the edge of stability, since an
unconstrained least-squares fit can hide a wrong sign behind a non-unique y.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.optimize import lsq_linear

from ..generate.osqp_code import casadi_to_csc
from ..interface import STATUS, is_solved
from ..scenario import ref_time
from ..scenario.qp_layout import QPLayout
from ..scenario.reference_planner import ReferencePlanner, qp_at_step
from .checks import CheckResult

ACTIVE = 1e-7  # a row counts as active when A x is this close (relative) to a bound


def _active(A, l, u, x):
    Ax = A @ x
    scale = np.maximum(1.0, np.abs(Ax))
    return np.abs(Ax - u) <= ACTIVE * scale, np.abs(Ax - l) <= ACTIVE * scale


def _kkt_residual(Pf, qlin, A, l, u, x):
    """Least-squares multipliers on the active rows, sign-restricted by the side that is active."""
    at_u, at_l = _active(A, l, u, x)
    act = np.flatnonzero(at_u | at_l)
    grad = Pf @ x + qlin
    if act.size == 0:
        return float(np.max(np.abs(grad))), 0
    Aa = A[act].T
    y, *_ = np.linalg.lstsq(Aa, -grad, rcond=None)
    # An upper-active row (not an equality) must push with y >= 0, a lower-active one with y <= 0.
    only_u = at_u[act] & ~at_l[act]
    only_l = at_l[act] & ~at_u[act]
    wrong = int(
        np.sum(only_u & (y < -1e-6 * max(1.0, np.max(np.abs(y)))))
        + np.sum(only_l & (y > 1e-6 * max(1.0, np.max(np.abs(y)))))
    )
    r = Aa @ y + grad
    return float(np.max(np.abs(r)) / max(1.0, np.max(np.abs(grad)))), wrong


def signed_multipliers(Pf, qlin, A, l, u, x):
    """KKT with the signs imposed: y on the active rows from min |P x + q + A_a' y| subject to
    y >= 0 on rows active only at u, y <= 0 on rows active only at l (free on equalities).

    Returns (relative stationarity residual, y on all rows (0 off the active set), active mask)."""
    at_u, at_l = _active(A, l, u, x)
    act = np.flatnonzero(at_u | at_l)
    grad = Pf @ x + qlin
    y = np.zeros(A.shape[0])
    if act.size == 0:
        return float(np.max(np.abs(grad)) / max(1.0, np.max(np.abs(grad)))), y, at_u | at_l
    lo = np.where(at_u[act] & ~at_l[act], 0.0, -np.inf)
    hi = np.where(at_l[act] & ~at_u[act], 0.0, np.inf)
    fit = lsq_linear(A[act].T, -grad, bounds=(lo, hi), method="bvls", tol=1e-14, lsmr_tol=None)
    y[act] = fit.x
    r = A[act].T @ fit.x + grad
    return float(np.max(np.abs(r)) / max(1.0, np.max(np.abs(grad)))), y, at_u | at_l


def relaxed_data(cfg, P, qlin, A, l, u, task, weight):
    """The QP a TASK_RELAXED step solved (step.c relax_task, reference_planner.relaxed): P + 2 w J'J
    (upper triangle), q - 2 w J' task, the task rows unbounded. Dense, full (symmetric) P. J is the
    task rows' full width: its s columns are zero, so the penalty sits on the qd block."""
    nt = cfg.ntask
    J = A[:nt]
    Pf = P + 2.0 * weight * J.T @ J
    q_new = qlin - 2.0 * weight * J.T @ task
    l_new, u_new = l.copy(), u.copy()
    l_new[:nt], u_new[:nt] = -1e30, 1e30
    return Pf, q_new, l_new, u_new


def check_qp_solutions(sc, sym, osqp_settings, log, cols, tol=1e-6, label: str | None = None) -> list[CheckResult]:
    """log: the compiled run's rows up to (not including) its first step that is not solved.
    label: how the rows name the run (default the scenario's name; check 6 adds the backend)."""
    cfg = sc.cfg
    ref = ReferencePlanner(sym.functions, cfg, osqp_settings)
    c = {n: i for i, n in enumerate(cols)}
    q_i = [c[f"q_{s}"] for s in cfg.suffixes]
    qd_i = [c[f"qd_{s}"] for s in cfg.suffixes]
    pose_i = [c["base_x"], c["base_y"], c["base_yaw"]]
    L = QPLayout.of(cfg)
    csp = np.asarray(sc.csp).reshape(-1)
    e = dict(
        task=0.0,
        tpc=0.0,
        bounds=0.0,
        kkt=0.0,
        sign=0,
        prim=0.0,
        dual=0.0,
        tpc_active=0,
        tpc_rows=0,
        tpc_kkt=0.0,
        tpc_y_min=np.inf,
        tpc_y_max=-np.inf,
        tpc_y_pos=0,
        relaxed=0,
    )
    weight = float(getattr(sc, "task_relax_weight", 0.0))
    qd_prev = np.zeros(cfg.nq)
    status = log[:, c["qp_status"]] if len(log) else np.zeros(0)
    if not np.all(is_solved(status)):
        raise ValueError("check_qp_solutions: the log holds a step that was not solved")
    n = len(log)
    by_status = {
        name: int(np.sum(status == STATUS[name])) for name in ("OK", "MARGIN_LOW", "TASK_RELAXED", "TASK_SCALED")
    }
    # the reference each step asked for (run.c: late or early after a scaled task), and its scale
    targets = ref_time.targets_of_log(log[:, c["ref_t"]], cfg.dt, sc.n_steps) if "ref_t" in c else np.arange(1, n + 1.0)
    scales = log[:, c["task_scale"]] if "task_scale" in c else np.ones(n)
    for k in range(n):
        row = log[k]
        q, qd, pose = row[q_i], row[qd_i], row[pose_i]
        ref_p, ref_R = ref_time.ref_at(sc.ee_ref_p, sc.ee_ref_R, float(targets[k]))
        task = ref.task_twist(q, pose, ref_p, ref_R, sc.task_gain)
        if status[k] == STATUS["TASK_SCALED"]:
            task = scales[k] * task  # the rows the accepted probe met: J qd = s xdot
        P, qlin, A, l, u = qp_at_step(sym.functions["qp"], sc, k, q, qd_prev, task, csp)
        Pu = casadi_to_csc(P)
        Pf = (Pu + sp.triu(Pu, 1).T).toarray()
        A = casadi_to_csc(A).toarray()
        qlin, l, u = (np.array(v).ravel() for v in (qlin, l, u))
        x = L.x_of(A, l, qd)
        Ax = A @ x
        viol = np.maximum(0.0, np.maximum(Ax - u, l - Ax))
        if status[k] == STATUS["TASK_RELAXED"]:
            # the task was a penalty at this step: its residual is the point, not an error
            e["relaxed"] += 1
            Pf, qlin, l, u = relaxed_data(cfg, Pf, qlin, A, l, u, task, weight)
        else:
            e["task"] = max(e["task"], float(np.max(viol[L.task], initial=0.0)))
        # u_j of the command against its bound (0 with the TPC on): the s-bound rows at x = [qd; u]
        e["tpc"] = max(e["tpc"], float(np.max(L.tpc_excess(A, l, u, qd), initial=0.0)))
        e["bounds"] = max(e["bounds"], float(np.max(viol[L.rate], initial=0.0)))
        kkt, wrong = _kkt_residual(Pf, qlin, A, l, u, x)
        e["kkt"] = max(e["kkt"], kkt)
        e["sign"] += wrong
        if L.ns and sc.tpc_on:
            res, y, act = signed_multipliers(Pf, qlin, A, l, u, x)
            tpc_act = act[L.sbound]
            if tpc_act.any():
                e["tpc_active"] += 1
                e["tpc_rows"] += int(tpc_act.sum())
                y_t = y[L.sbound][tpc_act]
                e["tpc_y_min"] = min(e["tpc_y_min"], float(y_t.min()))
                e["tpc_y_max"] = max(e["tpc_y_max"], float(y_t.max()))
                e["tpc_y_pos"] += int(np.sum(y_t > 0.0))
                e["tpc_kkt"] = max(e["tpc_kkt"], res)
        if "prim_res" in c:
            e["prim"] = max(e["prim"], float(row[c["prim_res"]]))
            e["dual"] = max(e["dual"], float(row[c["dual_res"]]))
        qd_prev = qd
    name = label or sc.name
    seen = ", ".join(f"{v} {k}" for k, v in by_status.items() if v)
    out = [
        CheckResult(
            f"QP solutions {name}: task equality residual |J qd - xdot|",
            n - e["relaxed"],
            e["task"],
            tol,
            f"solved steps checked: {seen or 'none'} ({e['relaxed']} relaxed steps against their penalty QP)",
        ),
        CheckResult(
            f"QP solutions {name}: TPC rows, max(A_T qd - B_T, 0)",
            n,
            e["tpc"],
            tol,
            f"a TPC row active in {e['tpc_active']} steps",
        ),
        CheckResult(f"QP solutions {name}: joint bounds (31)-(35), max violation", n, e["bounds"], tol),
        CheckResult(
            f"QP solutions {name}: KKT stationarity |Px + q + A'y| (relative, y fitted)",
            n,
            e["kkt"],
            1e-5,
            f"{e['sign']} multipliers of the wrong sign; solver-reported max prim_res {e['prim']:.2e}, dual_res {e['dual']:.2e}",
        ),
    ]
    if e["tpc_active"]:
        out.append(
            CheckResult(
                f"QP solutions {name}: active TPC rows, KKT with y >= 0 imposed (relative)",
                e["tpc_active"],
                e["tpc_kkt"],
                1e-5,
                f"{e['tpc_rows']} active TPC rows in {e['tpc_active']} steps, multipliers in [{e['tpc_y_min']:.3g}, "
                f"{e['tpc_y_max']:.3g}], {e['tpc_y_pos']} positive",
            )
        )
    return out
