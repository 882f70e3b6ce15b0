"""The reference planner on the diagonal QP form (quantities.qp_data: x = [qd; s], rows [task;
coupling; rate bounds; s bounds]): the tightening of the contract, the safe command on the s bounds,
the relaxed task's room in P's pattern, and QPLayout's violations that read u from qd. One OMMS
step of binding_static_tpc (the TPC on, lambda = 0) rebuilt from the symbolic functions."""

import json

import numpy as np
import osqp
import pytest
import scipy.sparse as sp

from tipqp import interface
from tipqp.paths import repo_root
from tipqp.runtime_build import generated_dir
from tipqp.scenario.qp_layout import QPLayout
from tipqp.scenario.reference_planner import ReferencePlanner, casadi_to_csc, qp_at_step
from tipqp.scenario.scenario import load_scenario

INF = 1e30


@pytest.fixture(scope="module")
def step(omms_sym):
    """binding_static_tpc's first step: (scenario, planner on DAQP, P, qlin, A, l, u as generated)."""
    sc = load_scenario(repo_root() / "scenarios" / "binding_static_tpc.toml", fk=omms_sym.fk)
    man = json.loads((generated_dir(omms_sym.cfg) / "manifest.json").read_text())
    ref = ReferencePlanner(omms_sym.functions, sc.cfg, man["qp"]["osqp"]["settings"], backend="daqp")
    task = ref.task_twist(sc.q0, sc.base0, sc.ee_ref_p[1], sc.ee_ref_R[1], sc.task_gain)
    data = qp_at_step(omms_sym.functions["qp"], sc, 0, sc.q0, np.zeros(sc.cfg.nq), task, sc.csp.reshape(-1))
    return sc, ref, data


def test_layout_matches_the_generated_qp(step):
    sc, ref, (P, qlin, A, l, u) = step
    L = ref.layout
    Ad, l, u = casadi_to_csc(A).toarray(), np.array(l).ravel(), np.array(u).ravel()
    assert Ad.shape == (L.m, L.n) == (sc.cfg.ntask + 2 * sc.cfg.ns + sc.cfg.nq, sc.cfg.nq + sc.cfg.ns)
    assert np.array_equal(Ad[L.b0 :], np.eye(L.n))  # the identity of all n from b0 on
    assert np.array_equal(Ad[L.couple, L.s], -np.eye(L.ns)) and not Ad[L.task, L.s].any()
    assert np.array_equal(l[L.couple], u[L.couple])  # coupling rows: equalities at B_T
    assert np.all(u[L.sbound] == 0.0) and np.all(l[L.sbound] == -INF)  # the TPC on: s <= 0
    assert not np.array(qlin).ravel()[L.s].any()


def test_tightened_by_the_contract(step):
    """tol = tol_abs + tol_rel S, S = max(max_r sum_c<nq |A_rc| xmax_c, max_j |B_T_j|): the rate
    rows move in by 2 tol, the set s bounds down by 3 tol, task and coupling rows stay, row_tol = tol."""
    _sc, ref, (_P, _q, A, l, u) = step
    L = ref.layout
    Ad, l, u = casadi_to_csc(A).toarray(), np.array(l).ravel(), np.array(u).ravel()
    lt, ut = ref.tightened(A, l, u)
    xmax = np.maximum(np.abs(l[L.rate]), np.abs(u[L.rate]))
    S = max(np.max(np.abs(Ad[:, : L.nq]) @ xmax), np.max(np.abs(l[L.couple])))
    tol = interface.DAQP_TOL_ABS + interface.DAQP_TOL_REL * S
    assert ref.row_tol == pytest.approx(tol, rel=1e-12) and ref.solver.row_tol == ref.row_tol
    wide = u[L.rate] - l[L.rate] > 4 * tol
    assert wide.all()  # no joint at a range limit here: every rate row moves by 2 tol
    np.testing.assert_allclose(lt[L.rate], l[L.rate] + 2 * tol, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ut[L.rate], u[L.rate] - 2 * tol, rtol=0, atol=1e-15)
    assert np.all(ut[L.sbound] == -3 * ref.row_tol) and np.all(lt[L.sbound] == -INF)
    for rows in (L.task, L.couple):
        assert np.array_equal(lt[rows], l[rows]) and np.array_equal(ut[rows], u[rows])
    # the TPC off: the s bounds are absent and stay so
    off = u.copy()
    off[L.sbound] = INF
    assert np.all(ref.tightened(A, l, off)[1][L.sbound] == INF)


def _tightened_csc(ref, data):
    P, _q, A, l, u = data
    lt, ut = ref.tightened(A, np.array(l).ravel(), np.array(u).ravel())
    return casadi_to_csc(P), casadi_to_csc(A), lt, ut


def test_safe_command_keeps_a_brake_that_meets_the_rows(step):
    _sc, ref, data = step
    L = ref.layout
    P, A, l, u = _tightened_csc(ref, data)
    b = 1e3 * np.ones(L.nq)  # clipped into the rate box: the box's upper corner
    box = np.clip(b, l[L.rate], u[L.rate])
    if np.max(L.u_of(A, l, box) - u[L.sbound]) > 0.0:
        b = np.zeros(L.nq)  # rest: u = -B_T, inside the CSP at the first step
        box = np.clip(b, l[L.rate], u[L.rate])
    assert np.max(L.u_of(A, l, box) - u[L.sbound]) <= 0.0
    qd, kind = ref.safe_command(P, A, l, u, b, ref.row_tol)
    assert kind == "safe" and np.array_equal(qd, box)


