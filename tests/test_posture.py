"""The posture term (docs/model.md M13): its QP data against the formula, its exact absence at
weight 0, the compiled planner against the reference with the term on, its input checks, and
the long runs it exists for (the stability term with lambda > 0 no longer walks the arms onto
their limits)."""

import json
import subprocess
import sys
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from scenario_files import assert_refused, fig7_plus

from tipqp.generate.manifest import read_manifest
from tipqp.paths import repo_root
from tipqp.runtime.binding import STATUS_NAMES, Planner
from tipqp.runtime.scenario_dump import write_scenario_dump
from tipqp.runtime_build import generated_dir
from tipqp.scenario.log_view import margin
from tipqp.scenario.reference_planner import ReferencePlanner
from tipqp.scenario.scenario import load_scenario
from tipqp.symbolic.quantities import posture_scales

ROOT = repo_root()
SCEN = ROOT / "scenarios"
STATUS = {n: i for i, n in enumerate(STATUS_NAMES)}


def _reach(sym, n_steps=None, **over):
    """soak/reach_back_lambda.toml with the posture term (weight 1000) instead of its limit weighting."""
    sc = load_scenario(SCEN / "soak" / "reach_back_lambda.toml", fk=sym.fk, n_steps=n_steps)
    return replace(sc, **{"posture_weight": 1000.0, "limit_weight": 0.0, **over})


def _qp(sym, q, qd_prev, lam, posture, mu, seed=0):
    cfg = sym.cfg
    rng = np.random.default_rng(seed)
    task = rng.uniform(-0.2, 0.2, cfg.ntask)
    out = sym.functions["qp"](
        q, qd_prev, [0.0, 0.0, -9.81], np.zeros(len(cfg.loads)), task, lam, 1.0, cfg.csp.reshape(-1), posture, mu, 0.0
    )
    return [np.array(ca.densify(x)) for x in out]


def _ranges(cfg):
    return np.where(np.isfinite(cfg.q_lo), cfg.q_lo, -np.pi), np.where(np.isfinite(cfg.q_hi), cfg.q_hi, np.pi)


def test_scales_are_inverse_squared_half_ranges_and_zero_for_wheels(omms_cfg):
    c = posture_scales(omms_cfg)
    nw = len(omms_cfg.wheel_joints)
    assert np.all(c[:nw] == 0.0)  # continuous wheels: free
    half = 0.5 * (omms_cfg.q_hi[nw:] - omms_cfg.q_lo[nw:])
    np.testing.assert_allclose(c[nw:], 1.0 / half**2, rtol=1e-15)
    # left joint 1: scaled range [-171, 28.5] deg
    assert c[nw] == pytest.approx(1.0 / np.radians(99.75) ** 2, rel=1e-12)


def test_qp_data_add_exactly_the_posture_cost(omms_sym):
    """1/2 x'P x + qlin'x with the term minus without it = mu sum_j c_j (q_j + dt qd_j - p_j)^2 minus
    its value at qd = 0, for any x = [qd; s]: the generated cost is the documented one."""
    cfg = omms_sym.cfg
    lo, hi = _ranges(cfg)
    rng = np.random.default_rng(3)
    c = posture_scales(cfg)
    for k in range(20):
        q, posture = rng.uniform(lo, hi), rng.uniform(lo, hi)
        qd_prev = rng.uniform(-0.5, 0.5, cfg.nq) * cfg.qd_max
        lam, mu = rng.uniform(0, 0.5), 10.0 ** rng.uniform(-1, 4)
        P1, q1, A1, l1, u1 = _qp(omms_sym, q, qd_prev, lam, posture, mu, k)
        P0, q0, A0, l0, u0 = _qp(omms_sym, q, qd_prev, lam, posture, 0.0, k)
        for a, b in ((A1, A0), (l1, l0), (u1, u0)):  # constraints untouched
            np.testing.assert_array_equal(a, b)
        # x = [qd; s]: the term sits on the qd block only; the s block and the cross terms are
        # left exactly as they were (s's cost is lambda |s|^2 alone)
        nq, n = cfg.nq, cfg.nq + cfg.ns
        dP, dq = P1 - P0, (q1 - q0).ravel()
        assert dP.shape == (n, n) and dq.shape == (n,)
        np.testing.assert_allclose(dP[:nq, :nq], np.diag(2 * mu * cfg.dt**2 * c), rtol=1e-12, atol=1e-12 * mu)
        assert np.all(dP[nq:, :] == 0.0) and np.all(dP[:, nq:] == 0.0) and np.all(dq[nq:] == 0.0)
        np.testing.assert_allclose(dq[:nq], 2 * mu * cfg.dt * c * (q - posture), rtol=1e-12, atol=1e-12 * mu)
        for _ in range(5):
            x = rng.uniform(-1, 1, n)  # any s: the term's value must not depend on it
            got = 0.5 * x @ dP @ x + dq @ x  # dP is diagonal: triu = full
            want = mu * np.sum(c * ((q + cfg.dt * x[:nq] - posture) ** 2 - (q - posture) ** 2))
            assert got == pytest.approx(want, rel=1e-10, abs=1e-10 * mu)


