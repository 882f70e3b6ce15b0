"""Issue 16: the reference planner's DAQP backend (the pip `daqp` package, scenario/qp_backends.py):
the QP in the runtime's layout (rate rows as simple bounds, task rows as equalities), warm starts,
refused data, the runtime's status codes, and whole scenarios against the OSQP backend."""

import json

import numpy as np
import osqp
import pytest
import scipy.sparse as sp

from tipqp import interface
from tipqp.interface import STATUS
from tipqp.paths import repo_root
from tipqp.runtime_build import generated_dir
from tipqp.scenario.qp_backends import DAQP_TO_TIPQP, DaqpBackend, make_backend
from tipqp.scenario.reference_planner import ReferencePlanner
from tipqp.scenario.scenario import load_scenario
from tipqp.verify.qp_solutions import signed_multipliers

NT, NS, N = 2, 3, 5  # task rows, TPC rows, variables
B0 = NT + NS


def _qp(seed=3):
    """A strictly convex QP in the generated layout [task (l == u); TPC (l = -inf); rate bounds (identity)],
    the TPC rows and the bounds tight enough that some of each are active at the optimum."""
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(N, N))
    Pf = M @ M.T + N * np.eye(N)
    q = rng.normal(size=N) * 10.0
    J = rng.normal(size=(NT, N))
    T = rng.normal(size=(NS, N))
    A = np.vstack([J, T, np.eye(N)])
    x0 = rng.uniform(-0.2, 0.2, size=N)  # a feasible point, inside the box
    l = np.concatenate([J @ x0, np.full(NS, -1e30), -0.4 * np.ones(N)])
    u = np.concatenate([J @ x0, T @ x0 + 0.01, 0.4 * np.ones(N)])
    return Pf, q, A, l, u


def _csc(Pf, A):
    return sp.csc_matrix(np.triu(Pf)), sp.csc_matrix(A)


def _osqp_polished(Pf, q, A, l, u):
    s = osqp.OSQP()
    s.setup(sp.csc_matrix(np.triu(Pf)), q, sp.csc_matrix(A), l, u, verbose=False, eps_abs=1e-12, eps_rel=1e-12,
            polishing=True, max_iter=200000)  # fmt: skip
    r = s.solve()
    assert r.info.status_val == 1 and r.info.status_polish == 1
    return r.x


def test_daqp_backend_solves_the_qp_exactly_on_its_rows():
    Pf, q, A, l, u = _qp()
    b = DaqpBackend(B0)
    b.update(*_pair(Pf, q, A, l, u))
    r = b.solve()
    assert r.info.status_val == 1 and b.tipqp_status(r) == STATUS["OK"]
    x = r.x
    Ax = A @ x
    assert np.max(np.abs(Ax[:NT] - u[:NT])) < 1e-13  # the equalities
    assert np.all(Ax[NT:B0] <= u[NT:B0] + 1e-13)
    # an active rate bound is met exactly, not to rounding (qp_daqp.c snaps it too)
    at_bound = np.isclose(np.abs(x), 0.4, rtol=0, atol=1e-9)
    assert at_bound.any() and np.all(np.abs(x[at_bound]) == 0.4) and np.all(np.abs(x) <= 0.4)
    assert np.any(np.isclose(Ax[NT:B0], u[NT:B0], rtol=0, atol=1e-9))  # a TPC row binds
    # an independent voice: OSQP polished to 1e-12, and the KKT conditions with signed multipliers
    assert np.max(np.abs(x - _osqp_polished(Pf, q, A, l, u))) < 1e-8
    kkt, y, _ = signed_multipliers(Pf, q, A, l, u, x)
    assert kkt < 1e-10
    assert r.info.prim_res == pytest.approx(float(np.max(np.maximum(np.maximum(l - Ax, Ax - u), 0.0))), abs=0)


def _pair(Pf, q, A, l, u):
    P, Ac = _csc(Pf, A)
    return P, q, Ac, l, u


def test_warm_start_from_the_last_active_set_and_reset():
    Pf, q, A, l, u = _qp()
    b = DaqpBackend(B0)
    b.update(*_pair(Pf, q, A, l, u))
    cold = b.solve()
    # a nearby QP (the next control step): the same active set, found in one iteration
    b.update(*_pair(Pf, q * (1 + 1e-6), A, l, u))
    warm = b.solve()
    b.reset()
    b.update(*_pair(Pf, q * (1 + 1e-6), A, l, u))
    again = b.solve()
    assert cold.info.iter > 1 and warm.info.iter == 1 and again.info.iter == cold.info.iter
    assert np.max(np.abs(warm.x - again.x)) < 1e-14


