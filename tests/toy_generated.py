"""A toy `generated/<robot>/` folder that follows docs/architecture.md, for runtime tests.

The toy robot: 2 "wheel" joints driving a planar base twist, a 2-joint arm (shoulder yaw, elbow
pitch) with a tool ("t", position-only task) and a tilted camera on the upper arm ("c", full 6-D
task, so the rotation-log path runs), 3 tip-over rows built from a toy support wrench. Every function has the architecture's signature; the C is written by CasADi's
CodeGenerator and the struct table / robot.h by hand, as the real generator does.
"""

from __future__ import annotations

import re
from pathlib import Path

import casadi as ca
import numpy as np

from tipqp.generate import osqp_form
from tipqp.generate.osqp_code import casadi_to_csc, write_osqp

ROBOT = "toy"
NQ, NWHEEL, NS, NEE, NLOAD = 4, 2, 3, 2, 2
EE_TASK_DIM = (3, 6)
NTASK = sum(EE_TASK_DIM)
DT = 0.01
JOINTS = ["w1", "w2", "s", "e"]
EES = ["t", "c"]

# base twist V_C = PW qd_wheels (linear first): vx, vy and a yaw rate
PW = np.zeros((6, 2))
PW[0, 0], PW[1, 1], PW[5, 0], PW[5, 1] = 0.2, 0.15, 0.3, -0.3
L1, L2, H, X0 = 0.4, 0.3, 0.5, 0.1
MASS = 20.0
# nominal support polygon (CCW seen from +z), one tip-over row per edge
CSP = np.array([[0.3, 0.0, 0.0], [-0.25, 0.25, 0.0], [-0.25, -0.25, 0.0]])
QD_MAX = np.array([5.0, 5.0, 2.0, 2.0])
Q_MIN, Q_MAX = np.array([-2.0, -1.2]), np.array([2.0, 1.2])
W_DIAG = np.array([1.0, 1.0, 0.5, 0.5])
W_TASK, TASK_BAND = 100.0, 5.0

CODEGEN_OPTS = {"with_header": True, "casadi_real": "double", "casadi_int": "long long int"}
FN_OPTS = {"cse": True}