def test_zero_weight_leaves_the_papers_qp_bit_for_bit(omms_sym):
    """At weight 0 the posture values cannot matter: the data are those of eqs. 39-41 exactly."""
    cfg = omms_sym.cfg
    lo, hi = _ranges(cfg)
    rng = np.random.default_rng(4)
    q, qd_prev = rng.uniform(lo, hi), np.zeros(cfg.nq)
    ref = _qp(omms_sym, q, qd_prev, 0.3, q, 0.0)
    for posture in (lo, hi, rng.uniform(lo, hi)):
        for a, b in zip(_qp(omms_sym, q, qd_prev, 0.3, posture, 0.0), ref):
            np.testing.assert_array_equal(a, b)


@pytest.fixture(scope="module")
def one_cycle(omms_sym, omms_runtime_lib):
    """reach_back_lambda.toml (experiment 2's bell, lambda_m = 0.36, out and back) with posture
    weight 1000: one 800-step cycle, compiled and reference."""
    sc = _reach(omms_sym)
    man = read_manifest(generated_dir(sc.cfg) / "manifest.json")
    compiled = Planner(omms_runtime_lib).run_scenario(sc, no_timing=True)
    reference = ReferencePlanner(omms_sym.functions, sc.cfg, man["qp"]["osqp"]["settings"]).run(sc)
    return sc, compiled, reference


def test_compiled_planner_matches_the_reference_with_the_posture_term(one_cycle):
    sc, (st_c, log_c, cols), (st_r, log_r, cols_r) = one_cycle
    assert sc.posture_weight == 1000.0 and sc.posture is None  # target: the initial configuration
    assert st_c == st_r == 0 and cols[: len(cols_r)] == cols_r and len(log_c) == len(log_r) == sc.n_steps
    c = {n: i for i, n in enumerate(cols)}
    qd = [c[f"qd_{s}"] for s in sc.cfg.suffixes]
    assert np.max(np.abs(log_c[:, qd] - log_r[:, qd])) < 1e-7
    us = [c[f"u_{i + 1}"] for i in range(sc.cfg.ns)]
    assert np.max(np.abs(log_c[:, us] - log_r[:, us])) < 1e-7
    assert np.all(log_c[:, c["qp_status"]] == 0)


