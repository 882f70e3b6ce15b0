"""The paper's quantities composed in CasADi from Pinocchio's rigid-body terms.

Everything is written in the trunk frame C with the trunk at the identity (left invariance,
paper sec. 2): the only outside information is the gravity vector expressed in C.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model.planner_config import PlannerConfig

OSQP_INFTY = 1e30  # OSQP treats bounds at or beyond this as infinite


@dataclass
class Symbols:
    q: ca.SX
    qd_prev: ca.SX
    qd: ca.SX
    g_C: ca.SX
    load: ca.SX
    csp: ca.SX
    task_vel: ca.SX
    lam: ca.SX
    tpc_on: ca.SX
    posture: ca.SX
    posture_weight: ca.SX
    limit_weight: ca.SX


def make_symbols(cfg: PlannerConfig) -> Symbols:
    nq = cfg.nq
    return Symbols(
        q=ca.SX.sym("q", nq),
        qd_prev=ca.SX.sym("qd_prev", nq),
        qd=ca.SX.sym("qd", nq),
        g_C=ca.SX.sym("g_C", 3),
        load=ca.SX.sym("load", len(cfg.loads)),
        csp=ca.SX.sym("csp", 3 * cfg.ns),
        task_vel=ca.SX.sym("task_vel", cfg.ntask),
        lam=ca.SX.sym("lambda", 1),
        tpc_on=ca.SX.sym("tpc_on", 1),
        posture=ca.SX.sym("posture", nq),
        posture_weight=ca.SX.sym("posture_weight", 1),
        limit_weight=ca.SX.sym("limit_weight", 1),
    )


class RigidBody:
    """Pinocchio's functions re-indexed to the planner's joint order and velocity map."""

    def __init__(self, functions: dict, info: dict, cfg: PlannerConfig):
        self.f = functions
        self.cfg = cfg
        by_name = {j["name"]: j for j in info["joints"]}
        self.nv = int(info["nv"])
        # Position in Pinocchio's joint-angle vector (nv - 6 entries) of each planner joint; a
        # planar base's (vx, vy, wz) rates have none (None): they move the trunk only, through P.
        self.pin_index = [None if n in cfg.virtual_joints else int(by_name[n]["idx_v"]) - 6 for n in cfg.joints]
        sel = np.zeros((self.nv - 6, cfg.nq))
        for j, k in enumerate(self.pin_index):
            if k is not None:
                sel[k, j] = 1.0
        nw = len(cfg.wheel_joints)
        # v_full = S qd: the trunk's body twist V_C = P qd_w on top of the joint rates.
        S = np.zeros((self.nv, cfg.nq))
        S[:6, :nw] = cfg.P
        S[6:, :] = sel
        self.S = ca.DM(S)
        self.sel = ca.DM(sel)
        self.frame_index = {name: i for i, name in enumerate(info["frames"])}

    def q_pin(self, q):
        return ca.mtimes(self.sel, q)

    def base_rows_M(self, q):
        """First six rows of the mass matrix mapped to planner rates: F^S's acceleration part."""
        M = self.f["crba"](self.q_pin(q))
        return ca.mtimes(M[:6, :], self.S)

    def base_bias(self, q, qd, g_C):
        """Free-flyer RNEA rows at zero acceleration: -(gravity) + velocity terms, in C."""
        tau = self.f["rnea"](self.q_pin(q), ca.mtimes(self.S, qd), ca.SX.zeros(self.nv), g_C)
        return tau[:6]

    def frame_pose(self, q, name):
        p, R = self.f["frames"](self.q_pin(q))
        i = self.frame_index[name]
        return p[:, i], R[:, 3 * i : 3 * i + 3]

    def frame_jacobian(self, q, name):
        """LOCAL_WORLD_ALIGNED Jacobian over planner rates (base motion included through P)."""
        J = self.f["jacobians"](self.q_pin(q))
        i = self.frame_index[name]
        return ca.mtimes(J[6 * i : 6 * i + 6, :], self.S)