def test_refused_data_is_infeasible_and_not_answered_with_the_old_qp():
    Pf, q, A, l, u = _qp()
    b = DaqpBackend(B0)
    b.update(*_pair(Pf, q, A, l, u))
    good = b.solve()
    lo = l.copy()
    lo[B0] = u[B0] + 1.0  # lo > hi on a rate bound: DAQP's update refuses the data
    b.update(l=lo)
    r = b.solve()
    assert r.info.status_val == -1 and b.tipqp_status(r) == STATUS["QP_PRIMAL_INFEASIBLE"]
    assert r.info.iter == 0 and np.all(r.x == 0.0)
    b.update(l=l)
    back = b.solve()
    assert back.info.status_val == 1 and np.max(np.abs(back.x - good.x)) < 1e-13


def test_exit_flags_map_to_the_contracts_statuses():
    # the issue 16 contract: infeasible 6, unbounded 7, iteration limit / cycling 8, others 10
    assert DAQP_TO_TIPQP == {1: 0, -1: 6, -2: 8, -3: 7, -4: 8}
    assert DaqpBackend.tipqp_status(type("R", (), {"info": type("I", (), {"status_val": 4})})()) == 10
    assert STATUS["QP_OTHER"] == 10


def test_the_margin_is_the_runtimes():
    # the reference tightens by the numbers the runtime's DAQP path uses (interface, daqp_glue.c)
    S = 37.5
    assert DaqpBackend(B0).margin(S) == 2.0 * (interface.DAQP_TOL_ABS + interface.DAQP_TOL_REL * S)
    with pytest.raises(ValueError, match="unknown QP backend 'qpoases'"):
        make_backend("qpoases", {}, B0)


def test_rate_rows_must_be_the_identity():
    Pf, q, A, l, u = _qp()
    A = A.copy()
    A[B0, 0] = 2.0
    with pytest.raises(ValueError, match="identity"):
        DaqpBackend(B0).update(*_pair(Pf, q, A, l, u))


@pytest.fixture(scope="module")
def osqp_settings(omms_cfg):
    return json.loads((generated_dir(omms_cfg) / "manifest.json").read_text())["qp"]["osqp"]["settings"]


@pytest.mark.parametrize("name", ["fig9_relaxed", "binding_reach_tpc"])
def test_reference_runs_agree_between_backends(omms_sym, osqp_settings, name):
    """The whole fallback sequence on both backends: task scaling and relaxation (fig9_relaxed),
    the TPC binding, task scaling and QP failures with safe commands (binding_reach_tpc)."""
    sc = load_scenario(repo_root() / "scenarios" / f"{name}.toml", fk=omms_sym.fk)
    runs = {b: ReferencePlanner(omms_sym.functions, sc.cfg, osqp_settings, backend=b).run(sc) for b in ("osqp", "daqp")}
    (st_o, log_o, cols), (st_d, log_d, _) = runs["osqp"], runs["daqp"]
    c = {k: i for i, k in enumerate(cols)}
    status = log_o[:, c["qp_status"]]
    assert st_o == st_d and len(log_o) == len(log_d)
    assert np.array_equal(status, log_d[:, c["qp_status"]])
    assert np.sum(status == STATUS["TASK_SCALED"]) >= 2  # the fallback ran (fig9_relaxed 2, binding_reach_tpc 8)
    # Each QP has one solution, which both solvers find, until a scaled task's bisection lands on
    # another grid point: it accepts a probe by its rows within the backend's own tolerance (OSQP's
    # ~1e-9, DAQP's ~1e-11), which moves its verdict on a probe at the feasible set's edge.
    scale = c["task_scale"]
    differ = np.flatnonzero(log_o[:, scale] != log_d[:, scale])
    n = int(differ[0]) if differ.size else len(status)
    qd = [c[f"qd_{s}"] for s in sc.cfg.suffixes]
    assert n >= 260 and np.max(np.abs(log_o[:n, qd] - log_d[:n, qd])) < 1e-7  # measured 4.6e-9, 3.1e-8
    # measured: binding_reach_tpc's step 271, s = 1.07421875 vs 1.072265625 (two of the bisection's steps)
    assert np.max(np.abs(log_o[:, scale] - log_d[:, scale])) <= 1.0 / 256.0
    it = c["qp_iter"]
    # DAQP warm-started: one active-set iteration in most steps; OSQP checks termination every 25
    assert np.median(log_d[:, it]) == 1 and np.median(log_o[:, it]) >= 25
