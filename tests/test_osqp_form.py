"""generate/osqp_form.py: the QP OSQP solves, the diagonal form (x = [qd; s]) with s eliminated.

On OMMS QPs rebuilt from the symbolic functions (lambda = 0 and > 0, the TPC on and off, the
posture and limit terms on): the eliminated QP has the diagonal form's optimum; its data are the
algebraic identities of the substitution s = A_T qd - B_T, checked against a dense computation;
its patterns are the contract's formula over the CasADi sparsity and the generated OSQP
workspace's; OsqpBackend solves it and answers in x = [qd; s], also after a bounds-only update."""

import json

import casadi as ca
import daqp
import numpy as np
import pytest
import scipy.sparse as sp

from tipqp.generate import osqp_form
from tipqp.generate.osqp_code import _c_array
from tipqp.generate.pipeline import nominal_inputs
from tipqp.interface import DAQP_ETA_PROX
from tipqp.paths import repo_root
from tipqp.runtime_build import generated_dir
from tipqp.scenario.qp_backends import DaqpBackend, OsqpBackend
from tipqp.scenario.qp_layout import QPLayout
from tipqp.scenario.reference_planner import ReferencePlanner, casadi_to_csc
from tipqp.scenario.scenario import load_scenario

INF = 1e30
SHIFT = 0.01  # how far the binding states' s bounds lie below the unconstrained optimum's u (N m s)
# (label, scenario, lambda, tpc_on, posture weight, limit weight, joint offset from q0 (rad);
# None: q0 and the scenario's own first task twist, which the TPC limits)
STATES = (
    ("static, lambda 0, TPC binding", "binding_static_tpc", 0.0, 1.0, 0.0, 0.0, None),
    ("static, lambda 0, TPC on", "binding_static_tpc", 0.0, 1.0, 0.0, 0.0, 0.0),
    ("static, lambda 0, TPC off", "binding_static_tpc", 0.0, 0.0, 0.0, 0.0, 0.0),
    ("fig7, lambda 1, TPC on, posture and limits", "fig7", 1.0, 1.0, 2.0, 1.0, 0.05),
    ("reach, lambda 0.3, TPC off, posture", "binding_reach_tpc", 0.3, 0.0, 1.0, 0.0, -0.05),
)


def _qp(sym, name, lam, tpc, posture_weight, limit_weight, offset):
    """The generated qp function's data (P, qlin, A as CSC, l, u) at the scenario's start, moved by
    offset on every joint (clipped into the range), with a task twist J qd0, qd0 a 1% rate along a
    fixed direction, so the QP is feasible; offset None: q0 and the scenario's first task twist."""
    sc = load_scenario(repo_root() / "scenarios" / f"{name}.toml", fk=sym.fk)
    cfg = sc.cfg
    q = np.clip(sc.q0 + (offset or 0.0), cfg.q_lo, cfg.q_hi)
    f = sym.functions["qp"]
    args = dict(
        q=q,
        qd_prev=np.zeros(cfg.nq),
        g_C=sc.g_C,
        load=sc.load[0],
        task_vel=np.zeros(cfg.ntask),
        posture=sc.posture_target,
        csp=sc.csp.reshape(-1),
        posture_weight=posture_weight,
        limit_weight=limit_weight,
    )
    args.update({"lambda": lam, "tpc_on": tpc})
    out = f(**args)
    L = QPLayout.of(cfg)
    A = casadi_to_csc(out["A"])
    l, u = np.array(out["l"]).ravel(), np.array(out["u"]).ravel()
    qd0 = 0.01 * np.minimum(u[L.rate], -l[L.rate]) * np.cos(np.arange(cfg.nq))
    if tpc:  # qd0 keeps the TPC: u = A_T qd0 - B_T < 0
        assert np.all(L.u_of(A, l, qd0) < 0.0)
    args["task_vel"] = A[L.task, L.qd] @ qd0
    if offset is None:
        ref = ReferencePlanner(sym.functions, cfg, {}, backend="daqp")
        args["task_vel"] = ref.task_twist(sc.q0, sc.base0, sc.ee_ref_p[1], sc.ee_ref_R[1], sc.task_gain)
    out = f(**args)
    data = (casadi_to_csc(out["P"]), np.array(out["qlin"]).ravel(), casadi_to_csc(out["A"]))
    l, u = np.array(out["l"]).ravel(), np.array(out["u"]).ravel()
    if offset is None:
        # the first step keeps u <= -1.5 unaided: the s bounds moved below its optimum's largest
        # u_j (as a required margin) make the TPC bind
        b = DaqpBackend(L.b0, L.nt)
        b.update(P=data[0], qlin=data[1], A=data[2], l=l, u=u)
        u[L.sbound] = np.max(L.u_of(data[2], l, b.solve().x[L.qd])) - SHIFT
    return (*data, l, u), L, sc