def load_wrench(rb: RigidBody, q, g_C, load):
    """F^M in C: each load point pulled along gravity with the given magnitude (N)."""
    ghat = g_C / ca.norm_2(g_C)
    F = ca.SX.zeros(6)
    for k, lp in enumerate(rb.cfg.loads):
        p, _ = rb.frame_pose(q, lp.frame)
        f = load[k] * ghat
        F += ca.vertcat(f, ca.cross(p, f))
    return F


def tipover_twists(csp_flat, ns: int):
    """Xi (6 x ns): edge i joins vertex i to i+1 (counter-clockwise); its twist turns about the
    edge with e_i from vertex i+1 to i, so xi_i^T F^S <= 0 exactly when the ZMP is inside (eq. 23)."""
    V = ca.reshape(csp_flat, 3, ns)
    cols = []
    for i in range(ns):
        p, p_next = V[:, i], V[:, (i + 1) % ns]
        e = (p - p_next) / ca.norm_2(p - p_next)
        cols.append(ca.vertcat(-ca.cross(e, p), e))
    return ca.horzcat(*cols)


def zmp_on_plane(F_S, p0, n):
    """Eq. 21 solved in closed form: the point of the plane (p0, n) where F^S's moment is normal."""
    f, tau = F_S[:3], F_S[3:]
    tau0 = tau - ca.cross(p0, f)
    return p0 + ca.cross(n, tau0) / ca.dot(n, f)


def tpc_matrices(rb: RigidBody, s: Symbols):
    """A_T, B_T of eq. 46 (u = A_T qd - B_T = dt * Xi^T F^S with the finite-difference acceleration)."""
    cfg = rb.cfg
    Xi = tipover_twists(s.csp, cfg.ns)
    M6S = rb.base_rows_M(s.q)
    n6 = rb.base_bias(s.q, s.qd_prev, s.g_C) - load_wrench(rb, s.q, s.g_C, s.load)
    A_T = ca.mtimes(Xi.T, M6S)
    B_T = ca.mtimes(A_T, s.qd_prev) - cfg.dt * ca.mtimes(Xi.T, n6)
    return A_T, B_T, M6S, n6


def support_wrench(rb: RigidBody, s: Symbols, M6S, n6):
    """F^S = F^I - F^G - F^M (eq. 16) at q(t - dt) with qdd = (qd - qd_prev)/dt."""
    return ca.mtimes(M6S, (s.qd - s.qd_prev) / rb.cfg.dt) + n6


def task_jacobian(rb: RigidBody, q):
    """Eq. 29's J over [qd_w, qd_l, qd_r]: each end-effector's [v; w] (or v) in C."""
    rows = [rb.frame_jacobian(q, ee.frame)[: ee.dim, :] for ee in rb.cfg.end_effectors if ee.dim > 0]
    return ca.vertcat(*rows) if rows else ca.SX(0, rb.cfg.nq)


def braking_rate(distance, decel, dt):
    """Largest rate from which a joint still stops within `distance` braking at `decel`.

    With the rate falling by decel*dt per step, the distance travelled until rest is
    D(v) = v^2/(2 decel) + v dt/2, and D(v - decel dt) = D(v) - v dt: a rate that satisfies
    this bound can always brake at the next step and satisfy it again.
    """
    half = 0.5 * decel * dt
    return -half + ca.sqrt(half * half + 2.0 * decel * ca.fmax(distance, 0.0))


