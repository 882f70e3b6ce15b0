"""Issue 16: the reference planner's DAQP backend (the pip `daqp` package, scenario/qp_backends.py):
the QP in the runtime's layout (the diagonal form x = [qd; s]: rate and s-bound rows as simple
bounds, task and coupling rows as equalities; at lambda = 0, no cost on s, the eliminated form),
warm starts, refused data, a tiny lambda (DAQP's proximal path),
the widened re-solve of dependent task rows, the runtime's status codes, and whole scenarios against
the OSQP backend."""

import json

import numpy as np
import osqp
import pytest
import scipy.sparse as sp

from tipqp import interface
from tipqp.interface import STATUS
from tipqp.paths import repo_root
from tipqp.runtime_build import generated_dir
from tipqp.scenario.qp_backends import DAQP_OVERDETERMINED, DAQP_TO_TIPQP, DaqpBackend, make_backend
from tipqp.scenario.reference_planner import ReferencePlanner
from tipqp.scenario.scenario import load_scenario
from tipqp.verify.qp_solutions import signed_multipliers

NT, NQ, NS = 2, 4, 3  # task rows, joints, CSP edges (s variables)
N = NQ + NS
B0 = NT + NS  # the first rate row; from here on A is the identity of all N variables
SB = B0 + NQ  # the first s-bound row


def _qp(seed=1, lam=0.5, J=None):
    """A QP in the generated diagonal form (quantities.qp_data): x = [qd; s], P diagonal (2 lam on s),
    rows [task (l == u); coupling T qd - s = B (l == u); rate bounds (identity on qd); s <= 0],
    the posture-like linear term and the bounds such that a rate bound and an s bound are active."""
    rng = np.random.default_rng(seed)
    Pf = np.diag(np.concatenate([rng.uniform(2.0, 6.0, NQ), np.full(NS, 2.0 * lam)]))
    q = np.concatenate([rng.normal(size=NQ) * 10.0, np.zeros(NS)])
    J = rng.normal(size=(NT, NQ)) if J is None else J
    T = rng.normal(size=(NS, NQ))
    x0 = rng.uniform(-0.2, 0.2, size=NQ)  # a feasible rate, inside the box, every s = -0.01 there
    B = T @ x0 + 0.01
    Z = np.zeros
    A = np.block([[J, Z((NT, NS))], [T, -np.eye(NS)], [np.eye(NQ), Z((NQ, NS))], [Z((NS, NQ)), np.eye(NS)]])
    l = np.concatenate([J @ x0, B, -0.4 * np.ones(NQ), np.full(NS, -1e30)])
    u = np.concatenate([J @ x0, B, 0.4 * np.ones(NQ), np.zeros(NS)])
    return Pf, q, A, l, u


def _eliminated(Pf, q, A, l, u):
    """The same QP with s = T qd - B substituted (the form before the diagonal one): P + 2 lam T'T,
    q - 2 lam T'B, rows [task; T qd <= B; rate bounds], all in qd."""
    lam2 = Pf[NQ, NQ]
    T, B = A[NT:B0, :NQ], l[NT:B0]
    P = Pf[:NQ, :NQ] + lam2 * T.T @ T
    qe = q[:NQ] - lam2 * T.T @ B
    Ae = np.vstack([A[:NT, :NQ], T, np.eye(NQ)])
    le = np.concatenate([l[:NT], np.full(NS, -1e30), l[B0:SB]])
    ue = np.concatenate([u[:NT], B + u[SB:], u[B0:SB]])
    return P, qe, Ae, le, ue


def _csc(Pf, A):
    return sp.csc_matrix(np.triu(Pf)), sp.csc_matrix(A)


def _osqp_polished(Pf, q, A, l, u):
    s = osqp.OSQP()
    s.setup(sp.csc_matrix(np.triu(Pf)), q, sp.csc_matrix(A), l, u, verbose=False, eps_abs=1e-12, eps_rel=1e-12,
            polishing=True, max_iter=200000)  # fmt: skip
    r = s.solve(raise_error=False)  # the status is asserted below
    assert r.info.status_val == 1 and r.info.status_polish == 1
    return r.x


def test_daqp_backend_solves_the_qp_exactly_on_its_rows():
    Pf, q, A, l, u = _qp()
    b = DaqpBackend(B0, NT)
    b.update(*_pair(Pf, q, A, l, u))
    r = b.solve()
    assert r.info.status_val == 1 and b.tipqp_status(r) == STATUS["OK"]
    x = r.x
    Ax = A @ x
    assert np.max(np.abs(Ax[:B0] - u[:B0])) < 1e-13  # the equalities: task and coupling rows
    # an active simple bound, rate or s, is met exactly, not to rounding (qp_daqp.c snaps it too)
    qd, s = x[:NQ], x[NQ:]
    at_bound = np.isclose(np.abs(qd), 0.4, rtol=0, atol=1e-9)
    assert at_bound.any() and np.all(np.abs(qd[at_bound]) == 0.4) and np.all(np.abs(qd) <= 0.4)
    at_zero = np.abs(s) <= 1e-9
    assert at_zero.any() and np.all(s[at_zero] == 0.0) and np.all(s <= 0.0)  # an s bound (the TPC) binds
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
    b = DaqpBackend(B0, NT)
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
    b = DaqpBackend(B0, NT)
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


def test_the_tolerance_is_the_runtimes():
    # the reference tightens by the numbers the runtime's DAQP path uses (interface, daqp_glue.c)
    S = 37.5
    assert DaqpBackend(B0, NT).tol(S) == interface.DAQP_TOL_ABS + interface.DAQP_TOL_REL * S
    with pytest.raises(ValueError, match="unknown QP backend 'qpoases'"):
        make_backend("qpoases", {}, B0, NT)