def _rz(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def _ry(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def _rx(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def _ee(q):
    """Tool: end of the arm, position task."""
    r = L1 + L2 * ca.cos(q[3])
    p = ca.vertcat(X0 + r * ca.cos(q[2]), r * ca.sin(q[2]), H + L2 * ca.sin(q[3]))
    return p, _rz(q[2]) @ _ry(-q[3])


def _cam(q):
    """Camera: on the upper arm, tilted, turning with both arm joints (full 6-D task)."""
    p = ca.vertcat(X0 + 0.5 * L1 * ca.cos(q[2]), 0.5 * L1 * ca.sin(q[2]), H + 0.1)
    return p, _rz(q[2]) @ _rx(0.4) @ _ry(0.5 * q[3])


def _vee(S):
    return ca.vertcat(S[2, 1], S[0, 2], S[1, 0])


def _base_twist(qd):
    return ca.DM(PW) @ qd[:NWHEEL]


def _support_wrench(q, qd_prev, qdd, g_C, load):
    """Toy F^S in C: the trunk + a point load at the EE, with a centripetal term from qd_prev."""
    p, _ = _ee(q)
    com = (MASS * ca.vertcat(0, 0, 0.3) + load[0] * p) / (MASS + load[0])
    wz = (ca.DM(PW) @ qd_prev[:NWHEEL])[5]
    jc = ca.jacobian(com, q)
    acc = jc @ qdd + ca.vertcat(_base_twist(qdd)[0:2], 0) - wz**2 * ca.vertcat(com[0], com[1], 0)
    f = (MASS + load[0]) * (acc - g_C)
    tau = ca.cross(com, f) + ca.vertcat(0, load[1], 0) * f[2]
    return ca.vertcat(f, tau)


def _xi(csp):
    """Columns xi_j with xi_j^T F^S <= 0 <=> ZMP left of edge j (v_j -> v_{j+1}) of the CSP."""
    cols = []
    for j in range(NS):
        v, w = csp[3 * j : 3 * j + 3], csp[3 * ((j + 1) % NS) : 3 * ((j + 1) % NS) + 3]
        ex, ey = w[0] - v[0], w[1] - v[1]
        cols.append(ca.vertcat(0, 0, ex * v[1] - ey * v[0], -ex, -ey, 0))
    return ca.horzcat(*cols)


def toy_functions() -> dict[str, ca.Function]:
    q, qd_prev, qd = ca.SX.sym("q", NQ), ca.SX.sym("qd_prev", NQ), ca.SX.sym("qd", NQ)
    g_C, load = ca.SX.sym("g_C", 3), ca.SX.sym("load", NLOAD)
    task_vel, lam, tpc_on = ca.SX.sym("task_vel", NTASK), ca.SX.sym("lambda"), ca.SX.sym("tpc_on")
    csp = ca.SX.sym("csp", 3 * NS)
    posture, posture_weight = ca.SX.sym("posture", NQ), ca.SX.sym("posture_weight")
    limit_weight = ca.SX.sym("limit_weight")
    p, R = _ee(q)
    pc, Rc = _cam(q)

    # task twists in C: base twist carried to the frame + the arm's own motion
    V = _base_twist(qd)
    v_tool = V[0:3] + ca.cross(V[3:6], p) + ca.jacobian(p, q) @ qd
    v_cam = V[0:3] + ca.cross(V[3:6], pc) + ca.jacobian(pc, q) @ qd
    Rdot = ca.reshape(ca.jacobian(ca.reshape(Rc, 9, 1), q) @ qd, 3, 3)
    w_cam = V[3:6] + _vee(Rdot @ Rc.T)
    J = ca.jacobian(ca.vertcat(v_tool, v_cam, w_cam), qd)

    F_S = _support_wrench(q, qd_prev, (qd - qd_prev) / DT, g_C, load)
    u_expr = DT * (_xi(csp).T @ F_S)
    A_T = ca.jacobian(u_expr, qd)
    B_T = -ca.substitute(u_expr, qd, ca.DM.zeros(NQ))

    # cost: tracking w_t |J qd - v|^2 + lambda |qd - qd_prev|_W^2 + a q-dependent coupling g g^T
    gv = 0.5 * ca.vertcat(0, 0, ca.sin(q[3]), ca.cos(q[2]))
    W = ca.diag(ca.DM(W_DIAG))
    # + the runtime's posture term on the arm joints: weight |q + DT qd - posture|^2
    Cp = ca.diag(ca.DM([0.0, 0.0] + [1.0] * (NQ - 2)))
    # and a stand-in for the limit weighting: limit_weight scales W on the arm joints
    # The QP in the runtime's form (docs/architecture.md): x = [qd; s], s = A_T qd - B_T, with
    # lambda |s|^2 on s; P's qd block holds J'J (the room the relaxed task needs).
    P_qd = (
        W_TASK * J.T @ J
        + lam * W
        + gv @ gv.T
        + 0.01 * ca.DM.eye(NQ)
        + 2 * DT * DT * posture_weight * Cp
        + limit_weight * Cp @ W
    )
    P = ca.triu(ca.diagcat(P_qd, 2 * lam * ca.SX.eye(NS)))
    qlin = ca.vertcat(
        -W_TASK * J.T @ task_vel - lam * W @ qd_prev + 2 * DT * posture_weight * Cp @ (q - posture),
        ca.DM.zeros(NS),
    )

    lo_q = ca.vertcat(-QD_MAX[:2], ca.fmax(-QD_MAX[2:], (Q_MIN - q[2:]) / DT))
    hi_q = ca.vertcat(QD_MAX[:2], ca.fmin(QD_MAX[2:], (Q_MAX - q[2:]) / DT))
    s_hi = ca.if_else(tpc_on > 0.5, ca.DM.zeros(NS), ca.inf * ca.DM.ones(NS))
    A = ca.blockcat(
        [
            [J, ca.SX(NTASK, NS)],
            [A_T, -ca.SX.eye(NS)],
            [ca.SX.eye(NQ), ca.SX(NQ, NS)],
            [ca.SX(NS, NQ), ca.SX.eye(NS)],
        ]
    )
    # task rows: |J qd - v| <= TASK_BAND (a hard band keeps the toy feasible while TPC rows bind)
    lo = ca.vertcat(task_vel - TASK_BAND, B_T, lo_q, -ca.inf * ca.DM.ones(NS))
    hi = ca.vertcat(task_vel + TASK_BAND, B_T, hi_q, s_hi)

    f = F_S
    zmp = ca.vertcat(-f[4] / f[2], f[3] / f[2], 0)
    u_mon = A_T @ qd - B_T
    return {
        "qp": ca.Function(
            f"tipqp_{ROBOT}_qp",
            [q, qd_prev, g_C, load, task_vel, lam, tpc_on, csp, posture, posture_weight, limit_weight],
            [P, qlin, A, lo, hi],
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
            FN_OPTS,
        ),
        "monitor": ca.Function(
            f"tipqp_{ROBOT}_monitor",
            [q, qd_prev, qd, g_C, load, csp],
            [u_mon, F_S, zmp, _base_twist(qd)],
            ["q", "qd_prev", "qd", "g_C", "load", "csp"],
            ["u", "F_S", "zmp", "V_C"],
            FN_OPTS,
        ),
        "fk": ca.Function(
            f"tipqp_{ROBOT}_fk",
            [q],
            [ca.vertcat(p, pc), ca.vertcat(ca.reshape(R, 9, 1), ca.reshape(Rc, 9, 1))],
            ["q"],
            ["ee_p", "ee_R"],
            FN_OPTS,
        ),
    }


_EVAL_SIG = re.compile(
    r"^(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
    r"casadi_int\* iw, casadi_real\* w, int mem\) \{)$",
    re.M,
)
_RELEASE_SIG = re.compile(r"^(CASADI_SYMBOL_EXPORT void \w+_release\(int mem\) \{)$", re.M)


def _write_casadi(fns, outdir: Path):
    base = f"tipqp_{ROBOT}_casadi"  # the file name sets CasADi's internal symbol prefix
    cg = ca.CodeGenerator(base + ".c", CODEGEN_OPTS)
    for k in sorted(fns):
        cg.add(fns[k])
    cg.generate(str(outdir) + "/")
    c = outdir / (base + ".c")
    # CasADi ignores some standard arguments; -Wextra -Werror wants them used
    text = _EVAL_SIG.sub(r"\1\n  (void)arg; (void)res; (void)iw; (void)w; (void)mem;", c.read_text())
    c.write_text(_RELEASE_SIG.sub(r"\1\n  (void)mem;", text))
    return base


def _write_tables(fns, base, outdir: Path):
    h = [
        f"#ifndef TIPQP_{ROBOT.upper()}_FUNCTIONS_H",
        f"#define TIPQP_{ROBOT.upper()}_FUNCTIONS_H",
        f'#include "{base}.h"',
        "typedef struct tipqp_casadi_fn {",
        "  const char *name;",
        "  int (*eval)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);",
        "  int (*work)(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);",
        "  const casadi_int *(*sparsity_in)(casadi_int i);",
        "  const casadi_int *(*sparsity_out)(casadi_int i);",
        "  casadi_int n_in, n_out;",
        "} tipqp_casadi_fn;",
    ]
    c = ['#include "functions.h"']
    for k in sorted(fns):
        n = fns[k].name()
        h.append(f"extern const tipqp_casadi_fn tipqp_{ROBOT}_fn_{k};")
        c.append(
            f'const tipqp_casadi_fn tipqp_{ROBOT}_fn_{k} = {{ .name = "{n}", .eval = {n}, '
            f".work = {n}_work, .sparsity_in = {n}_sparsity_in, .sparsity_out = {n}_sparsity_out, "
            f".n_in = {fns[k].n_in()}, .n_out = {fns[k].n_out()} }};"
        )
    h.append("#endif")
    (outdir / "functions.h").write_text("\n".join(h) + "\n")
    (outdir / "functions.c").write_text("\n".join(c) + "\n")
    qp = fns["qp"]
    r = [
        f"#ifndef TIPQP_{ROBOT.upper()}_ROBOT_H",
        f"#define TIPQP_{ROBOT.upper()}_ROBOT_H",
        f'#define TIPQP_ROBOT_NAME "{ROBOT}"',
        '#define TIPQP_MANIFEST_HASH "toy"',
        f"#define TIPQP_API(name) tipqp_{ROBOT}_##name",
        f"#define TIPQP_NQ {NQ}",
        f"#define TIPQP_NWHEEL {NWHEEL}",
        f"#define TIPQP_NS {NS}",
        f"#define TIPQP_NEE {NEE}",
        f"#define TIPQP_NTASK {NTASK}",
        f"#define TIPQP_NLOAD {NLOAD}",
        f"#define TIPQP_QP_N {qp.size1_out(0)}",
        f"#define TIPQP_QP_M {qp.size1_out(2)}",
        f"#define TIPQP_P_NNZ {qp.nnz_out(0)}",
        f"#define TIPQP_A_NNZ {qp.nnz_out(2)}",
        f"#define TIPQP_DT {DT!r}",
        "#define TIPQP_EE_TASK_DIM {" + ", ".join(map(str, EE_TASK_DIM)) + "}",
        f"#define TIPQP_FN_QP tipqp_{ROBOT}_fn_qp",
        f"#define TIPQP_FN_MONITOR tipqp_{ROBOT}_fn_monitor",
        f"#define TIPQP_FN_FK tipqp_{ROBOT}_fn_fk",
        "#define TIPQP_QP_BACKEND_DEFAULT TIPQP_BACKEND_OSQP",
        "#endif",
    ]
    (outdir / "robot.h").write_text("\n".join(r) + "\n")


def nominal_qp(fns):
    """QP data at the nominal point (q = 0 gives exact zeros at structural entries)."""
    out = fns["qp"](
        np.zeros(NQ),
        np.zeros(NQ),
        [0, 0, -9.81],
        np.zeros(NLOAD),
        np.zeros(NTASK),
        1.0,
        1.0,
        CSP.reshape(-1),
        np.zeros(NQ),
        0.0,
        0.0,
    )
    P, qlin, A, lo, hi = out
    return (casadi_to_csc(P), np.array(qlin).ravel(), casadi_to_csc(A), np.array(lo).ravel(), np.array(hi).ravel())


def osqp_qp(fns):
    """The nominal QP as OSQP's workspace holds it: s eliminated (generate/osqp_form.py), as
    the real generator writes it and the runtime's osqp_glue.c converts every update."""
    P, qlin, A, lo, hi = nominal_qp(fns)
    return osqp_form.eliminate(P, qlin, A, lo, hi, osqp_form.Sizes(NQ, NS, NTASK))


def write_toy_generated(outdir: Path, osqp_settings: dict | None = None) -> dict:
    """Write the whole toy generated folder; returns write_osqp's report."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    fns = toy_functions()
    base = _write_casadi(fns, outdir)
    _write_tables(fns, base, outdir)
    P, qlin, A, lo, hi = osqp_qp(fns)
    return write_osqp(outdir / "osqp", P, qlin, A, lo, hi, osqp_settings, prefix=f"tipqp_{ROBOT}_")
