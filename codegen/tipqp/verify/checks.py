"""The cross-checks behind `tipqp verify` and the test suite. Each returns a CheckResult."""

from __future__ import annotations

import ctypes
from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from ..interface import port_names
from ..symbolic.quantities import RigidBody
from .body_sum import support_wrench_body_sum
from .c_functions import CFunction, casadi_nonzeros
from .numeric_model import NumericModel
from .samples import random_states, states_with_corners


@dataclass
class CheckResult:
    name: str
    samples: int
    max_error: float
    tolerance: float
    detail: str = ""
    # A check that cannot apply to this robot (the reason is in detail): reported, never failed.
    skipped: bool = False

    @property
    def holds(self) -> bool:
        if self.skipped:
            return True
        return bool(np.isfinite(self.max_error) and self.max_error <= self.tolerance)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["max_error"] = float(d["max_error"]) if np.isfinite(d["max_error"]) else str(d["max_error"])
        d["holds"] = self.holds
        return d


def rel_err(a, b) -> float:
    """Largest difference relative to the largest magnitude of the reference (or 1, for small ones)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.size == 0:
        return 0.0
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def function_inputs(name, state):
    """The inputs of generated function `name` in its argument order (tipqp.interface FUNCTION_PORTS)."""
    q, qd_prev, qd, g, load, task, lam, csp = state
    # a posture inside the ranges; posture and limit weights 0 on the lambda = 0 corners
    values = dict(
        q=q,
        qd_prev=qd_prev,
        qd=qd,
        g_C=g,
        load=load,
        task_vel=task,
        tpc_on=1.0,
        csp=csp,
        posture=np.roll(q, 1),
        posture_weight=100.0 * lam,
        limit_weight=10.0 * lam,
        **{"lambda": lam},
    )
    return [values[n] for n in port_names(name)]


def generated_vs_casadi(sym, lib_path, n=1000, seed=1, tol=1e-12) -> list[CheckResult]:
    """Each generated C function against its CasADi function, value by value and pattern by
    pattern, on the corners of the input space plus n random states."""
    lib = ctypes.CDLL(str(lib_path))
    out = []
    for key, f in sorted(sym.functions.items()):
        cf = CFunction(lib, f)
        worst, count = 0.0, 0
        for state in states_with_corners(sym.cfg, n, seed):
            ins = function_inputs(key, state)
            for a, b in zip(cf(*ins), casadi_nonzeros(f, *ins)):
                worst = max(worst, rel_err(a, b))
            count += 1
        if key == "qp":  # the TPC switched off changes values, never the pattern
            for state in random_states(sym.cfg, 20, seed + 100):
                ins = function_inputs(key, state)
                ins[port_names("qp").index("tpc_on")] = 0.0
                for a, b in zip(cf(*ins), casadi_nonzeros(f, *ins)):
                    worst = max(worst, rel_err(a, b))
                count += 1
        detail = "sparsity identical" if cf.patterns_equal else "SPARSITY DIFFERS"
        if not cf.patterns_equal:
            worst = np.inf
        elif worst > tol:
            detail += f"; VALUES DIFFER: the generated C of {f.name()} does not compute its CasADi function"
        out.append(CheckResult(f"generated C {f.name()} vs CasADi (relative)", count, worst, tol, detail))
    return out


def support_wrench_checks(sym, n=200, seed=2, tol=1e-9) -> list[CheckResult]:
    """CasADi's F^S against Pinocchio's numeric RNEA and against the paper's per-body sum."""
    num = NumericModel(sym.cfg, sym.info)
    mon = sym.functions["monitor"]
    e_rnea = e_sum = 0.0
    for q, qd_prev, qd, g, load, _, _, csp in random_states(sym.cfg, n, seed):
        F_sym = np.array(mon(q, qd_prev, qd, g, load, csp)[1]).ravel()
        F_pin = num.support_wrench(q, qd_prev, qd, g, load)
        num.kinematics(q, qd_prev, qd)
        F_sum = support_wrench_body_sum(num.model, num.data, g, num.load_points(q, g, load))
        e_rnea = max(e_rnea, rel_err(F_sym, F_pin))
        e_sum = max(e_sum, rel_err(F_sym, F_sum))
    return [
        CheckResult("support wrench: CasADi vs Pinocchio numeric floating-base RNEA", n, e_rnea, tol),
        CheckResult("support wrench: CasADi vs paper's per-body sum (eq. 7, 17-19, 42-46) in numpy", n, e_sum, tol),
    ]


