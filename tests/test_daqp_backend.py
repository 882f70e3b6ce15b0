"""The DAQP backend (runtime/src/qp_daqp.c, not wired into step() yet) on the QPs the Python
reference planner solves in experiment 2 (fig7), experiment 4 (fig9, posture; its QP at 8.8 s
has no solution) and the binding scenario where a tip-over row is active: the same solutions, the
rows met exactly, the same infeasible QP, warm starts from the previous active set, no heap call
after assign, and DAQP's exit codes mapped to the backend's statuses."""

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
from tipqp.scenario.scenario import load_scenario

SCENARIOS = ("fig7", "fig9", "binding_static_tpc")
OSQP_SOLVED, OSQP_PRIMAL_INFEASIBLE = 1, 3


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return load(build_backend_lib(tmp_path_factory.mktemp("daqp_lib")))


@pytest.fixture(scope="module")
def ref(omms_sym):
    """Each scenario's QPs as the reference planner solved them (all 400 steps)."""
    man = json.loads((generated_dir(omms_sym.cfg) / "manifest.json").read_text())
    out = {}
    for name in SCENARIOS:
        sc = load_scenario(repo_root() / "scenarios" / f"{name}.toml", fk=omms_sym.fk)
        qps, status = reference_qps(sc, omms_sym, man["qp"]["osqp"]["settings"])
        # fig9 stops at its infeasible QP (or recovers from it); the others solve every step
        assert name == "fig9" or (status == 0 and len(qps) == sc.n_steps), (name, status, len(qps))
        out[name] = [(qp, daqp_form(qp, omms_sym.cfg.ntask)) for qp in qps]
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
    nt, ns = omms_cfg.ntask, omms_cfg.ns
    pairs = ref[name]
    d0 = pairs[0][1]
    # the joint-bound rows are DAQP's simple bounds, the task rows its equalities
    assert d0.ms == omms_cfg.nq and int(d0.eq.sum()) == nt
    sols = _chain(lib, pairs, warm=True)
    tpc_active_steps = infeasible = 0
    for k, ((qp, d), s) in enumerate(zip(pairs, sols, strict=True)):
        if qp.osqp_status == OSQP_PRIMAL_INFEASIBLE:
            assert s.status == STATUS["INFEASIBLE"], (k, STATUS_NAMES[s.status])
            infeasible += 1
            continue
        assert qp.osqp_status == OSQP_SOLVED and s.status == STATUS["OPTIMAL"], (k, STATUS_NAMES[s.status])
        x = s.x
        ax = qp.A @ x
        assert np.max(np.abs(ax[:nt] - qp.u[:nt])) <= 1e-9, k
        # u_j = A_T x - B_T <= 0 exactly, against the rows before any tightening
        assert np.all(ax[nt : nt + ns] <= qp.u_raw[nt : nt + ns]), k
        # the rate bounds the QP holds, exactly (no tolerance)
        b = slice(nt + ns, None)
        assert np.all(x >= qp.l[b]) and np.all(x <= qp.u[b]), k
        # OSQP at eps 1e-10 is within ~3e-9 of the active-set solution
        assert np.max(np.abs(x - qp.x_ref)) <= 1e-7, k
        # KKT: H x + f + [I; A]' lam = 0, multipliers >= 0 at an upper bound, <= 0 at a lower one
        lam = np.zeros(len(qp.l))
        lam[np.concatenate([d.bound_rows, d.general_rows])] = s.lam
        grad = qp.P @ x + qp.q
        assert np.max(np.abs(grad + qp.A.T @ lam)) <= 1e-9 * max(1.0, np.max(np.abs(grad))), k
        at_hi, at_lo = np.isclose(ax, qp.u, rtol=0, atol=1e-12), np.isclose(ax, qp.l, rtol=0, atol=1e-12)
        assert np.all(lam[~at_hi & ~at_lo] == 0.0), k
        assert np.all(lam[at_hi & ~at_lo] >= 0.0) and np.all(lam[at_lo & ~at_hi] <= 0.0), k
        tpc_active_steps += bool(np.any(lam[nt : nt + ns] > 0.0))
    if name == "binding_static_tpc":
        assert tpc_active_steps >= 200, tpc_active_steps  # the tip-over row binds (README: 260 of 400)
    elif name == "fig7":
        assert tpc_active_steps == 0
    assert infeasible == (name == "fig9"), infeasible  # experiment 4's QP at 8.8 s (README)


def test_warm_start_from_the_previous_active_set_saves_iterations(lib, ref):
    pairs = ref["binding_static_tpc"]
    warm, cold = _chain(lib, pairs, warm=True), _chain(lib, pairs, warm=False)
    it_w, it_c = np.array([s.iter for s in warm]), np.array([s.iter for s in cold])
    assert [s.warm for s in warm] == [False] + [True] * (len(warm) - 1)
    assert not any(s.warm for s in cold)
    assert np.median(it_w) == 1 and it_w.max() <= 5, np.bincount(it_w)
    assert np.median(it_c) >= 5 and it_c.sum() > 2 * it_w.sum(), (np.bincount(it_c), np.bincount(it_w))
    for w, c in zip(warm, cold, strict=True):
        assert np.max(np.abs(w.x - c.x)) <= 1e-12
    # fig7 never leaves the task equalities' solution: one iteration per QP either way
    assert all(s.iter == 1 for s in _chain(lib, ref["fig7"], warm=True))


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
        assert np.max(np.abs(r.x - np.array([qp.x_ref for qp, _d in pairs]))) <= 1e-7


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
