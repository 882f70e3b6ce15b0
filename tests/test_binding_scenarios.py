"""Issue 14: the scenarios where the TPC binds (static: experiment 3's load on the small CSP;
dynamic: a fast loaded reach), each with and without the TPC, and their claims in
docs/experiments.md, asserted on the compiled planner's logs (each run < 1 s)."""

import numpy as np
import pytest

from tipqp.interface import is_solved
from tipqp.paths import repo_root
from tipqp.scenario import claims as cl
from tipqp.scenario import report as rp
from tipqp.scenario.log_view import margin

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


@pytest.mark.xfail(
    strict=True,
    reason="issue 14 item 2 (task scaling): today the hard task and the TPC "
    "cannot both hold 3 steps after the TPC binds (step 243, status 8), the fallback then tips",
)
def test_dynamic_with_tpc_keeps_the_zmp_inside_to_the_end(claims):
    for start in ("with the TPC a tip-over row binds", "the planner keeps the ZMP inside"):
        c = _claim(claims, "dynamic binding, TPC (own)", start)
        assert c.holds, (start, c.measured)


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
        assert keeps.holds == bool(solved.all() and r.u.max() <= cl.TOL_U)
        if not solved.all():
            k = int(np.flatnonzero(~solved)[0])
            assert f"from step {k} " in keeps.measured


def test_longest_stretch():
    assert cl.longest_stretch(np.array([0, 1, 1, 0, 1, 1, 1, 0], bool)) == (4, 3)
    assert cl.longest_stretch(np.array([1, 1], bool)) == (0, 2)
    assert cl.longest_stretch(np.zeros(3, bool)) == (0, 0)