def joint_rate_bounds(cfg: PlannerConfig, q, qd_prev):
    """Eqs. 31-35: the tightest of range, velocity and acceleration limits, as rate bounds.

    Eq. 31 alone, (q_hi - q)/dt, lets a joint run into its range limit faster than the
    acceleration limit can stop it; the step at the limit then has no admissible rate (seen
    in experiment 4). The braking term keeps every joint able to stop inside its range.
    Where range and acceleration bounds still cross (a sliver of states next to the limit,
    where eq. 31's one-step term is tighter than the braking term), the acceleration bound
    yields to the range bound: staying in range wins over the margin gamma.
    """
    dt = cfg.dt
    lo_terms, hi_terms = [], []
    for j in range(cfg.nq):
        decel = cfg.gamma * cfg.qdd_max[j]
        # Velocity and acceleration limits (32), (33) ...
        a_lo = ca.fmax(-cfg.beta * cfg.qd_max[j], qd_prev[j] - dt * decel)
        a_hi = ca.fmin(cfg.beta * cfg.qd_max[j], qd_prev[j] + dt * decel)
        # ... and the range limit (31) with its braking distance.
        r_lo, r_hi = [], []
        if np.isfinite(cfg.q_lo[j]):
            r_lo = [(cfg.q_lo[j] - q[j]) / dt, -braking_rate(q[j] - cfg.q_lo[j], decel, dt)]
        if np.isfinite(cfg.q_hi[j]):
            r_hi = [(cfg.q_hi[j] - q[j]) / dt, braking_rate(cfg.q_hi[j] - q[j], decel, dt)]
        lo_j, hi_j = a_lo, a_hi
        if r_hi:
            R_hi = _fold(ca.fmin, r_hi)
            lo_j, hi_j = ca.fmin(lo_j, R_hi), ca.fmin(hi_j, R_hi)
        if r_lo:
            R_lo = _fold(ca.fmax, r_lo)
            lo_j, hi_j = ca.fmax(lo_j, R_lo), ca.fmax(hi_j, R_lo)
        lo_terms.append(lo_j)
        hi_terms.append(hi_j)
    return ca.vertcat(*lo_terms), ca.vertcat(*hi_terms)


def _fold(op, xs):
    out = xs[0]
    for x in xs[1:]:
        out = op(out, x)
    return out


def posture_scales(cfg: PlannerConfig) -> np.ndarray:
    """1/h_j^2 with h_j half the scaled range of joint j; 0 for a joint without a finite range
    (wheels, a planar base's rates, one-sided limits): the posture term leaves those free."""
    half = 0.5 * (np.asarray(cfg.q_hi) - np.asarray(cfg.q_lo))  # inf unless both limits are finite
    c = np.zeros(cfg.nq)
    np.divide(1.0, half**2, out=c, where=np.isfinite(half) & (half > 0.0))
    return c


# Largest |dH/dq_j| the limit weighting uses: at a limit the gradient is infinite, and an
# unbounded weight would wreck the QP's conditioning (a joint on its limit is held by the
# rate bounds anyway).
LIMIT_GRADIENT_CAP = 1e3

# rad/s: the rate towards a limit at which the limit weighting is fully on. Below it the factor
# ramps in smoothly from 0 at rest, so a joint resting on its limit, whose qd_prev is round-off
# (+/-3e-13 of either sign), gets a factor of ~1e-7 of its gradient instead of all or nothing:
# the old switch on the sign of qd_prev * grad made the compiled and the reference planner,
# whose round-off differs, solve different QPs (issue 14). 1e-3 rad/s is claims.STILL, "not moving".
LIMIT_RATE_RAMP = 1e-3


def _smoothstep(x):
    """0 for x <= 0, 1 for x >= 1, 3x^2 - 2x^3 between: continuous with its derivative."""
    c = ca.fmin(ca.fmax(x, 0.0), 1.0)
    return c * c * (3.0 - 2.0 * c)


def limit_weights(cfg: PlannerConfig, q, qd_prev):
    """Chan and Dubey's weighted least-norm factors |dH/dq_j| for joints moving towards a limit.

    H(q) = sum_j (hi - lo)^2 / (4 (hi - q)(q - lo)) is 1 at mid-range and infinite at either
    limit; a joint whose previous rate points up the gradient gets the extra cost factor
    min(|dH/dq_j|, LIMIT_GRADIENT_CAP) times a smooth ramp in that rate (0 at rest, 1 from
    LIMIT_RATE_RAMP on), one moving away (or at rest) none, so the weighting slows motion into a
    limit without holding a joint that leaves it, and no round-off in qd_prev switches it.
    The factor is continuous in q and qd_prev (at grad = 0 both the capped gradient and the
    sign change meet at 0). Joints without two finite limits (wheels, a planar base's rates) get 0.
    """
    out = []
    for j in range(cfg.nq):
        lo, hi = cfg.q_lo[j], cfg.q_hi[j]
        if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
            out.append(ca.SX(0))
            continue
        a, b = ca.fmax(hi - q[j], 1e-12), ca.fmax(q[j] - lo, 1e-12)
        grad = (hi - lo) ** 2 * (2 * q[j] - hi - lo) / (4 * a * a * b * b)
        towards = ca.sign(grad) * qd_prev[j]  # > 0: moving up the gradient, towards the nearer limit
        out.append(ca.fmin(ca.fabs(grad), LIMIT_GRADIENT_CAP) * _smoothstep(towards / LIMIT_RATE_RAMP))
    return ca.vertcat(*out)


