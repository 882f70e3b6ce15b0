"""The Python reference planner: CasADi numeric evaluation + OSQP's Python interface.

It runs the same loop as the compiled runtime (runtime/src/) but shares none of its C code,
so agreement between the two checks the generated C, the OSQP embedded code and the loop.
"""

from __future__ import annotations

import time

import numpy as np
import osqp
import scipy.sparse as sp
from scipy.spatial.transform import Rotation

from ..generate.osqp_code import casadi_to_csc
from ..interface import STATUS, config_log_columns, is_solved
from ..symbolic.quantities import OSQP_INFTY
from .frames import rz
from .scenario import Scenario

STATUS_OK = STATUS["OK"]
# OSQP's status values -> the runtime's tipqp_status codes (osqp_glue.c priv_osqp_status_map).
OSQP_TO_TIPQP = {
    1: STATUS_OK,
    2: STATUS["QP_MAX_ITER"],
    3: STATUS["QP_PRIMAL_INFEASIBLE"],
    4: STATUS["QP_PRIMAL_INFEASIBLE"],
    5: STATUS["QP_DUAL_INFEASIBLE"],
    6: STATUS["QP_DUAL_INFEASIBLE"],
    7: STATUS["QP_MAX_ITER"],
}
TIPQP_QP_OTHER = STATUS["QP_OTHER"]
TIPQP_PRIMAL_INFEASIBLE = STATUS["QP_PRIMAL_INFEASIBLE"]
TIPQP_WARN_TASK_RELAXED = STATUS["TASK_RELAXED"]
TIPQP_WARN_MARGIN_LOW = STATUS["MARGIN_LOW"]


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


