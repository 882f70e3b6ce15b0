"""Check 4: u = A_T qd(t) - B_T is dt * Xi^T F^S with the finite-difference acceleration, and
u/dt tends to the continuous-time tip-over power Xi^T F^S(q, qd, qdd) at first order in dt.

dt is baked into the generated functions (cfg.dt), so the convergence study rebuilds the
symbolic functions for several dt values from the same exported rigid-body functions.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..symbolic.functions import build_functions
from .checks import CheckResult, rel_err
from .numeric_model import NumericModel
from .samples import random_states


def tipover_twists(csp: np.ndarray) -> np.ndarray:
    """Xi (6 x ns) in numpy from the CSP vertices (docs/model.md M9), independent of CasADi's."""
    ns = len(csp)
    cols = []
    for i in range(ns):
        p, pn = csp[i], csp[(i + 1) % ns]
        e = (p - pn) / np.linalg.norm(p - pn)
        cols.append(np.concatenate([-np.cross(e, p), e]))
    return np.array(cols).T


def finite_difference_check(sym, n=200, seed=7, tol=1e-10) -> CheckResult:
    """monitor's u against dt * Xi^T F^S with F^S from Pinocchio's RNEA at qdd = (qd - qd_prev)/dt."""
    cfg = sym.cfg
    num = NumericModel(cfg, sym.info)
    mon = sym.functions["monitor"]
    Xi = tipover_twists(cfg.csp)
    worst = 0.0
    for q, qd_prev, qd, g, load, _, _, csp in random_states(cfg, n, seed):
        u = np.array(mon(q, qd_prev, qd, g, load, csp)[0]).ravel()
        F = num.support_wrench(q, qd_prev, qd, g, load)
        worst = max(worst, rel_err(u, cfg.dt * Xi.T @ F))
    return CheckResult("discretisation: u = dt Xi^T F^S(finite-difference qdd) (relative)", n, worst, tol)


def _trajectory(cfg, rng):
    """A smooth joint trajectory q(t) = q0 + a sin(w t + phi), within the rate limits near t = 0."""
    lo = np.where(np.isfinite(cfg.q_lo), cfg.q_lo, -np.pi)
    hi = np.where(np.isfinite(cfg.q_hi), cfg.q_hi, np.pi)
    q0 = rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo))
    w = rng.uniform(1.0, 3.0, size=cfg.nq)
    a = 0.3 * cfg.qd_max / w
    phi = rng.uniform(0, 2 * np.pi, size=cfg.nq)
    q = lambda t: q0 + a * np.sin(w * t + phi)  # noqa: E731
    qd = lambda t: a * w * np.cos(w * t + phi)  # noqa: E731
    qdd = lambda t: -a * w * w * np.sin(w * t + phi)  # noqa: E731
    return q, qd, qdd


def convergence_check(sym, dts=(0.04, 0.02, 0.01, 0.005, 0.0025), n_traj=5, seed=8) -> CheckResult:
    """Fit log(err) = s log(dt) + c, err = max |u_dt/dt - Xi^T F^S_continuous| over trajectories;
    the check holds when the fitted slope s is 1 within 0.1 (first order)."""
    cfg = sym.cfg
    num = NumericModel(cfg, sym.info)
    Xi = tipover_twists(cfg.csp)
    rng = np.random.default_rng(seed)
    trajs = [_trajectory(cfg, rng) for _ in range(n_traj)]
    g = np.array([0.0, 0.0, -9.81])
    load = np.full(len(cfg.loads), 100.0)
    errs = []
    for dt in dts:
        mon = build_functions(sym.rigid_body, sym.info, replace(cfg, dt=dt))["monitor"]
        worst = 0.0
        for q, qd, qdd in trajs:
            # u at time t uses the state at t - dt (here 0) and the new rate qd(dt).
            u = np.array(mon(q(0.0), qd(0.0), qd(dt), g, load, cfg.csp.reshape(-1))[0]).ravel()
            F = num.support_wrench_continuous(q(0.0), qd(0.0), qdd(0.0), g, load)
            worst = max(worst, float(np.max(np.abs(u / dt - Xi.T @ F))))
        errs.append(worst)
    slope = float(np.polyfit(np.log(dts), np.log(errs), 1)[0])
    pairs = ", ".join(f"dt {d:g}: {e:.3g}" for d, e in zip(dts, errs))
    return CheckResult(
        "discretisation: |u/dt - Xi^T F^S(continuous)| fitted slope - 1 (first order)",
        len(dts) * n_traj,
        abs(slope - 1.0),
        0.1,
        f"slope {slope:.4f}; {pairs} (N m)",
    )
