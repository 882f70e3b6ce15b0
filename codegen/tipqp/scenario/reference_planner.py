"""The Python reference planner: CasADi numeric evaluation + a QP solver's Python interface
(OSQP's, or the pip `daqp` package: qp_backends.py).

It runs the same loop as the compiled runtime (runtime/src/) but shares none of its C code,
so agreement between the two checks the generated C, the runtime's QP backend and the loop.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from scipy.spatial.transform import Rotation

from ..generate.osqp_code import casadi_to_csc
from ..interface import STATUS, config_log_columns, is_solved
from ..symbolic.quantities import OSQP_INFTY
from . import ref_time
from .frames import rz
from .qp_backends import OSQP_TO_TIPQP, make_backend
from .qp_layout import QPLayout
from .scenario import Scenario

__all__ = ["OSQP_TO_TIPQP", "ReferencePlanner", "log_columns", "qp_at_step", "se2_step"]

STATUS_OK = STATUS["OK"]
TIPQP_QP_OTHER = STATUS["QP_OTHER"]
TIPQP_PRIMAL_INFEASIBLE = STATUS["QP_PRIMAL_INFEASIBLE"]
TIPQP_WARN_TASK_RELAXED = STATUS["TASK_RELAXED"]
TIPQP_WARN_MARGIN_LOW = STATUS["MARGIN_LOW"]
TIPQP_WARN_TASK_SCALED = STATUS["TASK_SCALED"]
TIPQP_TIP_UNAVOIDABLE = STATUS["TIP_UNAVOIDABLE"]
QP_FAILURES = range(STATUS["QP_PRIMAL_INFEASIBLE"], STATUS["QP_OTHER"] + 1)

# runtime/src/internal.h and task_scale.c: the bisections' probes and the scale search
SCALE_PROBES = 7
TIP_PROBES = 8
SCALE_MAX = 2.0
SCALE_REACH = (1.0 / 16.0, 1.0 / 8.0, 1.0 / 4.0, 1.0 / 2.0, 1.0)


def se2_step(pose, V_C, dt):
    """Exact SE(2) exponential of the constant body twist (vx, vy, wz) over dt."""
    x, y, yaw = pose
    vx, vy, wz = V_C[0], V_C[1], V_C[5]
    th = wz * dt
    if abs(th) > 1e-9:
        a, b = np.sin(th) / wz, (1.0 - np.cos(th)) / wz
    else:
        a, b = dt * (1.0 - th * th / 6.0), dt * th / 2.0
    dx, dy = a * vx - b * vy, b * vx + a * vy
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([x + c * dx - s * dy, y + s * dx + c * dy, yaw + th])


def log_columns(cfg) -> list[str]:
    """The compiled run()'s columns (tipqp.interface), so both planners' logs read the same."""
    return config_log_columns(cfg)


def qp_at_step(f_qp, sc, k: int, q, qd_prev, task, csp):
    """The generated qp function's data at scenario step k (P, q, A, l, u): the one place that
    lists its eleven inputs in order, for the planner and for the checks that rebuild its QPs."""
    return f_qp(
        q,
        qd_prev,
        sc.g_C,
        sc.load[k],
        task,
        sc.lam[k],
        float(sc.tpc_on),
        csp,
        sc.posture_target,
        sc.posture_weight,
        sc.limit_weight,
    )


class ReferencePlanner:
    def __init__(self, functions: dict, cfg, osqp_settings: dict, backend: str | None = None):
        """backend: "osqp" or "daqp"; None: planner.toml's [solver] backend, as the compiled
        planner starts with (robot.h TIPQP_QP_BACKEND_DEFAULT)."""
        self.f = functions
        self.cfg = cfg
        self.settings = {k: v for k, v in osqp_settings.items() if k != "verbose"}
        self.backend = backend or cfg.solver.get("backend", "osqp")
        self.layout = QPLayout.of(cfg)
        self.solver = make_backend(self.backend, self.settings, self.layout.b0, self.layout.nt)
        self._room_checked = False  # relaxed(): P's pattern holds J'J (checked on the first call)

    def ee_world(self, q, pose):
        p_C, R_C = self.f["fk"](q)
        nee = len(self.cfg.end_effectors)
        p_C = np.array(p_C).reshape(nee, 3)
        R_C = np.array(R_C).reshape(nee, 3, 3).transpose(0, 2, 1)  # column-major blocks
        Rz = rz(pose[2])
        return np.array([pose[0], pose[1], 0.0]) + p_C @ Rz.T, np.einsum("ij,ejk->eik", Rz, R_C)

    def task_twist(self, q, pose, ref_p, ref_R, gain):
        p_W, R_W = self.ee_world(q, pose)
        Rz = rz(pose[2])
        dt = self.cfg.dt
        out = []
        for k, ee in enumerate(self.cfg.end_effectors):
            v = gain * (ref_p[k] - p_W[k]) / dt
            w = gain * Rotation.from_matrix(ref_R[k] @ R_W[k].T).as_rotvec() / dt
            twist = np.concatenate([Rz.T @ v, Rz.T @ w])
            out.append(twist[: ee.dim])
        return np.concatenate(out)

    def solve(self, P, qlin, A, l, u):
        """The step's QP, warm-started from the last solve (the result's x = [qd; s] and info)."""
        P, A = casadi_to_csc(P), casadi_to_csc(A)
        qlin, l, u = (np.array(x).ravel() for x in (qlin, l, u))
        self.solver.update(P=P, qlin=qlin, A=A, l=l, u=u)
        return self.solver.solve()

    def x_of(self, res) -> np.ndarray:
        """The result's x = [qd; s] as floats (NaN where the backend returned none)."""
        if res.x is None:
            return np.full(self.layout.n, np.nan)
        return np.array(res.x, dtype=float)

    def status_of(self, res) -> int:
        """The runtime's code for the backend's raw status (osqp_glue.c / daqp_glue.c status maps)."""
        return self.solver.tipqp_status(res)

    def cold(self):
        """qp_backend.c priv_qp_reset: the next solve starts cold."""
        self.solver.reset()

    def probe(self, A, l, u, tol, P=None, qlin=None):
        """task_scale.c priv_probe: a cold re-solve with new bounds (and P, q when given), accepted
        when its x meets every row within tol, whatever the backend's status. (x or None, result,
        stalled: rejected at the iteration limit)."""
        if P is None:
            self.solver.update(l=l, u=u)
        else:
            self.solver.update(P=P, qlin=qlin, A=A, l=l, u=u)
        self.cold()
        res = self.solver.solve()
        stalled = self.status_of(res) == STATUS["QP_MAX_ITER"]
        x = self.x_of(res)
        if not np.all(np.isfinite(x)):
            return None, res, stalled
        Ax = A @ x
        ok = bool(np.all(Ax >= l - tol) and np.all(Ax <= u + tol))
        return (x if ok else None), res, stalled and not ok

    def scale_task(self, A, l, u, task, tol):
        """task_scale.c priv_scale_task: the task scale nearest to 1 found, (s, x, result) or None."""
        rows = self.layout.task
        best = {}

        def attempt(s):
            """The verdict: ok, no, or stalled (rejected at the iteration limit: at s = 0, the search ends)."""
            lo, hi = l.copy(), u.copy()
            lo[rows] = hi[rows] = s * task
            x, res, stalled = self.probe(A, lo, hi, tol)
            if x is not None:
                best.update(x=x, res=res)
                return "ok"
            return "stalled" if stalled else "no"

        good, bad = -1.0, 1.0
        v = attempt(0.0)
        if v == "ok":
            good = 0.0
        elif v == "stalled":
            return None
        else:
            for d in SCALE_REACH:
                for c in (1.0 - d, 1.0 + d):
                    if good < 0.0 and 0.0 < c <= SCALE_MAX and attempt(c) == "ok":
                        good = c
            if good < 0.0:
                return None
        for _ in range(SCALE_PROBES):
            mid = 0.5 * (good + bad)
            if attempt(mid) == "ok":
                good = mid
            else:
                bad = mid
        return good, best["x"], best["res"]

    def safe_command(self, P, A, l, u, b, tol):
        """fallback.c priv_safe_command: min |qd - b|^2 over the TPC and rate rows (b clipped into
        the rate box), else the least max_j u_j by bisection. (qd, kind) with kind "safe" or
        "least_tip"."""
        L = self.layout
        l, u = l.copy(), u.copy()
        cmd = np.clip(b, l[L.rate], u[L.rate])
        l[L.task], u[L.task] = -OSQP_INFTY, OSQP_INFTY
        s_hi = u[L.sbound].copy()
        # the coupling rows fix s = A_T qd - B_T: the clipped brake's own s against the s bounds
        excess = float(np.max(L.u_of(A, l, cmd) - s_hi)) if L.ns else -np.inf
        if excess <= 0.0:
            return cmd, "safe"
        # the distance cost on qd alone: s has no cost of its own, the coupling rows fix it
        Pd = P.copy()
        rows = Pd.indices
        cols = np.repeat(np.arange(Pd.shape[1]), np.diff(Pd.indptr))
        Pd.data = np.where((rows == cols) & (cols < L.nq), 2.0, 0.0)
        qlin = np.concatenate([-2.0 * cmd, np.zeros(L.ns)])
        x, _, _ = self.probe(A, l, u, tol, P=Pd, qlin=qlin)
        if x is not None:
            return x[L.qd], "safe"
        lo, hi, best = 0.0, excess, cmd
        for _ in range(TIP_PROBES):
            mid = 0.5 * (lo + hi)
            u[L.sbound] = s_hi + mid
            x, _, _ = self.probe(A, l, u, tol)
            if x is not None:
                hi, best = mid, x[L.qd]
            else:
                lo = mid
        return best, "least_tip"

    def _check_room(self, Pc, Ac):
        """step.c's pattern check: P's pattern holds every (r, c), r <= c < nq, where J'J is
        structurally nonzero, so the relaxed task's 2w J'J fits P's values without a new pattern
        (quantities.qp_data leaves that room as structural zeros)."""
        L = self.layout
        Jp = sp.csc_matrix(Ac[L.task, L.qd], dtype=float, copy=True)  # structural zeros kept: the pattern counts
        Jp.data[:] = 1.0
        need = sp.triu(Jp.T @ Jp).tocoo()
        Pp = sp.csc_matrix(Pc, dtype=float, copy=True)
        Pp.data[:] = 1.0
        missing = [(int(r), int(c)) for r, c in zip(need.row, need.col) if Pp[r, c] == 0.0]
        if missing:
            raise ValueError(f"relaxed task: P's pattern lacks {len(missing)} entries of J'J, e.g. {missing[0]}")
        self._room_checked = True

    def relaxed(self, P, qlin, A, l, u, task, weight):
        """The runtime's second chance (step.c relax_task): the task rows as a weighted penalty,
        P += 2w J'J on the qd block, qlin[:nq] -= 2w J' task, the task rows unbounded."""
        L = self.layout
        Pc, Ac = casadi_to_csc(P), casadi_to_csc(A)
        if not self._room_checked:
            self._check_room(Pc, Ac)
        J = Ac[L.task, L.qd].toarray()
        JtJ = np.triu(2.0 * weight * J.T @ J)
        rows = Pc.indices
        cols = np.repeat(np.arange(Pc.shape[1]), np.diff(Pc.indptr))
        in_qd = cols < L.nq  # P is upper triangular: rows <= cols < nq
        P_new = Pc.copy()
        P_new.data[in_qd] += JtJ[rows[in_qd], cols[in_qd]]
        q_new = np.array(qlin, dtype=float).ravel()
        q_new[L.qd] -= 2.0 * weight * J.T @ task
        l_new, u_new = np.array(l).ravel().copy(), np.array(u).ravel().copy()
        l_new[L.task], u_new[L.task] = -OSQP_INFTY, OSQP_INFTY
        self.solver.update(P=P_new, qlin=q_new, A=Ac, l=l_new, u=u_new)
        self.cold()
        return self.solver.solve()

    def tightened(self, A, l, u):
        """step.c's tighten_rows, tol = the backend's stopping tolerance where |A x| <= S over the
        rate box: the rate rows moved inwards by 2 tol, the set s bounds by 3 tol (u = s plus the
        coupling rows' residual: a solution meets both rows within tol, so u <= -tol), so a solved
        step meets the model's rows exactly. Task and coupling rows stay as they are."""
        L = self.layout
        Ac = casadi_to_csc(A)
        l, u = np.array(l, dtype=float).ravel().copy(), np.array(u, dtype=float).ravel().copy()
        l, u = np.maximum(l, -OSQP_INFTY), np.minimum(u, OSQP_INFTY)
        xmax = np.maximum(np.abs(l[L.rate]), np.abs(u[L.rate]))
        # the s columns are left out of S: s is bounded by B_T and the qd part of its coupling row
        S = max(float(np.max(abs(Ac[:, L.qd]) @ xmax)), float(np.max(np.abs(l[L.couple]), initial=0.0)))
        tol = self.solver.tol(S)
        self.row_tol = tol  # step.c: a re-solve's x within it meets the original rows
        self.solver.row_tol = tol  # DAQP's re-solve of dependent task rows widens them by half of it
        lo, hi = l[L.rate] + 2.0 * tol, u[L.rate] - 2.0 * tol
        narrow = lo > hi
        mid = 0.5 * (l[L.rate] + u[L.rate])
        l[L.rate], u[L.rate] = np.where(narrow, mid, lo), np.where(narrow, mid, hi)
        s_hi = u[L.sbound]
        u[L.sbound] = np.where(s_hi < OSQP_INFTY, s_hi - 3.0 * tol, s_hi)
        return l, u

    def run(self, sc: Scenario):
        cfg = self.cfg
        dt = cfg.dt
        q, qd_prev, pose = sc.q0.copy(), np.zeros(cfg.nq), sc.base0.copy()
        csp = sc.csp.reshape(-1)
        rows = []
        result = STATUS_OK
        tau = 0.0  # run.c: the reference time in steps
        weight = getattr(sc, "task_relax_weight", 0.0)
        for k in range(sc.n_steps):
            t0 = time.perf_counter()
            T = ref_time.target(tau, k, sc.n_steps)
            ref_p, ref_R = ref_time.ref_at(sc.ee_ref_p, sc.ee_ref_R, T)
            task = self.task_twist(q, pose, ref_p, ref_R, sc.task_gain)
            data = qp_at_step(self.f["qp"], sc, k, q, qd_prev, task, csp)
            crossed = np.any(np.array(data[3]) > np.array(data[4]))
            if not crossed:  # l > u: OSQP refuses it untouched
                data = (*data[:3], *self.tightened(data[2], data[3], data[4]))
            res = self.solve(*data)
            status = self.status_of(res)
            x = self.x_of(res)
            if status == STATUS_OK and not np.all(np.isfinite(x)):
                status = STATUS["QP_NONFINITE"]
            qd = x[self.layout.qd]  # the command; s is the solver's copy of u, the monitor's is below
            scale, have_cmd = (1.0 if status == STATUS_OK else 0.0), status == STATUS_OK
            if status in QP_FAILURES and not crossed:
                have_cmd, status, scale, qd, res = self.recover(data, task, weight, status, qd_prev, res)
            if not have_cmd:
                # fallback.c: brake towards rest within the acceleration limits
                qd = np.sign(qd_prev) * np.maximum(np.abs(qd_prev) - cfg.brake, 0.0)
            if status in QP_FAILURES or status in (TIPQP_TIP_UNAVOIDABLE, TIPQP_WARN_TASK_SCALED):
                self.cold()  # step.c: the next step does not warm-start from a failed solve or a probe
            mon = self.f["monitor"](q, qd_prev, qd, sc.g_C, sc.load[k], csp)
            u, zmp, V_C = (np.array(x).ravel() for x in (mon[0], mon[2], mon[3]))
            margin = -float(np.max(u))
            threshold = getattr(sc, "margin_threshold", 0.0)
            if status == STATUS_OK and sc.tpc_on and threshold > 0.0 and margin < threshold:
                status = TIPQP_WARN_MARGIN_LOW  # step.c: the re-planning trigger, not a fault
            step_us = (time.perf_counter() - t0) * 1e6
            now_p, now_R = ref_time.ref_at(sc.ee_ref_p, sc.ee_ref_R, tau)
            p_W, R_W = self.ee_world(q, pose)
            pos_err = np.linalg.norm(now_p - p_W, axis=1)
            rot_err = [np.linalg.norm(Rotation.from_matrix(now_R[e] @ R_W[e].T).as_rotvec()) for e in range(len(p_W))]
            rows.append(
                np.concatenate(
                    [
                        [k * dt],
                        zmp,
                        [np.linalg.norm(u)],
                        u,
                        pos_err,
                        rot_err,
                        [status, res.info.iter, step_us],
                        qd,
                        q,
                        pose,
                        [res.info.prim_res, res.info.dual_res, margin, scale, tau * dt],
                    ]
                )
            )
            if not is_solved(status):
                if not getattr(sc, "continue_on_fault", False):
                    return status, np.array(rows), log_columns(cfg)
                if is_solved(result):
                    result = status  # run.c: the first fault wins over any warning
            elif status != STATUS_OK and result == STATUS_OK:
                result = status  # the first warning, as run() returns it
            tau = ref_time.advance(tau, T, scale)
            q = q + dt * qd
            pose = se2_step(pose, V_C, dt)
            qd_prev = qd
        return result, np.array(rows), log_columns(cfg)

    def recover(self, data, task, weight, failed, qd_prev, res):
        """step.c plan() after the QP failed: task scaling, the relaxed task, the safe command, the
        least tip-over. Returns (have_cmd, status, task scale, qd, the result logged)."""
        cfg = self.cfg
        P, qlin, A, l, u = data
        Pc, Ac = casadi_to_csc(P), casadi_to_csc(A)
        l, u = np.asarray(l, dtype=float), np.asarray(u, dtype=float)
        scaled = self.scale_task(Ac, l, u, task, self.row_tol)
        if scaled is not None:
            s, x, r = scaled
            return True, TIPQP_WARN_TASK_SCALED, s, x[self.layout.qd], r
        if failed == TIPQP_PRIMAL_INFEASIBLE and weight > 0.0:
            r = self.relaxed(*data, task, weight)
            x = self.x_of(r)
            if self.status_of(r) == STATUS_OK and np.all(np.isfinite(x)):
                return True, TIPQP_WARN_TASK_RELAXED, 0.0, x[self.layout.qd], r
            res = r
        brake = np.sign(qd_prev) * np.maximum(np.abs(qd_prev) - cfg.brake, 0.0)
        qd, kind = self.safe_command(Pc, Ac, l, u, brake, self.row_tol)
        return True, (failed if kind == "safe" else TIPQP_TIP_UNAVOIDABLE), 0.0, qd, res
