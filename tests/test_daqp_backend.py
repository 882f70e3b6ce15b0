"""The DAQP backend (runtime/src/qp_daqp.c) on the QPs the Python reference planner solves on OSQP
in experiment 2 (fig7), experiment 4 (fig9, posture; its QP at 8.8 s has no solution) and the
binding scenario where a tip-over bound is active (lambda = 0: H is singular on s, DAQP's
semi-proximal path): the same solutions where OSQP solved, the rows met exactly, the same
infeasible QP, warm starts from the previous active set, no heap call after assign, and DAQP's
exit codes mapped to the backend's statuses. The QPs are in the diagonal form (quantities.py
qp_data): x = [qd; s], rows [task; coupling; rate bounds; s bounds]."""

import ctypes
import json

import numpy as np
import pytest

from tipqp.bench.daqp_lib import (
    STATUS,
    STATUS_NAMES,
    Backend,
    build_backend_lib,
    build_driver,
    load,
    run_driver,
    write_qps,
)
from tipqp.bench.daqp_qps import daqp_form, reference_qps
from tipqp.paths import repo_root
from tipqp.runtime_build import generated_dir
from tipqp.scenario.qp_layout import QPLayout
from tipqp.scenario.scenario import load_scenario

SCENARIOS = ("fig7", "fig9", "binding_static_tpc")
OSQP_SOLVED, OSQP_SOLVED_INACCURATE, OSQP_PRIMAL_INFEASIBLE, OSQP_MAX_ITER = 1, 2, 3, 7


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return load(build_backend_lib(tmp_path_factory.mktemp("daqp_lib")))


@pytest.fixture(scope="module")
def ref(omms_sym):
    """Each scenario's QPs as the reference planner met them (all 400 steps). On
    binding_static_tpc OSQP stops at max_iter in some (lambda = 0: no curvature on s); the
    reference planner then scales the task, and the main QPs are recorded all the same."""
    man = json.loads((generated_dir(omms_sym.cfg) / "manifest.json").read_text())
    out = {}
    for name in SCENARIOS:
        sc = load_scenario(repo_root() / "scenarios" / f"{name}.toml", fk=omms_sym.fk)
        qps, status = reference_qps(sc, omms_sym, man["qp"]["osqp"]["settings"])
        # fig9 stops at its infeasible QP (or recovers from it); the others reach every step
        assert name == "fig9" or len(qps) == sc.n_steps, (name, status, len(qps))
        out[name] = [(qp, daqp_form(qp, QPLayout.of(omms_sym.cfg))) for qp in qps]
    return out


def _backend(lib, d, offset=0, **settings):
    return Backend(lib, d.H.shape[0], len(d.lo), d.ms, settings, offset)


def _chain(lib, pairs, warm):
    be = _backend(lib, pairs[0][1])
    out = []
    for _qp, d in pairs:
        be.load(d.H, d.f, d.A, d.lo, d.hi, d.eq)
        out.append(be.solve(warm))
    return out


@pytest.mark.parametrize("name", SCENARIOS)
def test_warm_started_solutions_match_the_reference_and_meet_the_rows_exactly(lib, ref, omms_cfg, name):
    L = QPLayout.of(omms_cfg)
    nt, ns, nq, b0, sb = L.nt, L.ns, L.nq, L.b0, L.sb
    pairs = ref[name]
    d0 = pairs[0][1]
    # the rate and s bounds are DAQP's simple bounds (all n variables), the task and coupling rows
    # its equalities
    assert d0.ms == nq + ns and int(d0.eq.sum()) == nt + ns
    sols = _chain(lib, pairs, warm=True)
    tpc_active_steps = infeasible = osqp_stopped = 0
    for k, ((qp, d), s) in enumerate(zip(pairs, sols, strict=True)):
        if qp.osqp_status == OSQP_PRIMAL_INFEASIBLE:
            assert s.status == STATUS["INFEASIBLE"], (k, STATUS_NAMES[s.status])
            infeasible += 1
            continue
        assert qp.osqp_status in (OSQP_SOLVED, OSQP_SOLVED_INACCURATE, OSQP_MAX_ITER), (k, qp.osqp_status)
        assert s.status == STATUS["OPTIMAL"], (k, STATUS_NAMES[s.status])
        x = s.x
        ax = qp.A @ x
        assert np.max(np.abs(ax[: nt + ns] - qp.u[: nt + ns])) <= 1e-9, k  # task and coupling rows
        # u_j = A_T qd - B_T <= 0 exactly (the command's own indicators, not s)
        assert np.all(qp.A[nt : nt + ns, :nq] @ x[:nq] - qp.u_raw[nt : nt + ns] <= qp.u_raw[sb:]), k
        # the rate and s bounds the QP holds, exactly (no tolerance)
        assert np.all(x >= qp.l[b0:]) and np.all(x <= qp.u[b0:]), k
        # OSQP at eps 1e-10 is within ~3e-9 of the active-set solution where it solved
        if qp.osqp_status == OSQP_SOLVED:
            assert np.max(np.abs(x - qp.x_ref)) <= 1e-7, k
        else:
            osqp_stopped += 1
        # KKT: H x + f + [I; A]' lam = 0, multipliers >= 0 at an upper bound, <= 0 at a lower one
        lam = np.zeros(len(qp.l))
        lam[np.concatenate([d.bound_rows, d.general_rows])] = s.lam
        grad = qp.P @ x + qp.q
        assert np.max(np.abs(grad + qp.A.T @ lam)) <= 1e-9 * max(1.0, np.max(np.abs(grad))), k
        at_hi, at_lo = np.isclose(ax, qp.u, rtol=0, atol=1e-12), np.isclose(ax, qp.l, rtol=0, atol=1e-12)
        assert np.all(lam[~at_hi & ~at_lo] == 0.0), k
        assert np.all(lam[at_hi & ~at_lo] >= 0.0) and np.all(lam[at_lo & ~at_hi] <= 0.0), k
        tpc_active_steps += bool(np.any(lam[sb:] > 0.0))
    if name == "binding_static_tpc":
        assert tpc_active_steps >= 200, tpc_active_steps  # the tip-over row binds (README: 260 of 400)
    else:
        assert osqp_stopped == 0 or name == "fig9", osqp_stopped
    if name == "fig7":
        assert tpc_active_steps == 0
    assert infeasible == (name == "fig9"), infeasible  # experiment 4's QP at 8.8 s (README)


