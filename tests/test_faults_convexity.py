"""Why QP_DUAL_INFEASIBLE cannot occur (docs/reliability.md, section 4), two independent reasons
checked on the generated `qp` function:
1. strictly convex: P = 2 (W + lambda A_T'A_T) with W diagonal and positive (enforced when the
   config is loaded) and lambda >= 0 (the scenario loader; negative lambda: test_faults_extreme.py),
   so P >= 2 min(W) I: OSQP's certificate needs |P dx|_inf < eps_dual_inf |dx|_inf (1e-6), but
   |P dx|_inf >= 2 min(W) |dx|_inf / sqrt(n) = 0.12 |dx|_inf for the OMMS;
2. bounded: the last nq rows of A are the identity with finite l and u (the joint bounds,
   eqs. 31-35, wheels included), so the feasible set is a subset of a box and no direction dx
   with (A dx)_i within eps |dx| of the recession cone of [l, u] exists."""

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


def test_generated_hessian_is_positive_definite_on_random_states(omms_sym, omms_casadi_lib):
    """The compiled `qp` function's P (what OSQP gets) at random states, gravity, loads and
    lambda up to 1e3: symmetric, and its smallest eigenvalue at least 2 min(W) (Weyl: lambda
    A_T'A_T is positive semidefinite), at lambda = 0 exactly 2 diag(W); the joint-bound rows of
    A are the identity with finite bounds."""
    import ctypes

    cfg = omms_sym.cfg
    f = omms_sym.functions["qp"]
    cf = CFunction(ctypes.CDLL(str(omms_casadi_lib)), f)
    assert cf.patterns_equal
    rng = np.random.default_rng(6)
    lo = np.where(np.isfinite(cfg.q_lo), cfg.q_lo, -np.pi)
    hi = np.where(np.isfinite(cfg.q_hi), cfg.q_hi, np.pi)
    W = np.asarray(cfg.W)
    worst = np.inf
    for k in range(200):
        q = rng.uniform(lo, hi)
        qd = rng.uniform(-1, 1, cfg.nq) * np.asarray(cfg.qd_max)
        g = np.array([*rng.uniform(-3, 3, 2), -9.81])
        g *= 9.81 / np.linalg.norm(g)
        load = rng.uniform(0, 2000, len(cfg.loads))
        task = rng.uniform(-1, 1, cfg.ntask)
        lam = 0.0 if k < 20 else 10.0 ** rng.uniform(-3, 3)
        tpc = float(rng.integers(0, 2))
        mu = 0.0 if k < 40 else 10.0 ** rng.uniform(-2, 4)  # the posture term only adds to the diagonal
        kl = 0.0 if k < 40 else 10.0 ** rng.uniform(-2, 2)  # so does the limit weighting (>= 0)
        nz, _, nzA, l, u = cf(q, qd, g, load, task, lam, tpc, cfg.csp.reshape(-1), rng.uniform(lo, hi), mu, kl)
        U = np.array(ca.DM(f.sparsity_out(0), nz).full())
        assert np.all(np.tril(U, -1) == 0.0)  # OSQP's upper-triangular form
        P = U + np.triu(U, 1).T
        A = np.array(ca.DM(f.sparsity_out(2), nzA).full())
        np.testing.assert_array_equal(A[-cfg.nq :], np.eye(cfg.nq))
        assert np.all(np.isfinite(l[-cfg.nq :])) and np.all(np.isfinite(u[-cfg.nq :]))
        assert np.all(u[-cfg.nq :] - l[-cfg.nq :] < 1e3)  # far from OSQP's infinity (1e30)
        if lam == 0.0:
            np.testing.assert_array_equal(P, 2.0 * np.diag(W))
        ev = np.linalg.eigvalsh(P)
        assert np.all(np.isfinite(ev))
        # relative round-off of the eigenvalues of a matrix whose norm grows with lambda
        assert ev[0] >= 2.0 * W.min() - 1e-12 * max(1.0, ev[-1]), (k, lam, ev[0])
        worst = min(worst, ev[0] / (2.0 * W.min()))
    assert worst >= 1.0 - 1e-9
