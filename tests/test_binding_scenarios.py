"""Issue 14: the scenarios where the TPC binds (static: experiment 3's load on the small CSP;
dynamic: a fast loaded reach), each with and without the TPC, and their claims in
docs/experiments.md, asserted on the compiled planner's logs (each run < 1 s)."""

import numpy as np
import pytest
from scipy.optimize import linprog

from tipqp.interface import STATUS, is_solved
from tipqp.paths import repo_root
from tipqp.scenario import claims as cl
from tipqp.scenario import diagnose
from tipqp.scenario import report as rp
from tipqp.scenario.log_view import Run, margin
from tipqp.scenario.run import run_compiled
from tipqp.scenario.scenario import load_scenario

BINDING = ("static_no_tpc", "static_tpc", "reach_no_tpc", "reach_tpc")


@pytest.fixture(scope="module")
def runs(omms_sym, omms_runtime_lib, monkeypatch_module):
    monkeypatch_module.setattr(rp, "EXPERIMENTS", [e for e in rp.EXPERIMENTS if e[0] in BINDING])
    return rp.run_all(repo_root() / "scenarios", omms_sym, omms_runtime_lib)


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


@pytest.fixture(scope="module")
def claims(runs, omms_sym):
    return rp.binding_claims(runs, omms_sym)


def _claim(claims, label, start):
    hits = [c for c in claims if c.experiment == label and c.claim.startswith(start)]
    assert len(hits) == 1, (label, start, [(c.experiment, c.claim) for c in claims])
    return hits[0]


def test_pairs_differ_only_in_the_tpc(runs):
    for off, on in (("static_no_tpc", "static_tpc"), ("reach_no_tpc", "reach_tpc")):
        a, b = runs[off].sc, runs[on].sc
        assert not a.tpc_on and b.tpc_on
        n = min(a.n_steps, b.n_steps)
        assert np.array_equal(a.load[:n], b.load[:n]) and np.array_equal(a.csp, b.csp)
        assert np.array_equal(a.ee_ref_p[:n], b.ee_ref_p[:n]) and np.array_equal(a.lam[:n], b.lam[:n])
        assert a.csp[0] == pytest.approx([0.15, 0.0, -0.06])
    assert runs["static_tpc"].sc.load[:, 0] == pytest.approx(200.0 * runs["static_tpc"].sc.t)


def test_static_without_tpc_crosses_p1_when_the_independent_model_says(runs, claims):
    c = _claim(claims, "static binding, no TPC (own)", "without the TPC")
    assert c.holds, c.measured
    k, t_cross, zmp, edge = cl.zmp_exit(runs["static_no_tpc"])
    assert abs(t_cross - 1.702) < 2e-3  # measured 1.702 s (interpolated between steps 68 and 69)
    assert k == 69 and zmp[0] == pytest.approx(0.15, abs=2e-3)


def test_static_with_tpc_binds_on_p1_for_the_whole_run(runs, claims):
    r = runs["static_tpc"]
    for start in (
        "with the TPC a tip-over row binds",
        "the hands stay on their path",
        "the planner keeps the ZMP inside",
    ):
        c = _claim(claims, "static binding, TPC (own)", start)
        assert c.holds, (start, c.measured)
    act = cl.tpc_active(r.u) & is_solved(r.col("qp_status"))
    first = int(np.flatnonzero(act)[0])
    assert r.t[first] == pytest.approx(1.725)  # the step the no-TPC run first logs the ZMP outside
    assert act.sum() >= 250  # measured 260 of the 331 steps after it
    assert r.completed and r.u.max() <= cl.TOL_U
    # the ZMP sits on the vertex p1: both edges through it are active rows at some step
    assert {0, 2} <= {int(j) for k in np.flatnonzero(act) for j in np.flatnonzero(r.u[k] >= -cl.DELTA)}
    assert np.abs(margin(r.zmp_xy, r.sc.csp)[act]).max() < 1e-9
    err = r.cols_of([f"ee_pos_err_{e.suffix}" for e in r.sc.cfg.end_effectors])
    assert err.max() < 1e-4  # measured 1.15e-5 m
    assert np.abs(r.col("base_x")[-1]) > 0.05  # the base moved under the held hands (0.11 m)


