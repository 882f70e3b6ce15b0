"""Why QP_DUAL_INFEASIBLE cannot occur (docs/reliability.md, section 4), two independent reasons
checked on the generated `qp` function in its form x = [qd; s] (s = A_T qd - B_T, the u of eq. 40):
1. strictly convex on the feasible set: P is diagonal, 2 (W + mu dt^2 C + k W w) > 0 on qd (W > 0
   is enforced when the config is loaded, mu, k >= 0) and 2 lambda >= 0 on s, so at lambda = 0 P
   alone is singular; but the coupling rows A_T qd - s = B_T are equalities with -I in the s
   columns, so every feasible direction is [d; A_T d] and the reduced Hessian on their null
   space, [I; A_T]' P [I; A_T] = 2 (W + ...) + 2 lambda A_T'A_T, is >= 2 min(W) (Weyl);
2. bounded: the coupling rows and the rate rows (identity on qd, finite bounds: eqs. 31-35, wheels
   included) have finite l and u and together form the square G = [[A_T, -I], [I, 0]], invertible
   with G^-1 = [[0, I], [-I, A_T]]; so |G dx|_inf >= |dx|_inf / |G^-1|_inf for every dx, and OSQP's
   certificate (those rows of A dx within eps_dual_inf |dx|_inf of 0) cannot be met while that
   factor exceeds eps_dual_inf. Neither reason uses the task rows or the s bounds, which the
   scaled, relaxed and safe-command paths change."""

import shutil

import casadi as ca
import numpy as np
import pytest

from tipqp.errors import TipqpError
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root
from tipqp.verify.c_functions import CFunction

OMMS = repo_root() / "scenarios" / "omms"
W_LINE = "W = [0.25, 0.25, 0.25, 2.0, 1.6, 1.0, 1.0, 0.8, 0.75, 0.5, 2.0, 1.6, 1.0, 1.0, 0.8, 0.7, 0.5]"


@pytest.mark.parametrize("bad, expected", [("0.0", "> 0"), ("-0.25", "> 0"), ("nan", "finite")])
def test_config_refuses_a_weight_that_is_not_positive(tmp_path, bad, expected):
    d = tmp_path / "omms"
    shutil.copytree(OMMS, d)
    text = (d / "planner.toml").read_text()
    assert text.count(W_LINE) == 1, "planner.toml's cost.W line changed; update W_LINE"
    (d / "planner.toml").write_text(text.replace(W_LINE, W_LINE.replace("[0.25,", f"[{bad},", 1)))
    with pytest.raises(TipqpError, match=r"cost\.W") as e:
        load_planner_config(d / "planner.toml")
    assert expected in str(e.value)


def _null_space_curvature(P, C):
    """Smallest eigenvalue of Z'PZ, Z an orthonormal basis of C's null space (from its SVD):
    the QP's curvature along the directions its equality rows C leave free."""
    _, sv, Vt = np.linalg.svd(C)
    Z = Vt[int(np.sum(sv > 1e-12 * sv[0])) :].T
    return np.linalg.eigvalsh(Z.T @ P @ Z)[0]