def all_frame_names(num: NumericModel) -> list[str]:
    """Every body frame of the URDF as Pinocchio parsed it (links, incl. massless fixed ones)."""
    import pinocchio as pin

    return [f.name for f in num.model.frames if f.type == pin.FrameType.BODY]


def kinematics_checks(sym, n=200, seed=3, tol=1e-10, rb_all=None) -> list[CheckResult]:
    """Frame placements and Jacobians (every body frame when rb_all = (functions, info) of an
    export with all frames is given, else the planner's frames), mass matrix, bias and gravity
    terms, centre of mass: CasADi (Pinocchio on SX) against Pinocchio numeric."""
    import pinocchio as pin

    cfg = sym.cfg
    num = NumericModel(cfg, sym.info)
    if rb_all is None:
        fns, info, frames = sym.rigid_body, sym.info, list(cfg.frames)
    else:
        fns, info = rb_all
        frames = list(info["frames"])
    rbw = RigidBody(fns, info, cfg)
    qs = ca.SX.sym("q", cfg.nq)
    jac = ca.Function("J", [qs], [ca.vertcat(*[rbw.frame_jacobian(qs, f) for f in frames])])
    M6 = ca.Function("M6", [qs], [rbw.base_rows_M(qs)])
    fids = {f: num.model.getFrameId(f) for f in frames}
    e = dict(fk=0.0, jac=0.0, jloc=0.0, M6=0.0, M=0.0, bias=0.0, grav=0.0, com=0.0)
    zero_v = np.zeros(num.model.nv)
    for q, qd_prev, _, g, *_ in random_states(cfg, n, seed):
        qpin_sym = rbw.q_pin(ca.DM(q))
        qp = num.q_pin(q)
        p, R = (np.array(x) for x in fns["frames"](qpin_sym))
        pin.framesForwardKinematics(num.model, num.data, qp)
        pin.computeJointJacobians(num.model, num.data, qp)
        J_sym = np.array(jac(q))
        for i, f in enumerate(frames):
            M = num.data.oMf[fids[f]]
            Rn = np.array(M.rotation)
            e["fk"] = max(e["fk"], rel_err(p[:, i], M.translation), rel_err(R[:, 3 * i : 3 * i + 3], Rn))
            Jl = np.array(pin.getFrameJacobian(num.model, num.data, fids[f], pin.LOCAL_WORLD_ALIGNED)) @ num.S
            Jb = np.array(pin.getFrameJacobian(num.model, num.data, fids[f], pin.LOCAL)) @ num.S
            Js = J_sym[6 * i : 6 * i + 6]
            e["jac"] = max(e["jac"], rel_err(Js, Jl))
            # The body (LOCAL) Jacobian from the symbolic one: both halves rotated into the frame.
            e["jloc"] = max(e["jloc"], rel_err(np.vstack([Rn.T @ Js[:3], Rn.T @ Js[3:]]), Jb))
        Mn = num.mass_matrix(q)
        e["M6"] = max(e["M6"], rel_err(np.array(M6(q)), Mn[:6] @ num.S))
        e["M"] = max(e["M"], rel_err(np.array(fns["crba"](qpin_sym)), Mn))
        v = num.S @ qd_prev
        num.model.gravity.linear = np.zeros(3)
        bias_n = pin.rnea(num.model, num.data, qp, v, zero_v)
        num.model.gravity.linear = np.asarray(g, float)
        grav_n = pin.computeGeneralizedGravity(num.model, num.data, qp)
        bias_s = np.array(fns["rnea"](qpin_sym, v, zero_v, np.zeros(3))).ravel()
        grav_s = np.array(fns["rnea"](qpin_sym, zero_v, zero_v, g)).ravel()
        e["bias"] = max(e["bias"], rel_err(bias_s, bias_n))
        e["grav"] = max(e["grav"], rel_err(grav_s, grav_n))
        e["com"] = max(e["com"], rel_err(np.array(fns["com"](qpin_sym)).ravel(), num.com(q)))
    nf = len(frames)
    return [
        CheckResult(f"frame placements ({nf} frames) vs Pinocchio numeric", n, e["fk"], tol),
        CheckResult(
            f"frame Jacobians LOCAL_WORLD_ALIGNED ({nf} frames, over planner rates) vs Pinocchio", n, e["jac"], tol
        ),
        CheckResult(f"frame Jacobians LOCAL (body, {nf} frames) vs Pinocchio", n, e["jloc"], tol),
        CheckResult("mass-matrix base rows M6*S (M_s of eq. 42) vs Pinocchio crba", n, e["M6"], tol),
        CheckResult("mass matrix, all rows, vs Pinocchio crba", n, e["M"], tol),
        CheckResult("bias term (velocity, no gravity) vs Pinocchio rnea", n, e["bias"], tol),
        CheckResult("gravity term (tilted g) vs Pinocchio computeGeneralizedGravity", n, e["grav"], tol),
        CheckResult("centre of mass vs Pinocchio", n, e["com"], tol),
    ]