def test_dynamic_without_tpc_is_pushed_out_by_the_braking(runs, claims):
    for start in ("without the TPC", "the acceleration, not the static load"):
        c = _claim(claims, "dynamic binding, no TPC (own)", start)
        assert c.holds, (start, c.measured)
    r = runs["reach_no_tpc"]
    k, t_cross, _, _ = cl.zmp_exit(r)
    assert 5.9 < t_cross < 6.1 and r.completed  # measured 5.989 s; all 280 steps solved
    assert r.col("zmp_x").max() > 0.1505  # measured 0.1511 m


def test_dynamic_with_tpc_binds_where_the_run_without_it_left(runs, claims):
    r, off = runs["reach_tpc"], runs["reach_no_tpc"]
    solved = is_solved(r.col("qp_status"))
    act = cl.tpc_active(r.u) & solved
    assert int(np.flatnonzero(act)[0]) == cl.zmp_exit(off)[0]
    assert r.u[solved].max() <= cl.TOL_U
    c = _claim(claims, "dynamic binding, TPC (own)", "the hands stay on their path")
    assert c.holds, c.measured


def test_dynamic_with_tpc_keeps_the_zmp_inside_to_the_end(runs, claims):
    for start in ("with the TPC a tip-over row binds", "the planner keeps the ZMP inside"):
        c = _claim(claims, "dynamic binding, TPC (own)", start)
        assert c.holds, (start, c.measured)
    r = runs["reach_tpc"]
    st, s = r.col("qp_status").astype(int), r.col("task_scale")
    scaled = st == STATUS["TASK_SCALED"]
    # braking as the reference does would tip: the task is scaled above 1 (ahead of its schedule)
    assert scaled.sum() >= 5 and s[scaled].min() > 1.0 and s[scaled].max() < 1.2  # measured 1.0005-1.074
    assert r.ok_rows >= 270  # measured 272: from there no rate follows the path at any speed
    assert r.no_path_motion and r.u.max() <= 0.0  # the safe command holds the ZMP inside to the end


def _rebuilt_rows(sym, run, k):
    """Step k's A_T, B_T (the coupling rows A_T qd - s = B_T) and rate bounds on qd as generated
    (not tightened), from the log."""
    _, A, l, u = diagnose._step_data(sym, run, k)
    nt, ns, nq = run.sc.cfg.ntask, run.sc.cfg.ns, run.sc.cfg.nq
    b0 = nt + ns
    return A[nt:b0, :nq], l[nt:b0], l[b0 : b0 + nq], u[b0 : b0 + nq]


def _least_max_u(A_T, B_T, lo, hi):
    """min c s.t. A_T x - B_T <= c, lo <= x <= hi (HiGHS): the least max_j u_j any command allows."""
    n, ns = A_T.shape[1], A_T.shape[0]
    res = linprog(
        np.r_[np.zeros(n), 1.0],
        A_ub=np.c_[A_T, -np.ones(ns)],
        b_ub=B_T,
        bounds=list(zip(lo, hi)) + [(None, None)],
        method="highs",
    )
    assert res.status == 0
    return float(res.fun)


def test_no_step_tips_while_a_non_tipping_command_exists(runs, omms_sym):
    """Over the dynamic binding run (fallback steps included) no command has max_j u_j > 0 where an
    LP on the step's rebuilt QP finds a command within the rate bounds with every u_j <= 0."""
    r = runs["reach_tpc"]
    mu = r.u.max(axis=1)
    checked = 0
    for k in range(len(r.log)):
        best = _least_max_u(*_rebuilt_rows(omms_sym, r, k))
        if best < -1e-7:
            assert mu[k] <= 0.0, (k, mu[k], best)
            checked += 1
        else:
            assert mu[k] <= best + 1e-6, (k, mu[k], best)
    assert checked == len(r.log)  # measured: a non-tipping command existed at every step