def test_warm_start_from_the_previous_active_set_saves_iterations(lib, ref):
    pairs = ref["binding_static_tpc"]
    warm, cold = _chain(lib, pairs, warm=True), _chain(lib, pairs, warm=False)
    it_w, it_c = np.array([s.iter for s in warm]), np.array([s.iter for s in cold])
    assert [s.warm for s in warm] == [False] + [True] * (len(warm) - 1)
    assert not any(s.warm for s in cold)
    # lambda = 0: every solve is DAQP's proximal path (eta 1e-14), measured warm median 4, max 9
    # (sum 1321), cold median 9 (sum 3677); the old form's positive definite H took 1 warm
    assert np.median(it_w) <= 4 and it_w.max() <= 10, np.bincount(it_w)
    assert np.median(it_c) >= 6 and it_c.sum() > 2 * it_w.sum(), (np.bincount(it_c), np.bincount(it_w))
    for w, c in zip(warm, cold, strict=True):
        assert np.max(np.abs(w.x - c.x)) <= 1e-12  # 1.6e-13 measured
    # fig7 never leaves the task equalities' solution: one iteration per QP, but for its first (cold,
    # at lambda = 0: the proximal path, 4 iterations)
    its = [s.iter for s in _chain(lib, ref["fig7"], warm=True)]
    assert its[0] <= 4 and all(i == 1 for i in its[1:]), np.bincount(its)


def test_no_heap_call_after_assign_and_the_driver_agrees(lib, ref, tmp_path):
    """The C driver wraps malloc/calloc/realloc/free of the backend and DAQP (ld --wrap)."""
    exe = build_driver(tmp_path / "drv")
    for name in SCENARIOS:
        pairs = ref[name]
        f = tmp_path / f"{name}.bin"
        write_qps(f, [d for _qp, d in pairs])
        r = run_driver(exe, f, "warm", 2)
        sols = _chain(lib, pairs, warm=True)
        assert r.allocs == 0, (name, r.allocs)
        assert np.array_equal(r.status, [s.status for s in sols]) and np.sum(r.status == 0) >= len(pairs) - 1
        assert np.array_equal(r.x, np.array([s.x for s in sols]))
        assert np.array_equal(r.iter, [s.iter for s in sols])


def test_the_backend_and_daqp_are_clean_under_asan_and_ubsan(ref, tmp_path):
    """The workspace is laid out here the way DAQP's own setup would allocate it: any array too
    small shows as an out-of-bounds access of DAQP's (compiled with the sanitizers too)."""
    exe = build_driver(tmp_path / "asan", sanitize=True)
    f = tmp_path / "binding.bin"
    pairs = ref["binding_static_tpc"]
    write_qps(f, [d for _qp, d in pairs])
    for mode in ("warm", "cold"):
        r = run_driver(exe, f, mode, 1)
        assert r.allocs == 0 and np.all(r.status == 0), mode
        solved = np.array([qp.osqp_status == OSQP_SOLVED for qp, _d in pairs])  # OSQP stops at max_iter in some
        assert solved.sum() >= 250, solved.sum()
        assert np.max(np.abs(r.x - np.array([qp.x_ref for qp, _d in pairs]))[solved]) <= 1e-7