@pytest.mark.parametrize("row", [B0, SB])  # a rate row, an s-bound row
def test_rows_from_b0_on_must_be_the_identity_of_all_variables(row):
    Pf, q, A, l, u = _qp()
    A = A.copy()
    A[row, 0 if row == SB else NQ] = 2.0  # the identity row with an entry off its diagonal
    with pytest.raises(ValueError, match="identity"):
        DaqpBackend(B0, NT).update(*_pair(Pf, q, A, l, u))


@pytest.mark.parametrize("seed", [1, 4])
def test_lambda_zero_solved_in_the_eliminated_form(seed):
    """lambda = 0 (P's s block 0, H singular on s in the diagonal form): DaqpBackend solves the
    eliminated form (s substituted, H = P[qd, qd] positive definite, the TPC as general inequality
    rows), as daqp_glue.c does: no proximal path, 3 iterations (the diagonal form took 6 and 4
    semi-proximal ones), x bit-equal to DAQP on the eliminated QP built by hand, and x = [qd; A_T qd - B_T]
    meets the coupling rows and the s bounds to rounding (measured 6.9e-17, 1.6e-16; max s 0, 1.4e-17)."""
    Pf, q, A, l, u = _qp(seed, lam=0.0)
    b = DaqpBackend(B0, NT)
    b.update(*_pair(Pf, q, A, l, u))
    r = b.solve()
    assert r.info.status_val == 1 and b.eliminated and not b.proximal and r.info.iter == 3
    assert b.H.shape == (NQ, NQ)
    P, qe, Ae, le, ue = _eliminated(Pf, q, A, l, u)
    e = DaqpBackend(NT + NS, NT)
    e.update(*_pair(P, qe, Ae, le, ue))
    ref = e.solve()
    assert ref.info.status_val == 1 and not e.proximal
    assert np.array_equal(r.x[:NQ], ref.x)
    Ax = A @ r.x
    assert np.max(np.abs(Ax[:B0] - u[:B0])) < 1e-15 and np.all(r.x[NQ:] <= 1e-15)
    assert np.min(np.abs(r.x[NQ:])) < 1e-15  # an active TPC row


@pytest.mark.parametrize("seed", [1, 4])
def test_tiny_lambda_proximal_refined(seed):
    """lambda = 1e-14 > 0 stays in the diagonal form, where 2 lambda is below DAQP's zero_tol
    (1e-11 of max H_ii): DAQP's semi-proximal path at eta_prox = DAQP_ETA_PROX, still reachable. Its
    x is the eliminated form's solution to rounding, and meets the coupling and s-bound rows to
    rounding: a short proximal solve (here 6 and 4 iterations) is refined on its active rows as
    qp_daqp.c does; unrefined, seed 4's coupling rows were off by 3.2e-12 (measured)."""
    Pf, q, A, l, u = _qp(seed, lam=1e-14)
    b = DaqpBackend(B0, NT)
    b.update(*_pair(Pf, q, A, l, u))
    r = b.solve()
    assert r.info.status_val == 1 and not b.eliminated and b.proximal and r.info.iter <= 6
    P, qe, Ae, le, ue = _eliminated(Pf, q, A, l, u)
    e = DaqpBackend(NT + NS, NT)
    e.update(*_pair(P, qe, Ae, le, ue))
    ref = e.solve()
    assert ref.info.status_val == 1 and not e.proximal
    assert np.max(np.abs(r.x[:NQ] - ref.x)) < 1e-14  # measured 1.4e-17, 5.6e-17
    Ax = A @ r.x
    assert np.max(np.abs(Ax[:B0] - u[:B0])) < 1e-15 and np.all(r.x[NQ:] <= 0.0)  # measured 6.9e-17, 6.3e-17
    assert np.any(r.x[NQ:] == 0.0)


def test_dependent_task_rows_widened_the_coupling_rows_kept():
    """DAQP refuses task equalities its others imply only beyond primal_tol (-6, the singular
    Jacobian of test_backend_daqp_singular): the re-solve widens the task rows alone, by
    w = row_tol / 2, and the coupling rows stay equalities, met to rounding."""
    J = np.random.default_rng(9).normal(size=(NT, NQ))
    J[1] = J[0]  # two copies of one row: the second depends on the first
    Pf, q, A, l, u = _qp(J=J)
    l[1] = u[1] = l[0] + 1e-11  # implied by row 0 only to 1e-11, beyond DAQP's primal_tol 1e-12
    b = DaqpBackend(B0, NT)
    b.row_tol = 4e-11
    b.update(*_pair(Pf, q, A, l, u))
    first = b._solve_rows(*b._daqp_rows())
    assert first.info.status_val == DAQP_OVERDETERMINED
    r = b.solve()
    assert r.info.status_val == 1 and r.info.iter > first.info.iter
    Ax = A @ r.x
    w = 0.5 * b.row_tol
    # measured: 1.0e-11 and 2.0e-11 + 1.6e-17, the second row at its widened bound to rounding
    assert np.max(np.abs(Ax[:NT] - u[:NT])) <= w + 1e-15
    assert np.max(np.abs(Ax[NT:B0] - u[NT:B0])) < 1e-15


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
    # DAQP warm-started: one active-set iteration in most steps, where lambda > 0 (fig9_relaxed)
    # and at lambda = 0 (binding_reach_tpc: the eliminated form, where the diagonal form's
    # semi-proximal path took a median of 4). OSQP checks termination every 25.
    assert np.median(log_d[:, it]) == 1 and np.median(log_o[:, it]) >= 25