def qp_data(rb: RigidBody, s: Symbols):
    """Eqs. 39-41 in the paper's own form, with the tip-over indicators as variables.

    x = [qd; s] with s = A_T qd - B_T (the u of eq. 40):
        min qd'(W + mu dt^2 C + k W_lim) qd + 2 dt mu (q - posture)'C qd + lambda s's
        s.t. J qd = task_vel, A_T qd - s = B_T, rate bounds on qd, s <= 0 (when tpc_on).
    Every cost term is diagonal, so P is diagonal: a solver's work no longer grows with the
    dense A_T'A_T that eliminating s gives (issue 16). The TPC is a simple bound on s, and the
    coupling rows are equalities; the safety margin covers both tolerances (docs/model.md M15).

    Rows: [task (ntask); coupling (ns); rate bounds, identity on qd (nq); s bounds, identity on
    s (ns)]: from ntask + ns on, A is the identity of all variables (DAQP takes those as simple
    bounds). P's pattern also holds the upper triangle of J'J's structure on the qd block, as
    structural zeros: room for the relaxed task's penalty 2w J'J (step.c relax_task) without a
    second pattern for OSQP; DAQP finds P diagonal by its values.

    Neither the posture term (mu = posture_weight, c_j = posture_scales, docs/model.md M13)
    nor the limit weighting (k = limit_weight, w_j = limit_weights, M14) is in the paper; with
    mu = k = 0 the QP is exactly eqs. 39-41. lambda |u|^2 has no minimum inside the joint
    ranges for most states, so over minutes it walks the arms onto their limits, where the task
    equality loses its solutions; both terms keep the null-space motion off the limits.
    """
    cfg = rb.cfg
    nq, ns, nt = cfg.nq, cfg.ns, cfg.ntask
    A_T, B_T, _, _ = tpc_matrices(rb, s)
    J = task_jacobian(rb, s.q)
    dt = cfg.dt
    c = ca.DM(posture_scales(cfg))
    W = ca.DM(cfg.W)
    h_qd = 2 * (W + (s.posture_weight * dt * dt) * c + s.limit_weight * W * limit_weights(cfg, s.q, s.qd_prev))
    h_s = 2 * s.lam * ca.DM.ones(ns)
    J_pattern = ca.DM(ca.sparsify(J).sparsity(), 1)
    room = ca.diagcat(ca.triu(ca.mtimes(J_pattern.T, J_pattern)), ca.DM(ns, ns)).sparsity()
    P = ca.diag(ca.vertcat(h_qd, h_s)) + ca.SX.zeros(room)
    qlin = ca.vertcat((2 * dt) * s.posture_weight * c * (s.q - s.posture), ca.DM.zeros(ns))
    lo_b, hi_b = joint_rate_bounds(cfg, s.q, s.qd_prev)
    # Entries that are symbolically zero (a left-arm joint in the right task) are dropped from
    # the pattern; every other entry stays, whatever its value at a given state.
    A = ca.sparsify(
        ca.blockcat(
            [
                [J, ca.SX(nt, ns)],
                [A_T, -ca.SX.eye(ns)],
                [ca.SX.eye(nq), ca.SX(nq, ns)],
                [ca.SX(ns, nq), ca.SX.eye(ns)],
            ]
        )
    )
    s_hi = ca.if_else(s.tpc_on > 0.5, ca.DM.zeros(ns), OSQP_INFTY * ca.DM.ones(ns))
    l = ca.vertcat(s.task_vel, B_T, lo_b, -OSQP_INFTY * ca.DM.ones(ns))
    u = ca.vertcat(s.task_vel, B_T, hi_b, s_hi)
    return P, qlin, A, l, u