def test_safe_command_is_the_nearest_rate_that_keeps_the_tpc(step):
    """A brake the TPC forbids: the distance problem (cost on qd only, s fixed by the coupling
    rows) returns the rate nearest to it with u_j <= s_hi_j, the same as that problem with s
    substituted, solved by OSQP polished in qd alone. From rest the rate box is too small for any
    rate to reach u_j = 0, so edge j's s bound is lowered to the middle of u_j's range over the box."""
    _sc, ref, data = step
    L = ref.layout
    P, A, l, u = _tightened_csc(ref, data)
    A_T, B_T = A[L.couple, L.qd].toarray(), l[L.couple]
    j = int(np.argmax(-B_T))  # the edge nearest to binding at rest
    lo, hi = l[L.rate], u[L.rate]
    b = np.where(A_T[j] > 0, hi, lo)  # the box corner that raises u_j most
    u_max, u_min = A_T[j] @ b - B_T[j], A_T[j] @ np.where(A_T[j] > 0, lo, hi) - B_T[j]
    u[L.sb + j] = 0.5 * (u_min + u_max)
    assert np.max(A_T @ b - B_T - u[L.sbound]) > 0.0
    ref.cold()
    qd, kind = ref.safe_command(P, A, l, u, b, ref.row_tol)
    assert kind == "safe"
    s = osqp.OSQP()
    Ae = sp.csc_matrix(np.vstack([A_T, np.eye(L.nq)]))
    s.setup(sp.csc_matrix(2 * np.eye(L.nq)), -2 * b, Ae, np.concatenate([np.full(L.ns, -INF), lo]),
            np.concatenate([B_T + u[L.sbound], hi]), verbose=False, eps_abs=1e-12, eps_rel=1e-12, polishing=True,
            max_iter=200000)  # fmt: skip
    r = s.solve(raise_error=False)  # the status is asserted below
    assert r.info.status_val == 1 and r.info.status_polish == 1
    assert np.max(np.abs(qd - r.x)) < 1e-12  # measured 3.1e-17
    assert np.max(L.u_of(A, l, qd) - u[L.sbound]) <= ref.row_tol  # accepted within row_tol; measured 0 at edge j
    assert np.all(qd >= lo - ref.row_tol) and np.all(qd <= hi + ref.row_tol)


def test_relaxed_task_needs_room_for_JtJ_in_P(step):
    """P's pattern holds triu(struct(J)' struct(J)) on the qd block: the relaxed task fits its
    values. A P with the diagonal alone is refused, naming an entry it lacks."""
    _sc, ref, data = step
    P, qlin, A, l, u = data
    Pc, Ac = casadi_to_csc(P), casadi_to_csc(A)
    ref._check_room(Pc, Ac)  # the generated pattern
    diag = sp.csc_matrix(sp.diags(Pc.diagonal()))
    with pytest.raises(ValueError, match="lacks .* entries of J'J"):
        ref._check_room(diag, Ac)
    # the relaxed QP itself: the same optimum as the penalty built densely and solved by OSQP polished
    L, w = ref.layout, 10.0
    lt, ut = ref.tightened(A, np.array(l).ravel(), np.array(u).ravel())
    task = lt[L.task]
    r = ref.relaxed(P, qlin, A, lt, ut, task, w)
    assert ref.status_of(r) == interface.STATUS["OK"]
    Ad = Ac.toarray()
    J = Ad[L.task]
    Pf = Pc.toarray()
    H = Pf + np.triu(Pf, 1).T + 2 * w * J.T @ J
    keep = np.arange(L.nt, L.m)  # every row but the task's
    s = osqp.OSQP()
    s.setup(sp.csc_matrix(np.triu(H)), np.array(qlin).ravel() - 2 * w * J.T @ task, sp.csc_matrix(Ad[keep]), lt[keep],
            ut[keep], verbose=False, eps_abs=1e-12, eps_rel=1e-12, polishing=True, max_iter=200000)  # fmt: skip
    o = s.solve(raise_error=False)  # the status is asserted below
    assert o.info.status_val == 1 and o.info.status_polish == 1
    assert np.max(np.abs(np.asarray(r.x)[L.qd] - o.x[L.qd])) < 1e-12  # measured 1.9e-17 (DAQP, 6 iterations)


def test_violations_read_u_from_qd():
    """s can meet its bound while the coupling rows' residual puts the command's own u beyond it:
    the TPC excess is the larger of the two."""
    L = QPLayout(nq=2, ns=1, nt=1)
    Z = np.zeros
    A = np.block([[np.array([[1.0, 0.0]]), Z((1, 1))], [np.array([[1.0, 1.0]]), -np.eye(1)], [np.eye(2), Z((2, 1))],
                  [Z((1, 2)), np.eye(1)]])  # fmt: skip
    l = np.array([0.1, 0.5, -1.0, -1.0, -INF])
    u = np.array([0.1, 0.5, 1.0, 1.0, 0.0])
    x = np.array([0.1, 0.4 + 3e-11, -1e-11])  # s = -1e-11 meets s <= 0; u = 0.5 + 3e-11 - 0.5 = 3e-11
    v = L.violations(A, l, u, x)
    assert v["tpc"] == pytest.approx(3e-11, rel=1e-4) and v["coupling"] == pytest.approx(4e-11, rel=1e-4)
    assert v["task_eq"] == 0.0 and v["bounds"] == 0.0
    assert L.violations(A, l, u, L.x_of(A, l, x[L.qd]))["coupling"] == 0.0
