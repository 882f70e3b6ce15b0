"""Finite but extreme inputs (docs/reliability.md, section 4, QP_NONFINITE): overflow inside the
generated code is EVAL; overflow inside OSQP is reported by OSQP (QP_OTHER, MAX_ITER, primal
infeasible) before a non-finite solution could reach the command; nothing gives QP_NONFINITE or
QP_DUAL_INFEASIBLE, and every output stays finite and braking."""

import collections

import numpy as np
import pytest

from tipqp.paths import repo_root
from tipqp.runtime.binding import STATUS, Planner
from tipqp.scenario.scenario import load_scenario

NAME = {v: k for k, v in STATUS.items()}


@pytest.fixture(scope="module")
def start(omms_sym):
    sc = load_scenario(repo_root() / "scenarios" / "fig7.toml", fk=omms_sym.fk, n_steps=2)
    args = dict(
        q=sc.q0,
        qd_prev=np.zeros(sc.cfg.nq),
        base_pose=sc.base0,
        g_C=sc.g_C,
        load=sc.load[0],
        csp=sc.csp,
        ee_ref_p=sc.ee_ref_p[1].reshape(-1),
        ee_ref_R=sc.ee_ref_R[1].transpose(0, 2, 1).reshape(-1),
    )
    return sc.cfg, {k: np.asarray(v, dtype=float) for k, v in args.items()}


def _finite(r):
    return all(np.all(np.isfinite(getattr(r, k))) for k in ("qd", "u", "zmp", "F_S", "V_C", "ee_p", "ee_R"))


def test_overflow_inside_the_generated_code_is_eval(start, omms_runtime_lib):
    """A finite load of 1e308 N overflows F^S in the generated `qp` function: the runtime's check
    of the generated data returns EVAL, never a solve on Inf data."""
    cfg, a = start
    p = Planner(omms_runtime_lib)
    brake = cfg.brake
    qd_prev = np.full(cfg.nq, 0.05)
    r = p.step(**{**a, "qd_prev": qd_prev, "load": np.full(len(cfg.loads), 1e308)}, brake=brake)
    assert r.status == STATUS["EVAL"], r.status_str
    assert _finite(r) and np.all(np.abs(r.qd) < np.abs(qd_prev))  # braking fallback
    # the same load at 1e300 is still finite in the generated code, but the coupling rows' B_T
    # (l = u) lies beyond the solvers' infinity 1e30: clipped, l > u, which step() reports as primal
    # infeasible before either backend sees the data (no iteration)
    load = np.full(len(cfg.loads), 1e300)
    for backend in ("daqp", "osqp"):
        p.set_backend(backend)
        r = p.step(**{**a, "load": load}, lam=1.0, tpc_on=False, brake=brake)
        assert r.status == STATUS["QP_PRIMAL_INFEASIBLE"] and r.qp_iter == 0 and _finite(r), (backend, r.status_str)


# What the scan reaches on each backend: OSQP also stops at its iteration limit and refuses data
# updates that overflow its scaling; DAQP's active set ends optimal or infeasible there.
SCAN_OUTCOMES = {
    "osqp": {"OK", "EVAL", "QP_PRIMAL_INFEASIBLE", "QP_OTHER", "QP_MAX_ITER"},
    "daqp": {"OK", "EVAL", "QP_PRIMAL_INFEASIBLE"},
}


@pytest.mark.parametrize("backend", sorted(SCAN_OUTCOMES))
def test_extreme_finite_inputs_never_give_a_nonfinite_or_dual_infeasible_qp(backend, start, omms_runtime_lib):
    """Seeded scan: 1-3 input arrays with entries up to 1e306, lambda up to 1e300, TPC on/off.
    (A 60 s run of the same scan, 337,642 steps, is recorded in docs/reliability.md.)"""
    cfg, a = start
    p = Planner(omms_runtime_lib)
    p.set_backend(backend)
    brake = cfg.brake
    rng = np.random.default_rng(2026)
    keys = ["q", "qd_prev", "g_C", "load", "csp", "ee_ref_p"]
    seen = collections.Counter()
    for _ in range(3000):
        b = dict(a)
        for k in rng.choice(keys, size=rng.integers(1, 4), replace=False):
            x = a[k] * 10.0 ** rng.uniform(-3, 1, a[k].shape)
            big = rng.random(a[k].shape) < 0.3
            b[k] = x + big * rng.choice([-1.0, 1.0], a[k].shape) * 10.0 ** rng.uniform(-5, 306, a[k].shape)
        lam = 10.0 ** rng.uniform(-6, 300) if rng.random() < 0.7 else 0.0
        r = p.step(**b, lam=lam, tpc_on=bool(rng.integers(0, 2)), brake=brake)
        seen[NAME[r.status]] += 1
        assert r.status not in (STATUS["QP_NONFINITE"], STATUS["QP_DUAL_INFEASIBLE"]), (r.status_str, lam)
        assert _finite(r)
    # the scan reaches every other outcome, so it does exercise the solver on extreme data
    print(backend, dict(seen))
    assert SCAN_OUTCOMES[backend] <= set(seen), seen


def test_negative_lambda_is_refused_never_dual_infeasible(start, omms_runtime_lib):
    """A negative lambda would make P indefinite: step() refuses it as INPUT_RANGE, with a finite
    braking command, before any generated function or the solver runs."""
    cfg, a = start
    p = Planner(omms_runtime_lib)
    brake = cfg.brake
    for lam in (-1e-3, -0.1, -1.0, -1e3):
        for tpc in (False, True):
            r = p.step(**a, lam=lam, tpc_on=tpc, brake=brake)
            assert r.status == STATUS["INPUT_RANGE"], (lam, r.status_str)
            assert _finite(r)