def test_equality_rows_released_and_restored_between_solves(lib, ref, omms_cfg):
    """The relaxed task (step.c's second chance: the task rows free, a penalty in H and f) and
    back: each warm solve equals a cold one."""
    nt = omms_cfg.ntask
    qp, d = ref["binding_static_tpc"][150]
    J = d.A[:nt]
    w = 1e3
    relaxed = dict(H=d.H + 2 * w * J.T @ J, f=d.f - 2 * w * J.T @ d.hi[d.ms : d.ms + nt])
    lo, hi, eq = d.lo.copy(), d.hi.copy(), d.eq.copy()
    lo[d.ms : d.ms + nt], hi[d.ms : d.ms + nt], eq[:] = -1e30, 1e30, 0
    be, fresh = _backend(lib, d), _backend(lib, d)
    seq = [(d.H, d.f, d.lo, d.hi, d.eq), (relaxed["H"], relaxed["f"], lo, hi, eq), (d.H, d.f, d.lo, d.hi, d.eq)]
    for k, (H, f, lo_k, hi_k, eq_k) in enumerate(seq):
        be.load(H, f, d.A, lo_k, hi_k, eq_k)
        fresh.load(H, f, d.A, lo_k, hi_k, eq_k)
        a, b = be.solve(True), fresh.solve(False)
        assert a.status == b.status == STATUS["OPTIMAL"], k
        assert a.warm == (k > 0) and np.max(np.abs(a.x - b.x)) <= 1e-12, k
    assert a.n_active >= nt  # the task equalities are back in the active set


def _small(lib, H, f, A, lo, hi, eq, ms, **settings):
    be = Backend(lib, len(f), len(lo), ms, settings)
    be.load(np.asarray(H, float), f, np.asarray(A, float).reshape(len(lo) - ms, len(f)), lo, hi, eq)
    return be


def test_exit_codes_map_to_the_backends_statuses(lib):
    H, f = np.eye(2), np.array([-1.0, -1.0])
    # crossed bounds, and two rows no x meets
    assert _small(lib, H, f, [], [0.5, 0.0], [0.0, 1.0], [0, 0], 2).solve(True).status == STATUS["INFEASIBLE"]
    rows = [[1.0, 1.0], [1.0, 1.0]]
    be = _small(lib, H, f, rows, [-1.0, -1.0, 1.0, -1e30], [1.0, 1.0, 1e30, 0.0], [0, 0, 0, 0], 2)
    assert be.solve(True).status == STATUS["INFEASIBLE"]
    # three equalities on two variables that contradict each other
    rows = [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]
    be = _small(lib, H, f, rows, [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [1, 1, 1], 0)
    assert be.solve(True).status == STATUS["OVERDETERMINED"]
    # an indefinite Hessian
    be = _small(lib, np.diag([-1.0, 1.0]), f, [[1.0, 1.0]], [-1.0], [1.0], [0], 0)
    assert be.solve(True).status == STATUS["NONCONVEX"]
    # the iteration limit: the unconstrained optimum (1, 1) violates x0 + x1 <= 1
    args = (H, f, [[1.0, 1.0]], [-1e30], [1.0], [0], 0)
    assert _small(lib, *args, iter_limit=1).solve(True).status == STATUS["ITER_LIMIT"]
    ok = _small(lib, *args).solve(True)
    assert ok.status == STATUS["OPTIMAL"] and np.allclose(ok.x, [0.5, 0.5], rtol=0, atol=1e-15) and ok.lam[0] > 0
    names = {lib.tipqp_daqp_status_str(s).decode() for s in range(len(STATUS_NAMES))}
    assert len(names) == len(STATUS_NAMES) and "unknown status" not in names
    assert lib.tipqp_daqp_solve(None, 1, None, None, None) == STATUS["BAD_ARGUMENT"]


def test_a_failed_solve_is_not_a_warm_start(lib):
    H, f = np.eye(2), np.array([-1.0, -1.0])
    be = _small(lib, H, f, [[1.0, 1.0]], [-1e30, -1e30, -1e30], [1e30, 1e30, 1.0], [0, 0, 0], 2)
    assert be.solve(True).status == STATUS["OPTIMAL"]
    be.lo[:2], be.hi[:2] = 1.0, 0.0  # crossed: infeasible
    assert be.solve(True).status == STATUS["INFEASIBLE"]
    be.lo[:2], be.hi[:2] = -1e30, 1e30
    s = be.solve(True)
    assert s.status == STATUS["OPTIMAL"] and not s.warm and np.allclose(s.x, [0.5, 0.5], rtol=0, atol=1e-15)


def test_size_and_assign_refuse_bad_dimensions_and_small_blocks(lib, ref):
    assert lib.tipqp_daqp_size(0, 3, 0) == 0
    assert lib.tipqp_daqp_size(2, 3, 3) == 0  # more simple bounds than variables
    assert lib.tipqp_daqp_size(3, 2, 3) == 0  # m < ms
    n, m, ms = 17, 32, 17
    size = lib.tipqp_daqp_size(n, m, ms)
    buf = ctypes.create_string_buffer(size)
    assert not lib.tipqp_daqp_assign(buf, size - 1, n, m, ms, None)
    assert lib.tipqp_daqp_assign(buf, size, n, m, ms, None)
    # any alignment of the caller's block: the backend aligns it itself, with the same results
    _qp, d = ref["binding_static_tpc"][120]
    sols = []
    for offset in (0, 3, 8):
        be = _backend(lib, d, offset=offset)
        be.load(d.H, d.f, d.A, d.lo, d.hi, d.eq)
        sols.append(be.solve(True))
    assert all(s.status == STATUS["OPTIMAL"] and np.array_equal(s.x, sols[0].x) for s in sols)