def _inside(cfg, zmp) -> bool:
    return all(
        np.cross(cfg.csp[(i + 1) % cfg.ns] - cfg.csp[i], zmp - cfg.csp[i]) @ cfg.normal > 0 for i in range(cfg.ns)
    )


def static_zmp_check(sym, n=200, seed=4, tol=1e-10) -> CheckResult:
    """At rest on level ground without loads the ZMP is the centre of mass projected on the plane."""
    num = NumericModel(sym.cfg, sym.info)
    mon = sym.functions["monitor"]
    worst = 0.0
    zeros = np.zeros(sym.cfg.nq)
    g = np.array([0.0, 0.0, -9.81])
    for q, *_ in random_states(sym.cfg, n, seed):
        zmp = np.array(mon(q, zeros, zeros, g, np.zeros(len(sym.cfg.loads)), sym.cfg.csp.reshape(-1))[2]).ravel()
        c = num.com(q)
        worst = max(worst, float(np.max(np.abs(zmp[:2] - c[:2]))), abs(zmp[2] - sym.cfg.csp[0, 2]))
    return CheckResult("static ZMP = ground projection of the centre of mass (m)", n, worst, tol)


def static_tpc_sign_check(sym, n=200, seed=5) -> CheckResult:
    """At rest every u_j <= 0 exactly when the ZMP is inside the CSP (counts disagreements)."""
    mon = sym.functions["monitor"]
    cfg = sym.cfg
    zeros = np.zeros(cfg.nq)
    g = np.array([0.0, 0.0, -9.81])
    rng = np.random.default_rng(seed)
    bad = inside_count = 0
    for q, *_ in random_states(cfg, n, seed):
        load = rng.uniform(0.0, 3000.0, size=len(cfg.loads))
        u, _, zmp, _ = (np.array(x).ravel() for x in mon(q, zeros, zeros, g, load, cfg.csp.reshape(-1)))
        inside = _inside(cfg, zmp)
        inside_count += int(inside)
        bad += int(inside != bool(np.all(u <= 0)))
    return CheckResult(
        "static: ZMP inside CSP <=> all u_j <= 0 (disagreements)",
        n,
        float(bad),
        0.0,
        f"{inside_count} inside, {n - inside_count} outside",
    )


def tilted_zmp_on_plane_check(sym, n=200, seed=6, tol=1e-10) -> CheckResult:
    """With gravity tilted up to ~40 deg and the robot moving, the ZMP lies on the support plane
    and F^S's moment about it is along the normal (eq. 21)."""
    cfg = sym.cfg
    mon = sym.functions["monitor"]
    rng = np.random.default_rng(seed)
    n_hat, p0 = cfg.normal, cfg.csp[0]
    worst = 0.0
    for q, qd_prev, qd, _, load, *_ in random_states(cfg, n, seed):
        tilt = rng.uniform(-0.8, 0.8, size=2)
        g = 9.81 * np.array([tilt[0], tilt[1], -1.0]) / np.linalg.norm([tilt[0], tilt[1], -1.0])
        _, F, zmp, _ = (np.array(x).ravel() for x in mon(q, qd_prev, qd, g, load, cfg.csp.reshape(-1)))
        tau_z = F[3:] - np.cross(zmp, F[:3])
        tangential = tau_z - (tau_z @ n_hat) * n_hat
        worst = max(worst, abs((zmp - p0) @ n_hat), float(np.max(np.abs(tangential))) / max(1.0, np.max(np.abs(F))))
    return CheckResult("tilted gravity: ZMP on the support plane, moment normal (m, relative)", n, worst, tol)