def test_a_tip_that_cannot_be_avoided_is_minimised(omms_sym, omms_runtime_lib, tmp_path):
    """Experiment 3's hold on the small CSP with the load growing five times faster: from some step no
    rate keeps every u_j <= 0; there the status is TIP_UNAVOIDABLE and max_j u_j is near the LP's least
    one (OSQP's verdicts on the thin feasible sets near the optimum cost some of the bisection's
    resolution: measured within 1.2 % of max(|least|, 1 N m s) over 40 such steps), and where a
    non-tipping command exists no step tips."""
    text = (repo_root() / "scenarios" / "binding_static_tpc.toml").read_text()
    model = repo_root() / "scenarios" / "omms" / "planner.toml"
    text = text.replace('model = "omms/planner.toml"', f'model = "{model}"')
    text = text.replace("rate = 200.0", "rate = 1000.0").replace("duration = 10.0", "duration = 1.5")
    assert "rate = 1000.0" in text and "duration = 1.5" in text
    (tmp_path / "heavy.toml").write_text(text)
    sc = load_scenario(tmp_path / "heavy.toml", fk=omms_sym.fk)
    st, log, cols = run_compiled(sc, omms_runtime_lib)
    r = Run("heavy", sc, int(st), log, cols)
    status, mu = r.col("qp_status").astype(int), r.u.max(axis=1)
    tip = np.flatnonzero(status == STATUS["TIP_UNAVOIDABLE"])
    assert len(log) == sc.n_steps and tip.size >= 5
    for k in range(len(log)):
        best = _least_max_u(*_rebuilt_rows(omms_sym, r, k))
        if status[k] == STATUS["TIP_UNAVOIDABLE"]:
            assert best > -1e-7 and best - 1e-7 <= mu[k] <= best + 0.02 * max(abs(best), 1.0), (k, mu[k], best)
        elif best < -1e-7:
            assert mu[k] <= 0.0, (k, status[k], mu[k], best)


@pytest.mark.parametrize("label", ["static binding, TPC (own)", "dynamic binding, TPC (own)"])
def test_u_is_nonpositive_exactly(claims, label):
    c = _claim(claims, label, "u_j <= 0 exactly")
    assert c.holds, c.measured


def test_claims_agree_with_the_log(runs, claims):
    """The claims' verdicts are recomputed here from the logs, so a wrong criterion shows."""
    for key, label in (("static_tpc", "static binding, TPC (own)"), ("reach_tpc", "dynamic binding, TPC (own)")):
        r = runs[key]
        solved = is_solved(r.col("qp_status"))
        assert _claim(claims, label, "u_j <= 0 exactly").holds == bool(r.u[solved].max() <= 0.0)
        keeps = _claim(claims, label, "the planner keeps the ZMP inside")
        assert keeps.holds == bool((solved.all() or r.no_path_motion) and r.u.max() <= cl.TOL_U)
        if not solved.all():
            k = int(np.flatnonzero(~solved)[0])
            assert f"from step {k} " in keeps.measured


def test_longest_stretch():
    assert cl.longest_stretch(np.array([0, 1, 1, 0, 1, 1, 1, 0], bool)) == (4, 3)
    assert cl.longest_stretch(np.array([1, 1], bool)) == (0, 2)
    assert cl.longest_stretch(np.zeros(3, bool)) == (0, 0)


def test_binding_claim_before_any_row_binds_says_so_without_nan(omms_sym, omms_runtime_lib, monkeypatch):
    """A shortened run (`tipqp report --steps 40`) ends before the TPC binds: the claim fails and
    its measured text says no row was active, with no ZMP-gap figure computed over no steps."""
    monkeypatch.setattr(rp, "EXPERIMENTS", [e for e in rp.EXPERIMENTS if e[0] == "static_tpc"])
    run = rp.run_all(repo_root() / "scenarios", omms_sym, omms_runtime_lib, steps=40)["static_tpc"]
    c = _claim(cl.binding_tpc("static binding, TPC (own)", run), "static binding, TPC (own)", "with the TPC")
    assert not c.holds
    assert "no solved step with a row active" in c.measured and "nan" not in c.measured, c.measured
