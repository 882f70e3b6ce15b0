"""The cross-checks behind `tipqp verify` and the test suite. Each returns a CheckResult."""

from __future__ import annotations

import ctypes
from dataclasses import asdict, dataclass

import numpy as np

from .body_sum import support_wrench_body_sum
from .c_functions import CFunction, casadi_nonzeros
from .numeric_model import NumericModel
from .samples import random_states


@dataclass
class CheckResult:
    name: str
    samples: int
    max_error: float
    tolerance: float
    detail: str = ""

    @property
    def holds(self) -> bool:
        return bool(np.isfinite(self.max_error) and self.max_error <= self.tolerance)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["holds"] = self.holds
        return d


def rel_err(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def function_inputs(name, state):
    q, qd_prev, qd, g, load, task, lam, csp = state
    if name == "qp":
        return [q, qd_prev, g, load, task, lam, 1.0, csp]
    if name == "monitor":
        return [q, qd_prev, qd, g, load, csp]
    return [q]


def generated_vs_casadi(sym, lib_path, n=200, seed=1, tol=1e-10) -> list[CheckResult]:
    """Each generated C function against its CasADi function, value by value and pattern by pattern."""
    lib = ctypes.CDLL(str(lib_path))
    out = []
    for key, f in sorted(sym.functions.items()):
        cf = CFunction(lib, f)
        worst = 0.0
        for state in random_states(sym.cfg, n, seed):
            ins = function_inputs(key, state)
            for a, b in zip(cf(*ins), casadi_nonzeros(f, *ins)):
                worst = max(worst, rel_err(a, b))
        if not cf.patterns_equal:
            worst = np.inf
        out.append(CheckResult(f"generated C {f.name()} vs CasADi", n, worst, tol, "sparsity identical" if cf.patterns_equal else "SPARSITY DIFFERS"))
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
        CheckResult("support wrench: CasADi vs Pinocchio numeric RNEA", n, e_rnea, tol),
        CheckResult("support wrench: CasADi vs paper's per-body sum (eq. 17-19)", n, e_sum, tol),
    ]


def kinematics_checks(sym, n=200, seed=3, tol=1e-10) -> list[CheckResult]:
    """Frame placements, task Jacobians and mass-matrix rows against Pinocchio numeric."""
    num = NumericModel(sym.cfg, sym.info)
    rb = sym.rigid_body
    e_fk = e_jac = e_M = e_com = 0.0
    import casadi as ca

    from ..symbolic.quantities import RigidBody

    rbw = RigidBody(rb, sym.info, sym.cfg)
    qs = ca.SX.sym("q", sym.cfg.nq)
    jac = ca.Function("J", [qs], [ca.vertcat(*[rbw.frame_jacobian(qs, f) for f in sym.cfg.frames])])
    M6 = ca.Function("M6", [qs], [rbw.base_rows_M(qs)])
    for q, *_ in random_states(sym.cfg, n, seed):
        p, R = rb["frames"](rbw.q_pin(ca.DM(q)))
        p, R = np.array(p), np.array(R)
        for i, f in enumerate(sym.cfg.frames):
            pn, Rn = num.frame_pose(q, f)
            e_fk = max(e_fk, rel_err(p[:, i], pn), rel_err(R[:, 3 * i : 3 * i + 3], Rn))
        Jn = np.vstack([num.frame_jacobian(q, f) for f in sym.cfg.frames])
        e_jac = max(e_jac, rel_err(np.array(jac(q)), Jn))
        Mn = num.mass_matrix(q)[:6] @ num.S
        e_M = max(e_M, rel_err(np.array(M6(q)), Mn))
        e_com = max(e_com, rel_err(np.array(rb["com"](rbw.q_pin(ca.DM(q)))).ravel(), num.com(q)))
    return [
        CheckResult("frame placements: CasADi vs Pinocchio numeric", n, e_fk, tol),
        CheckResult("frame Jacobians (LOCAL_WORLD_ALIGNED, over planner rates) vs Pinocchio", n, e_jac, tol),
        CheckResult("mass-matrix base rows M6*S vs Pinocchio crba", n, e_M, tol),
        CheckResult("centre of mass vs Pinocchio", n, e_com, tol),
    ]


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
    bad = 0
    for q, *_ in random_states(cfg, n, seed):
        load = rng.uniform(0.0, 3000.0, size=len(cfg.loads))
        u, _, zmp, _ = (np.array(x).ravel() for x in mon(q, zeros, zeros, g, load, cfg.csp.reshape(-1)))
        inside = all(
            np.cross(cfg.csp[(i + 1) % cfg.ns] - cfg.csp[i], zmp - cfg.csp[i]) @ cfg.normal > 0 for i in range(cfg.ns)
        )
        bad += int(inside != bool(np.all(u <= 0)))
    return CheckResult("static: ZMP inside CSP <=> all u_j <= 0 (disagreements)", n, float(bad), 0.0)