def test_generated_qp_is_strictly_convex_and_bounded_on_random_states(omms_sym, omms_casadi_lib):
    """The compiled `qp` function's data (what OSQP and DAQP get) at random states, gravity, loads,
    lambda 0 and up to 1e3, posture and limit weights: the layout of docs/model.md "The QP as
    generated", the coupling rows equal to the monitor's u = A_T qd - B_T, the reduced Hessian
    >= 2 min(W) and the coupling plus rate rows invertible with a factor far above OSQP's
    eps_dual_inf. A copy with the coupling rows' s columns cleared (s no longer pinned) loses
    both: zero curvature along s at lambda = 0 and a singular G."""
    import ctypes

    cfg = omms_sym.cfg
    f, monitor = omms_sym.functions["qp"], omms_sym.functions["monitor"]
    cf = CFunction(ctypes.CDLL(str(omms_casadi_lib)), f)
    assert cf.patterns_equal
    nq, ns, nt = cfg.nq, cfg.ns, cfg.ntask
    n, b0, sb = nq + ns, nt + ns, nt + ns + nq  # rows: task, coupling [nt, b0), rate [b0, sb), s bounds
    assert (f.size1_out("A"), f.size2_out("A")) == (sb + ns, n)
    rng = np.random.default_rng(6)
    lo = np.where(np.isfinite(cfg.q_lo), cfg.q_lo, -np.pi)
    hi = np.where(np.isfinite(cfg.q_hi), cfg.q_hi, np.pi)
    W = np.asarray(cfg.W)
    eps_dual_inf = 1e-5  # OSQP's "inaccurate" threshold, 10x the manifest's 1e-6
    worst_red, worst_orth, worst_G, broken_curv, broken_sv = np.inf, np.inf, np.inf, 0.0, 0.0
    for k in range(200):
        q = rng.uniform(lo, hi)
        qd = rng.uniform(-1, 1, nq) * np.asarray(cfg.qd_max)
        g = np.array([*rng.uniform(-3, 3, 2), -9.81])
        g *= 9.81 / np.linalg.norm(g)
        load = rng.uniform(0, 2000, len(cfg.loads))
        task = rng.uniform(-1, 1, cfg.ntask)
        lam = 0.0 if k < 20 else 10.0 ** rng.uniform(-3, 3)
        tpc = float(rng.integers(0, 2))
        mu = 0.0 if k < 40 else 10.0 ** rng.uniform(-2, 4)  # the posture term only adds to the qd diagonal
        kl = 0.0 if k < 40 else 10.0 ** rng.uniform(-2, 2)  # so does the limit weighting (>= 0)
        nz, _, nzA, l, u = cf(q, qd, g, load, task, lam, tpc, cfg.csp.reshape(-1), rng.uniform(lo, hi), mu, kl)
        U = np.array(ca.DM(f.sparsity_out(0), nz).full())
        assert np.all(np.tril(U, -1) == 0.0)  # OSQP's upper-triangular form
        P = U + np.triu(U, 1).T
        A = np.array(ca.DM(f.sparsity_out(2), nzA).full())
        d = np.diag(P)
        # P's values are diagonal (its pattern's off-diagonal room for J'J holds zeros)
        np.testing.assert_array_equal(P, np.diag(d))
        assert np.all(d[:nq] >= 2.0 * W) and np.all(d[nq:] == 2.0 * lam)
        if mu == 0.0 and kl == 0.0:
            np.testing.assert_array_equal(d[:nq], 2.0 * W)
        if lam == 0.0:
            assert np.linalg.eigvalsh(P)[0] == 0.0  # P alone is singular: the argument needs the rows

        # coupling rows: A_T qd - s = B_T, equalities, s = the monitor's u at any rate
        C, A_Tq = A[nt:b0], A[nt:b0, :nq]
        np.testing.assert_array_equal(C[:, nq:], -np.eye(ns))
        np.testing.assert_array_equal(A[:nt, nq:], 0.0)  # the task acts on qd only
        assert np.all(l[nt:b0] == u[nt:b0]) and np.all(np.isfinite(l[nt:b0]))
        for v in (np.zeros(nq), rng.uniform(-1, 1, nq)):
            u_mon = np.array(monitor(q, qd, v, g, load, cfg.csp.ravel())[0]).ravel()
            np.testing.assert_allclose(A_Tq @ v - l[nt:b0], u_mon, rtol=1e-12, atol=1e-9 * np.abs(u_mon).max())
        # rate rows: identity on qd with finite bounds; s-bound rows: identity on s, the TPC
        np.testing.assert_array_equal(A[b0:], np.eye(n))
        assert np.all(np.isfinite(l[b0:sb])) and np.all(np.isfinite(u[b0:sb]))
        assert np.all(u[b0:sb] - l[b0:sb] < 1e3)  # far from OSQP's infinity (1e30)
        assert np.all(l[sb:] == -1e30) and np.all(u[sb:] == (0.0 if tpc else 1e30))

        # 1. the reduced Hessian on the coupling rows' null space, in qd coordinates (Z = [I; A_T])
        Z = np.vstack([np.eye(nq), A_Tq])
        assert np.all(C @ Z == 0.0)
        ev = np.linalg.eigvalsh(Z.T @ P @ Z)
        # relative round-off of the eigenvalues of a matrix whose norm grows with lambda
        assert ev[0] >= 2.0 * W.min() - 1e-12 * max(1.0, ev[-1]), (k, lam, ev[0])
        worst_red = min(worst_red, ev[0] / (2.0 * W.min()))
        # the same on an orthonormal basis: >= 2 min(W) / (1 + |A_T|_2^2) (|[d; A_T d]|^2 <= that)
        curv = _null_space_curvature(P, C)
        floor = 2.0 * W.min() / (1.0 + np.linalg.norm(A_Tq, 2) ** 2)
        assert curv >= floor * (1.0 - 1e-9), (k, curv, floor)
        worst_orth = min(worst_orth, curv)
        # 2. bounded: the finite rows G = coupling + rate rows, |G dx|_inf >= |dx|_inf / |G^-1|_inf
        G = A[nt:sb]
        Ginv = np.linalg.inv(G)
        np.testing.assert_allclose(Ginv, np.block([[np.zeros((nq, ns)), np.eye(nq)], [-np.eye(ns), A_Tq]]), atol=1e-9)
        factor = 1.0 / np.abs(Ginv).sum(axis=1).max()
        worst_G = min(worst_G, factor)

        if lam == 0.0:
            # the premises are not vacuous: with s unpinned both arguments fail
            broken = C.copy()
            broken[:, nq:] = 0.0
            broken_curv = max(broken_curv, abs(_null_space_curvature(P, broken)))
            broken_sv = max(broken_sv, np.linalg.svd(np.vstack([broken, A[b0:sb]]), compute_uv=False)[-1])
    # measured: reduced Hessian >= 2 min(W) (1 - 1.8e-11: eigenvalue round-off at lambda near 1e3),
    # orthonormal curvature >= 0.0192, 1/|G^-1|_inf >= 0.0530 (|A_T| row sums <= 17.9): 5e3 times
    # eps_dual_inf; the broken copy: curvature and smallest singular value both 0.0
    assert worst_red >= 1.0 - 1e-9 and worst_orth > 0.0
    assert worst_G > 1e3 * eps_dual_inf, worst_G
    assert broken_curv < 1e-12 and broken_sv < 1e-12, (broken_curv, broken_sv)