class ReferencePlanner:
    def __init__(self, functions: dict, cfg, osqp_settings: dict):
        self.f = functions
        self.cfg = cfg
        self.settings = {k: v for k, v in osqp_settings.items() if k != "verbose"}
        self.solver = None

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
        P, A = casadi_to_csc(P), casadi_to_csc(A)
        qlin, l, u = (np.array(x).ravel() for x in (qlin, l, u))
        if self.solver is None:
            # Structural zeros must survive setup so later value updates fit the same pattern.
            P0, A0 = P.copy(), A.copy()
            P0.data[P0.data == 0.0] = 1e-30
            A0.data[A0.data == 0.0] = 1e-30
            self.solver = osqp.OSQP()
            self.solver.setup(P0, qlin, A0, l, u, verbose=False, **self.settings)
            if self.solver.update is not None:
                self.solver.update(Px=P.data, Ax=A.data)
        else:
            self.solver.update(q=qlin, l=l, u=u, Px=P.data, Ax=A.data)
        return self.solver.solve(raise_error=False)

    def relaxed(self, P, qlin, A, l, u, task, weight):
        """The runtime's second chance (step.c relax_task): the task rows as a weighted penalty."""
        nt = self.cfg.ntask
        Pc, Ac = casadi_to_csc(P), casadi_to_csc(A)
        J = Ac.toarray()[:nt]
        Pd = Pc.toarray() + np.triu(2.0 * weight * J.T @ J)
        cols = np.repeat(np.arange(Pc.shape[1]), np.diff(Pc.indptr))
        P_new = sp.csc_matrix((Pd[Pc.indices, cols], Pc.indices, Pc.indptr), shape=Pc.shape)
        q_new = np.array(qlin).ravel() - 2.0 * weight * J.T @ task
        l_new, u_new = np.array(l).ravel().copy(), np.array(u).ravel().copy()
        l_new[:nt], u_new[:nt] = -1e30, 1e30
        self.solver.update(q=q_new, l=l_new, u=u_new, Px=P_new.data, Ax=Ac.data)
        self.solver.warm_start(x=np.zeros(Pc.shape[0]), y=np.zeros(Ac.shape[0]))
        return self.solver.solve(raise_error=False)

    def tightened(self, A, l, u):
        """step.c's tighten_rows: the tip-over rows and rate bounds moved inwards by twice OSQP's
        stopping tolerance, bounded over the rate box, so a solved step meets them exactly."""
        cfg = self.cfg
        Ac = casadi_to_csc(A)
        l, u = np.array(l, dtype=float).ravel().copy(), np.array(u, dtype=float).ravel().copy()
        l, u = np.maximum(l, -OSQP_INFTY), np.minimum(u, OSQP_INFTY)
        b0 = cfg.ntask + cfg.ns
        xmax = np.maximum(np.abs(l[b0:]), np.abs(u[b0:]))
        S = float(np.max(abs(Ac) @ xmax))
        margin = 2.0 * (self.settings["eps_abs"] + self.settings["eps_rel"] * S)
        tpc = slice(cfg.ntask, b0)
        u[tpc] = np.where(u[tpc] < OSQP_INFTY, u[tpc] - margin, u[tpc])
        lo, hi = l[b0:] + margin, u[b0:] - margin
        narrow = lo > hi
        mid = 0.5 * (l[b0:] + u[b0:])
        l[b0:], u[b0:] = np.where(narrow, mid, lo), np.where(narrow, mid, hi)
        return l, u

    def run(self, sc: Scenario):
        cfg = self.cfg
        dt = cfg.dt
        q, qd_prev, pose = sc.q0.copy(), np.zeros(cfg.nq), sc.base0.copy()
        csp = sc.csp.reshape(-1)
        rows = []
        result = STATUS_OK
        for k in range(sc.n_steps):
            t0 = time.perf_counter()
            task = self.task_twist(q, pose, sc.ee_ref_p[k + 1], sc.ee_ref_R[k + 1], sc.task_gain)
            data = self.f["qp"](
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
            if not np.any(np.array(data[3]) > np.array(data[4])):  # l > u: OSQP refuses it untouched
                data = (*data[:3], *self.tightened(data[2], data[3], data[4]))
            res = self.solve(*data)
            status = OSQP_TO_TIPQP.get(res.info.status_val, TIPQP_QP_OTHER)
            weight = getattr(sc, "task_relax_weight", 0.0)
            if status == TIPQP_PRIMAL_INFEASIBLE and weight > 0.0:
                res = self.relaxed(*data, task, weight)
                status = OSQP_TO_TIPQP.get(res.info.status_val, TIPQP_QP_OTHER)
                status = TIPQP_WARN_TASK_RELAXED if status == STATUS_OK else status
            qd = np.array(res.x, dtype=float)
            if not is_solved(status) or not np.all(np.isfinite(qd)):
                # The runtime's documented fallback: brake towards rest within the acceleration limits.
                qd = np.sign(qd_prev) * np.maximum(np.abs(qd_prev) - cfg.brake, 0.0)
            mon = self.f["monitor"](q, qd_prev, qd, sc.g_C, sc.load[k], csp)
            u, zmp, V_C = (np.array(x).ravel() for x in (mon[0], mon[2], mon[3]))
            margin = -float(np.max(u))
            threshold = getattr(sc, "margin_threshold", 0.0)
            if status == STATUS_OK and sc.tpc_on and threshold > 0.0 and margin < threshold:
                status = TIPQP_WARN_MARGIN_LOW  # step.c: the re-planning trigger, not a fault
            step_us = (time.perf_counter() - t0) * 1e6
            p_W, R_W = self.ee_world(q, pose)
            pos_err = np.linalg.norm(sc.ee_ref_p[k] - p_W, axis=1)
            rot_err = [
                np.linalg.norm(Rotation.from_matrix(sc.ee_ref_R[k][e] @ R_W[e].T).as_rotvec()) for e in range(len(p_W))
            ]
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
                        [res.info.prim_res, res.info.dual_res, margin],
                    ]
                )
            )
            if not is_solved(status):
                return status, np.array(rows), log_columns(cfg)
            if status != STATUS_OK and result == STATUS_OK:
                result = status  # the first warning, as run() returns it
            q = q + dt * qd
            pose = se2_step(pose, V_C, dt)
            qd_prev = qd
        return result, np.array(rows), log_columns(cfg)