@pytest.fixture(scope="module", params=STATES, ids=[s[0] for s in STATES])
def state(request, omms_sym):
    return (*_qp(omms_sym, *request.param[1:]), request.param[0])


def _daqp_dense(P, q, A, l, u, eq):
    """min 1/2 x'Px + q'x over l <= A x <= u with DAQP, every row a general row (eq: equalities)."""
    H = (P + sp.triu(P, 1).T).toarray()
    x, _f, flag, _info = daqp.solve(
        H,
        q,
        np.ascontiguousarray(A.toarray()),
        np.minimum(u, INF),
        np.maximum(l, -INF),
        np.where(eq, 5, 0).astype(np.int32),
        eta_prox=DAQP_ETA_PROX,
    )
    assert flag == 1
    return np.asarray(x)


def test_eliminated_optimum_is_the_diagonal_forms(state):
    """The reference's DAQP backend on the diagonal form (its simple bounds, H singular at
    lambda = 0) and DAQP on the eliminated QP (all rows general, a positive definite H) give the
    same x = [qd; s] to 1e-9."""
    (P, qlin, A, l, u), L, _sc, label = state
    b = DaqpBackend(L.b0, L.nt)
    b.update(P=P, qlin=qlin, A=A, l=l, u=u)
    r = b.solve()
    assert r.info.status_val == 1
    Pe, qe, Ae, le, ue = osqp_form.eliminate(P, qlin, A, l, u, L)
    eq = np.zeros(len(le), dtype=bool)
    eq[: L.nt] = True
    qd = _daqp_dense(Pe, qe, Ae, le, ue, eq)
    x = osqp_form.restore_x(qd, A, l, L)
    np.testing.assert_allclose(x, r.x, rtol=0, atol=1e-9)
    if label.endswith("binding"):  # the TPC active at the optimum: u_j = s_hi_j for some edge
        assert np.max(L.u_of(A, l, qd) - u[L.sbound]) > -1e-9
    # the eliminated QP's cost is the diagonal form's at x = [qd; A_T qd - B_T], up to a constant:
    # compare the cost difference between the two optima and a moved point
    Pf = (P + sp.triu(P, 1).T).toarray()
    Pef = (Pe + sp.triu(Pe, 1).T).toarray()
    d = np.sin(np.arange(L.nq))
    y = osqp_form.restore_x(qd + 1e-2 * d, A, l, L)

    def cost_diag(v):
        return 0.5 * v @ Pf @ v + qlin @ v

    def cost_el(w):
        return 0.5 * w @ Pef @ w + qe @ w

    assert cost_diag(y) - cost_diag(x) == pytest.approx(cost_el(qd + 1e-2 * d) - cost_el(qd), rel=1e-9, abs=1e-12)