def test_the_cycle_fails_without_the_posture_term_and_holds_with_it(one_cycle, omms_sym, omms_runtime_lib):
    """Weight 0 (the paper's cost): the stability term drives the shoulders onto their limits and
    the return trip becomes infeasible; with the term the whole cycle solves, the arms end near their
    start, and lambda still moves the ZMP away from the boundary (against lambda = 0, same weight)."""
    sc, (st, log, cols), _ = one_cycle
    p = Planner(omms_runtime_lib)
    c = {n: i for i, n in enumerate(cols)}
    zero = _reach(omms_sym, posture_weight=0.0, continue_on_fault=False)
    st0, log0, _ = p.run_scenario(zero, no_timing=True)
    assert st0 == STATUS["QP_PRIMAL_INFEASIBLE"] and len(log0) < sc.n_steps
    # on the way back; the last steps before the failure slow the hands along their path (issue 14)
    before = log0[:-1, c["qp_status"]]
    assert np.all(np.isin(before, [STATUS["OK"], STATUS["TASK_SCALED"]])) and len(log0) > sc.n_steps // 2
    assert np.all(before[:-10] == STATUS["OK"])
    shoulders = [c["q_l1"], c["q_r1"]]
    assert np.max(np.abs(log0[-1, shoulders])) == pytest.approx(np.radians(28.5), abs=np.radians(1.5))

    qcols = [c[f"q_{s}"] for s in sc.cfg.suffixes]
    arms = slice(len(sc.cfg.wheel_joints), None)
    assert np.max(np.abs(log[-1, qcols][arms] - sc.q0[arms])) < np.radians(1.0)

    no_lambda = _reach(omms_sym)
    no_lambda.lam = np.zeros_like(no_lambda.lam)
    st1, log1, _ = p.run_scenario(no_lambda, no_timing=True)
    assert st1 == 0
    m_lam = margin(log[:, [c["zmp_x"], c["zmp_y"]]], sc.csp)
    m_none = margin(log1[:, [c["zmp_x"], c["zmp_y"]]], sc.csp)
    assert m_lam.mean() > m_none.mean() + 1e-3 and m_lam.min() > m_none.min() + 1e-3
    assert log[:, c["u_norm"]].mean() < log1[:, c["u_norm"]].mean()


def _stats(path):
    return dict(line.split(" ", 1) for line in path.read_text().splitlines())


@pytest.mark.parametrize("name, steps", [("reach_back_lambda", 3 * 800), ("hold_lambda", 10 * 1000)])
@pytest.mark.parametrize("term", ["posture 1000", "both"])
def test_soak_with_the_stability_term_solves_every_step(name, steps, term, omms_sym, omms_runtime_lib, tmp_path):
    """CI-sized versions of the recorded million-step runs (docs/reliability.md, section 6), with
    the posture term alone (weight 1000) or the scenarios' own set-up (limit weighting 1 and
    posture 100): with neither, reach_back_lambda fails at step 464 and hold_lambda at step 8317."""
    sc = load_scenario(SCEN / "soak" / f"{name}.toml", fk=omms_sym.fk)
    assert sc.limit_weight == 1.0 and sc.posture_weight == 100.0
    if term == "posture 1000":
        sc = replace(sc, posture_weight=1000.0, limit_weight=0.0)
    dump = write_scenario_dump(sc, tmp_path / f"{name}.bin")
    driver = omms_runtime_lib.parent / "tipqp_scenario_driver"
    subprocess.run(
        [str(driver), str(dump), "--soak", str(steps), str(tmp_path / "stats.txt"), str(tmp_path / "trace.bin")],
        check=True,
    )
    st = _stats(tmp_path / "stats.txt")
    assert st["status_histogram"] == f"0:{steps}" and int(st["fault_steps"]) == 0
    assert int(st["heap_bytes_in_use_after_first_chunk"]) == int(st["heap_bytes_in_use_at_end"]) > 0
    assert float(st["max_ee_pos_err_m"]) < 1e-4
    subprocess.run(
        [
            sys.executable,
            str(ROOT / "runtime" / "tools" / "soak_drift.py"),
            str(sc.cfg.file),
            str(tmp_path / "trace.bin"),
            str(tmp_path / "stats.txt"),
            "--json",
            str(tmp_path / "d.json"),
        ],
        check=True,
        capture_output=True,
    )
    drift = json.loads((tmp_path / "d.json").read_text())
    assert drift["steps"] == steps and drift["max_position_error_m"] < 1e-12


def _args(sc):
    return dict(
        q=sc.q0,
        qd_prev=np.zeros(sc.cfg.nq),
        base_pose=sc.base0,
        g_C=sc.g_C,
        load=sc.load[0],
        csp=sc.csp,
        ee_ref_p=sc.ee_ref_p[1].reshape(-1),
        ee_ref_R=sc.ee_ref_R[1].transpose(0, 2, 1).reshape(-1),
    )


