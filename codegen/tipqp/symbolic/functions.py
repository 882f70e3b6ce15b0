"""The CasADi functions tipqp generates C for (signatures in docs/architecture.md)."""

from __future__ import annotations

import casadi as ca

from ..model.planner_config import PlannerConfig
from . import quantities as Q

OPTS = {"cse": True}


def build_functions(rigid_body_functions: dict, info: dict, cfg: PlannerConfig) -> dict[str, ca.Function]:
    rb = Q.RigidBody(rigid_body_functions, info, cfg)
    s = Q.make_symbols(cfg)
    pre = f"tipqp_{cfg.robot}_"

    P, qlin, A, l, u = Q.qp_data(rb, s)
    qp = ca.Function(
        pre + "qp",
        [
            s.q,
            s.qd_prev,
            s.g_C,
            s.load,
            s.task_vel,
            s.lam,
            s.tpc_on,
            s.csp,
            s.posture,
            s.posture_weight,
            s.limit_weight,
        ],
        [P, qlin, A, l, u],
        [
            "q",
            "qd_prev",
            "g_C",
            "load",
            "task_vel",
            "lambda",
            "tpc_on",
            "csp",
            "posture",
            "posture_weight",
            "limit_weight",
        ],
        ["P", "qlin", "A", "l", "u"],
        OPTS,
    )

    A_T, B_T, M6S, n6 = Q.tpc_matrices(rb, s)
    F_S = Q.support_wrench(rb, s, M6S, n6)
    p0 = s.csp[0:3]
    zmp = Q.zmp_on_plane(F_S, p0, ca.DM(cfg.normal))
    nw = len(cfg.wheel_joints)
    # dense even for a fixed base (P is 6 x 0): the runtime reads V_C[6]
    V_C = ca.densify(ca.mtimes(ca.DM(cfg.P), s.qd[:nw]))
    monitor = ca.Function(
        pre + "monitor",
        [s.q, s.qd_prev, s.qd, s.g_C, s.load, s.csp],
        [ca.mtimes(A_T, s.qd) - B_T, F_S, zmp, V_C],
        ["q", "qd_prev", "qd", "g_C", "load", "csp"],
        ["u", "F_S", "zmp", "V_C"],
        OPTS,
    )

    ps, Rs = [], []
    for ee in cfg.end_effectors:
        p, R = rb.frame_pose(s.q, ee.frame)
        ps.append(p)
        Rs.append(ca.reshape(R, 9, 1))
    fk = ca.Function(pre + "fk", [s.q], [ca.vertcat(*ps), ca.vertcat(*Rs)], ["q"], ["ee_p", "ee_R"], OPTS)
    return {"qp": qp, "monitor": monitor, "fk": fk}