def test_eliminated_data_are_the_substitution(state):
    """P_el = triu(P_qd + A_T' D A_T), q_el = q_qd + A_T'(q_s - D B_T), A_el = A[:sb, :nq], the
    TPC rows' bounds B_T + the s bounds with +-1e30 absent; against dense numpy."""
    (P, qlin, A, l, u), L, _sc, _label = state
    Pe, qe, Ae, le, ue = osqp_form.eliminate(P, qlin, A, l, u, L)
    Pd, Ad = P.toarray(), A.toarray()
    AT, B_T = Ad[L.couple, L.qd], l[L.couple]
    D = np.diag(Pd)[L.s]
    assert np.array_equal(Pd[L.qd, L.s], 0 * Pd[L.qd, L.s]) and np.array_equal(np.diag(D), Pd[L.s, L.s])
    np.testing.assert_allclose(Pe.toarray(), np.triu(Pd[L.qd, L.qd] + AT.T @ np.diag(D) @ AT), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(qe, qlin[L.qd] + AT.T @ (qlin[L.s] - D * B_T), rtol=1e-14, atol=1e-12)
    assert np.array_equal(Ae.toarray(), Ad[: L.sb, : L.nq])
    t = slice(L.nt, L.b0)  # the TPC rows of the eliminated form
    assert np.array_equal(le[L.task], l[L.task]) and np.array_equal(ue[L.task], u[L.task])
    assert np.array_equal(le[L.nt + L.ns :], l[L.rate]) and np.array_equal(ue[L.nt + L.ns :], u[L.rate])
    assert np.all(le[t] == -INF)  # s has no lower bound: the TPC row none either
    s_hi = u[L.sbound]
    if np.all(s_hi < INF):
        np.testing.assert_allclose(ue[t], B_T + s_hi, rtol=0, atol=0)
    else:
        assert np.all(s_hi == INF) and np.all(ue[t] == INF)  # the TPC off: absent, not B_T + 1e30
    assert osqp_form.bounds(l, u, L)[1].tolist() == ue.tolist()


def _structural(f, name):
    sp_ = f.sparsity_out(name)
    return sp.csc_matrix(
        (np.ones(sp_.nnz()), np.array(sp_.row()), np.array(sp_.colind())), shape=(sp_.size1(), sp_.size2())
    )


def test_patterns_are_the_contracts_and_the_workspaces(omms_sym):
    """P_el's pattern = triu(struct(P_qd) | struct(A_T)' struct(A_T)) and A_el's = struct(A[:sb, :nq])
    over the CasADi function's sparsity (values play no part), at the nominal state (values 0 at
    some structural entries of A, and of P at lambda = 0) and in the OSQP workspace of generated/."""
    cfg = omms_sym.cfg
    L = QPLayout.of(cfg)
    f = omms_sym.functions["qp"]
    Ps, As = _structural(f, "P").toarray() != 0, _structural(f, "A").toarray() != 0
    AT = As[L.couple, L.qd].astype(int)
    want_P = sp.csc_matrix(np.triu(Ps[L.qd, L.qd] | (AT.T @ AT > 0)).astype(float))
    want_A = sp.csc_matrix(As[: L.sb, : L.nq].astype(float))
    for lam in (1.0, 0.0):  # the generated nominal state; at lambda = 0 P_el's A_T'A_T part is 0
        nom = f(**dict(nominal_inputs(cfg), **{"lambda": lam}))
        P, A = casadi_to_csc(nom["P"]), casadi_to_csc(nom["A"])
        Pe, _qe, Ae, _le, _ue = osqp_form.eliminate(
            P, np.array(nom["qlin"]).ravel(), A, np.array(nom["l"]).ravel(), np.array(nom["u"]).ravel(), L
        )
        assert (Ae.data == 0).any() and (lam > 0 or (Pe.data == 0).any())  # explicit zeros kept
        for got, want in ((Pe, want_P), (Ae, want_A)):
            assert got.indptr.tolist() == want.indptr.tolist() and got.indices.tolist() == want.indices.tolist()
    # the generated OSQP workspace holds these patterns (n = nq, m = nt + ns + nq)
    gen = generated_dir(cfg)
    ws = (gen / "osqp" / f"tipqp_{cfg.robot}_workspace.c").read_text()
    pre = f"tipqp_{cfg.robot}_data_"
    for name, want in (("P", want_P), ("A", want_A)):
        assert [int(t) for t in _c_array(ws, f"{pre}{name}_csc_p")] == want.indptr.tolist()
        assert [int(t) for t in _c_array(ws, f"{pre}{name}_csc_i")] == want.indices.tolist()
    man = json.loads((gen / "manifest.json").read_text())["qp"]
    assert man["osqp_form"] == "eliminated"
    assert (man["n"], man["m"]) == (L.n, L.m)  # the qp function's form
    osq = man["osqp"]
    assert (osq["n"], osq["m"], osq["P_nnz"], osq["A_nnz"]) == (L.nq, L.sb, want_P.nnz, want_A.nnz)


def test_refuses_what_is_not_the_diagonal_form(omms_sym):
    """A coupling between qd and s in P, or an s column beyond [0; -I; 0; I], would make the
    substitution wrong: refused."""
    (P, qlin, A, l, u), L, _sc = _qp(omms_sym, *STATES[1][1:])
    Pd = P.toarray()
    Pd[0, L.nq] = 1.0
    with pytest.raises(ValueError, match="off the diagonal in the s columns"):
        osqp_form.eliminate(sp.csc_matrix(Pd), qlin, A, l, u, L)
    Ad = A.toarray()
    Ad[0, L.nq] = 1.0  # a task row with an s entry
    with pytest.raises(ValueError, match="s columns"):
        osqp_form.eliminate(P, qlin, sp.csc_matrix(Ad), l, u, L)
    Ad = A.toarray()
    Ad[L.nt, L.nq] = -2.0  # coupling row scaled: s would be (A_T qd - B_T) / 2
    with pytest.raises(ValueError, match="values other than -1"):
        osqp_form.eliminate(P, qlin, sp.csc_matrix(Ad), l, u, L)


@pytest.mark.parametrize("k", [0, 3], ids=[STATES[0][0], STATES[3][0]])
def test_osqp_backend_answers_in_the_diagonal_form(omms_sym, k):
    """OsqpBackend on the diagonal form: x of length nq + ns with s = A_T qd - B_T exactly, qd at
    DAQP's optimum within OSQP's tolerance; a bounds-only update (a least-tip shift of the s
    bounds, B_T unchanged) gives what a fresh backend gives on the same data, both cold."""
    (P, qlin, A, l, u), L, sc = _qp(omms_sym, *STATES[k][1:])
    man = json.loads((generated_dir(sc.cfg) / "manifest.json").read_text())
    settings = man["qp"]["osqp"]["settings"]
    ref = ReferencePlanner(omms_sym.functions, sc.cfg, settings, backend="osqp")
    assert isinstance(ref.solver, OsqpBackend)
    lt, ut = ref.tightened(ca.DM(A), l, u)  # the planner's tightening takes the function's DM
    ob = ref.solver
    ob.update(P=P, qlin=qlin, A=A, l=lt, u=ut)
    r = ob.solve()
    assert r.info.status_val == 1 and r.x.shape == (L.n,)
    assert np.array_equal(r.x[L.s], A[L.couple, L.qd] @ r.x[L.qd] - lt[L.couple])
    db = DaqpBackend(L.b0, L.nt)
    db.update(P=P, qlin=qlin, A=A, l=lt, u=ut)
    np.testing.assert_allclose(r.x[L.qd], db.solve().x[L.qd], rtol=0, atol=1e-7)
    shifted = ut.copy()
    shifted[L.sbound] += 0.5
    seen = []
    orig = ob.solver.update
    ob.solver.update = lambda **kw: (seen.append(sorted(kw)), orig(**kw))
    ob.update(l=lt, u=shifted)
    assert seen == [["l", "u"]]  # only OSQP's bounds change
    ob.reset()
    r1 = ob.solve()
    fresh = OsqpBackend(settings, L.b0, L.nt)
    fresh.update(P=P, qlin=qlin, A=A, l=lt, u=shifted)
    fresh.reset()
    r2 = fresh.solve()
    assert r1.info.iter == r2.info.iter
    np.testing.assert_allclose(r1.x, r2.x, rtol=0, atol=1e-12)