def test_step_checks_the_posture_inputs(omms_sym, omms_runtime_lib):
    sc = load_scenario(SCEN / "fig7.toml", fk=omms_sym.fk, n_steps=2)
    p = Planner(omms_runtime_lib)
    brake = sc.cfg.gamma * sc.cfg.qdd_max * sc.cfg.dt
    a = _args(sc)
    assert p.step(**a, posture=sc.q0, posture_weight=10.0).status == STATUS["OK"]
    assert p.step(**a, posture=sc.q0, posture_weight=-1.0, brake=brake).status == STATUS["INPUT_RANGE"]
    assert p.step(**a, posture=sc.q0, posture_weight=np.inf, brake=brake).status == STATUS["NONFINITE_INPUT"]
    bad = sc.q0.copy()
    bad[5] = np.nan
    assert p.step(**a, posture=bad, posture_weight=1.0, brake=brake).status == STATUS["NONFINITE_INPUT"]
    assert p.step(**a, posture=None, posture_weight=1.0).status == STATUS["NULL_ARG"]
    # a NaN posture is refused even at weight 0 (a sensor fault is never silently ignored)
    assert p.step(**a, posture=bad, posture_weight=0.0, brake=brake).status == STATUS["NONFINITE_INPUT"]


@pytest.mark.parametrize(
    "table, field, expected",
    [
        ("[posture]\nweight = -1.0\n", "posture.weight", "a number >= 0.0"),
        ("[posture]\nweight = nan\n", "posture.weight", "a finite number"),
        ("[posture]\n", "posture.weight", "expected this key to be present"),
        ("[posture]\nweight = 1.0\ntarget_deg = [0.0, 1.0]\n", "posture.target_deg", "17"),
        (
            "[posture]\nweight = 1.0\ntarget_deg = [0.0, 0.0, 0.0, 90.0, 0.0, 0.0, -90.0, 0.0, 0.0, -45.0, -5.0, 0.0, 0.0, 90.0, 0.0, 0.0, 45.0]\n",
            "posture.target_deg[3]",
            "within its scaled range",
        ),
        ("[posture]\nweight = 1.0\ngain = 2.0\n", "posture.gain", "unknown"),
    ],
)
def test_scenario_posture_table_is_validated(table, field, expected, tmp_path, omms_sym):
    assert_refused(fig7_plus(tmp_path, table), omms_sym, field, expected)


def test_scenario_posture_target_is_read_in_degrees(tmp_path, omms_sym):
    target = [0.0] * 17
    target[3] = 10.0
    sc = load_scenario(fig7_plus(tmp_path, f"[posture]\nweight = 5.0\ntarget_deg = {target}\n"), fk=omms_sym.fk)
    assert sc.posture_weight == 5.0
    np.testing.assert_allclose(sc.posture_target, np.radians(target), rtol=0, atol=0)


def test_sweep_with_the_posture_term_keeps_every_lambda_running(omms_sym, omms_runtime_lib):
    """`tipqp sweep --posture-weight`: over the first 500 steps of reach_back_lambda (past the
    weight-0 failure at step 464) lambda 0.36 stops without the term and completes with it."""
    from tipqp.scenario.sweep import run_sweep

    sc = _reach(omms_sym, n_steps=500)
    free, held = (
        run_sweep(replace(sc, posture_weight=w), omms_runtime_lib, [0.0, 0.36], processes=2) for w in (0.0, 1000.0)
    )
    assert (
        free[0].steps_solved == 500
        and free[1].steps_solved < 500
        and free[1].stop_status == STATUS["QP_PRIMAL_INFEASIBLE"]
    )
    assert held[0].steps_solved == held[1].steps_solved == 500
    assert held[1].u_mean < held[0].u_mean  # lambda still lowers |u| under the term


def test_sweep_cli_rejects_a_bad_posture_weight(capsys):
    from tipqp.cli import main

    assert main(["sweep", "scenarios/fig7.toml", "--out", "unused", "--posture-weight", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--posture-weight" in err[0]
