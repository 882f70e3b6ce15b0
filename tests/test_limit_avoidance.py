"""The limit weighting (docs/model.md M14: Chan and Dubey's weighted least norm in the QP's
cost): its QP data against numpy (the gradient of H by complex-step differentiation, the cap and
the gating as docs/model.md M14 states them), its exact absence at weight 0, the
compiled planner against the reference with it on, the range of weights that keeps the lambda
soak alive, and its input checks."""

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from scenario_files import assert_refused, fig7_plus

from tipqp.generate.manifest import read_manifest
from tipqp.paths import repo_root
from tipqp.runtime.binding import STATUS_NAMES, Planner
from tipqp.runtime_build import generated_dir
from tipqp.scenario.log_view import margin
from tipqp.scenario.reference_planner import ReferencePlanner
from tipqp.scenario.scenario import load_scenario
from tipqp.symbolic.quantities import LIMIT_GRADIENT_CAP, LIMIT_RATE_RAMP

SCEN = repo_root() / "scenarios"
STATUS = {n: i for i, n in enumerate(STATUS_NAMES)}


def _qp(sym, q, qd_prev, k):
    cfg = sym.cfg
    out = sym.functions["qp"](
        q,
        qd_prev,
        [0.0, 0.0, -9.81],
        np.zeros(len(cfg.loads)),
        np.zeros(cfg.ntask),
        0.2,
        1.0,
        cfg.csp.reshape(-1),
        q,
        0.0,
        k,
    )
    return [np.array(ca.densify(x)) for x in out]


def _range_measure(q, lo, hi):
    """docs/model.md M14's H_j: 1 at mid-range, infinite at either limit."""
    return (hi - lo) ** 2 / (4 * (hi - q) * (q - lo))


def _range_gradient(q, lo, hi):
    """dH_j/dq_j by complex-step differentiation of H_j itself: exact to round-off (no difference
    of nearby values), and no hand-derived derivative shared with symbolic/quantities.py."""
    h = 1e-30
    return _range_measure(q + 1j * h, lo, hi).imag / h


def _expected_factors(cfg, q, qd_prev):
    """dH/dq_j of H = sum (hi - lo)^2 / (4 (hi - q)(q - lo)), capped, times the smoothstep ramp in the
    rate up the gradient (0 at rest, 1 from LIMIT_RATE_RAMP on)."""
    w = np.zeros(cfg.nq)
    for j in range(cfg.nq):
        lo, hi = cfg.q_lo[j], cfg.q_hi[j]
        if not (np.isfinite(lo) and np.isfinite(hi)):
            continue
        grad = _range_gradient(q[j], lo, hi)  # the samples stay inside the range: no clamp needed
        x = min(max(np.sign(grad) * qd_prev[j] / LIMIT_RATE_RAMP, 0.0), 1.0)
        w[j] = min(abs(grad), LIMIT_GRADIENT_CAP) * x * x * (3.0 - 2.0 * x)
    return w


def test_qp_data_add_the_weighted_least_norm_factors(omms_sym):
    cfg = omms_sym.cfg
    lo = np.where(np.isfinite(cfg.q_lo), cfg.q_lo, -np.pi)
    hi = np.where(np.isfinite(cfg.q_hi), cfg.q_hi, np.pi)
    rng = np.random.default_rng(11)
    W = np.asarray(cfg.W)
    seen_cap = seen_zero = seen_mid = 0
    for i in range(40):
        # near the limits often: the factor spans 0 ... the cap
        q = rng.uniform(lo, hi) if i % 2 else np.where(rng.random(cfg.nq) < 0.5, lo + 1e-4, hi - 1e-4)
        qd_prev = rng.uniform(-0.5, 0.5, cfg.nq)
        k = 10.0 ** rng.uniform(-1, 2)
        P1, q1, A1, l1, u1 = _qp(omms_sym, q, qd_prev, k)
        P0, q0, A0, l0, u0 = _qp(omms_sym, q, qd_prev, 0.0)
        for a, b in ((q1, q0), (A1, A0), (l1, l0), (u1, u0)):
            np.testing.assert_array_equal(a, b)  # only P changes
        w = _expected_factors(cfg, q, qd_prev)
        # x = [qd; s]: the factors sit on the qd diagonal; the s block (2 lambda) is untouched
        dP = P1 - P0
        assert dP.shape == (cfg.nq + cfg.ns,) * 2
        np.testing.assert_allclose(dP[: cfg.nq, : cfg.nq], np.diag(2 * k * W * w), rtol=1e-12, atol=1e-9)
        assert np.all(dP[cfg.nq :, :] == 0.0) and np.all(dP[:, cfg.nq :] == 0.0)
        assert np.all(w[: len(cfg.wheel_joints)] == 0.0)
        seen_cap += int(np.sum(w == LIMIT_GRADIENT_CAP))
        seen_zero += int(np.sum(w[len(cfg.wheel_joints) :] == 0.0))
        seen_mid += int(np.sum((w > 0) & (w < LIMIT_GRADIENT_CAP)))
    assert seen_cap and seen_zero and seen_mid


def test_a_joint_on_its_limit_gets_the_cap_only_when_pushing_into_it(omms_sym):
    cfg = omms_sym.cfg
    q = np.clip(np.zeros(cfg.nq), cfg.q_lo, cfg.q_hi)
    j = cfg.suffixes.index("l2")  # range [0, 114] deg: q = 0 is its lower limit
    assert q[j] == cfg.q_lo[j] == 0.0
    W = np.asarray(cfg.W)
    base = _qp(omms_sym, q, np.zeros(cfg.nq), 0.0)[0]
    for rate, want in ((-0.1, LIMIT_GRADIENT_CAP), (0.0, 0.0), (0.1, 0.0)):
        qd_prev = np.zeros(cfg.nq)
        qd_prev[j] = rate
        P = _qp(omms_sym, q, qd_prev, 2.0)[0]
        assert np.all(np.isfinite(P))
        assert P[j, j] - base[j, j] == pytest.approx(2 * 2.0 * W[j] * want, rel=1e-12, abs=0)


def test_zero_weight_is_the_papers_qp_bit_for_bit(omms_sym):
    cfg = omms_sym.cfg
    rng = np.random.default_rng(12)
    q = np.clip(rng.uniform(-1, 1, cfg.nq), cfg.q_lo, cfg.q_hi)
    ref = _qp(omms_sym, q, np.zeros(cfg.nq), 0.0)
    for qd_prev in (rng.uniform(-1, 1, cfg.nq), -rng.uniform(-1, 1, cfg.nq)):
        P = _qp(omms_sym, q, qd_prev, 0.0)[0]
        np.testing.assert_array_equal(P, ref[0])  # qd_prev enters P only through the term


@pytest.fixture(scope="module")
def reach(omms_sym):
    """soak/reach_back_lambda.toml with its limit weighting (1) alone: its posture term switched off."""
    sc = load_scenario(SCEN / "soak" / "reach_back_lambda.toml", fk=omms_sym.fk)
    assert sc.limit_weight == 1.0 and sc.posture_weight == 100.0
    return replace(sc, posture_weight=0.0)


def test_compiled_planner_matches_the_reference_with_the_limit_weighting(reach, omms_sym, omms_runtime_lib):
    man = read_manifest(generated_dir(reach.cfg) / "manifest.json")
    st_c, log_c, cols = Planner(omms_runtime_lib).run_scenario(reach, no_timing=True)
    st_r, log_r, cols_r = ReferencePlanner(omms_sym.functions, reach.cfg, man["qp"]["osqp"]["settings"]).run(reach)
    assert st_c == st_r == 0 and len(log_c) == len(log_r) == reach.n_steps
    c = {n: i for i, n in enumerate(cols)}
    qd = [c[f"qd_{s}"] for s in reach.cfg.suffixes]
    us = [c[f"u_{i + 1}"] for i in range(reach.cfg.ns)]
    assert np.max(np.abs(log_c[:, qd] - log_r[:, qd])) < 1e-7
    assert np.max(np.abs(log_c[:, us] - log_r[:, us])) < 1e-7


def _cycle(p, sc, **over):
    s = replace(sc, continue_on_fault=False, **over)
    p.init()
    st, log, cols = p.run_scenario(s, no_timing=True)
    c = {n: i for i, n in enumerate(cols)}
    return st, len(log), margin(log[:, [c["zmp_x"], c["zmp_y"]]], s.csp)


def test_weights_over_three_decades_keep_the_cycle_and_lambdas_effect(reach, omms_runtime_lib):
    """Weight 0 (the paper) stops the return trip at step 464; 0.3 ... 100 complete it with the
    stability term on, and at weight 1 lambda still keeps the ZMP farther from the boundary than
    without it, and farther than the posture term at weight 1000 does (docs/model.md M13, M14)."""
    p = Planner(omms_runtime_lib)
    st, n, _ = _cycle(p, reach, limit_weight=0.0)
    assert st == STATUS["QP_PRIMAL_INFEASIBLE"] and n < reach.n_steps
    for k in (0.3, 1.0, 10.0, 100.0):
        st, n, _ = _cycle(p, reach, limit_weight=k)
        assert st == 0 and n == reach.n_steps, k
    _, _, m_lam = _cycle(p, reach)
    _, _, m_none = _cycle(p, reach, lam=np.zeros_like(reach.lam))
    _, _, m_posture = _cycle(p, reach, limit_weight=0.0, posture_weight=1000.0)
    assert m_lam.mean() > m_none.mean() + 5e-3
    assert m_lam.mean() > m_posture.mean() + 3e-3


def test_step_checks_the_limit_weight(omms_sym, omms_runtime_lib):
    sc = load_scenario(SCEN / "fig7.toml", fk=omms_sym.fk, n_steps=2)
    p = Planner(omms_runtime_lib)
    a = dict(
        q=sc.q0,
        qd_prev=np.zeros(sc.cfg.nq),
        base_pose=sc.base0,
        g_C=sc.g_C,
        load=sc.load[0],
        csp=sc.csp,
        ee_ref_p=sc.ee_ref_p[1].reshape(-1),
        ee_ref_R=sc.ee_ref_R[1].transpose(0, 2, 1).reshape(-1),
    )
    assert p.step(**a, limit_weight=5.0).status == STATUS["OK"]
    assert p.step(**a, limit_weight=-1e-3).status == STATUS["INPUT_RANGE"]
    assert p.step(**a, limit_weight=np.nan).status == STATUS["NONFINITE_INPUT"]


@pytest.mark.parametrize(
    "table, field, expected",
    [
        ("[limit_avoidance]\nweight = -1.0\n", "limit_avoidance.weight", "a number >= 0.0"),
        ("[limit_avoidance]\nweight = inf\n", "limit_avoidance.weight", "a finite number"),
        ("[limit_avoidance]\n", "limit_avoidance.weight", "expected this key to be present"),
        ("[limit_avoidance]\nweight = 1.0\ncap = 10.0\n", "limit_avoidance.cap", "unknown"),
    ],
)
def test_scenario_limit_table_is_validated(table, field, expected, tmp_path, omms_sym):
    assert_refused(fig7_plus(tmp_path, table), omms_sym, field, expected)


def test_sweep_cli_rejects_a_bad_limit_weight(capsys):
    from tipqp.cli import main

    assert main(["sweep", "scenarios/fig7.toml", "--out", "unused", "--limit-weight", "nan"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--limit-weight" in err[0]


def _hold_chunks(p, sc, chunks, stop_below=None):
    """hold_lambda's 1001-step chunks back to back, as the soak driver runs them; returns the
    statuses and the smallest distance (rad) of joints l3/r3 to their limits at each chunk end.
    stop_below: stop after the first chunk whose gap is below it (the chunks after a joint has
    reached its limit only repeat failing steps, each of which now runs the fallback's re-solves)."""
    cfg = sc.cfg
    brake = cfg.brake
    q0, qd0, base0 = sc.q0, None, sc.base0
    statuses, gaps = [], []
    ref_p, ref_R = (
        sc.ee_ref_p.reshape(sc.n_steps + 1, -1),
        sc.ee_ref_R.transpose(0, 1, 3, 2).reshape(sc.n_steps + 1, -1),
    )
    j3 = [cfg.suffixes.index(s) for s in ("l3", "r3")]
    for _ in range(chunks):
        p.init()
        st, log, cols = p.run(
            q0,
            base0,
            sc.g_C,
            sc.csp.reshape(-1),
            sc.lam,
            sc.load,
            ref_p,
            ref_R,
            task_gain=sc.task_gain,
            qd0=qd0,
            joint_suffixes=cfg.suffixes,
            brake=brake,
            continue_on_fault=True,
            no_timing=True,
            posture=sc.q0,
            posture_weight=sc.posture_weight,
            limit_weight=sc.limit_weight,
        )
        c = {n: i for i, n in enumerate(cols)}
        qcols, qdcols = [c[f"q_{s}"] for s in cfg.suffixes], [c[f"qd_{s}"] for s in cfg.suffixes]
        statuses.append(log[:-1, c["qp_status"]])
        q = log[-1, qcols]
        gaps.append(min(min(q[j] - cfg.q_lo[j], cfg.q_hi[j] - q[j]) for j in j3))
        q0, qd0 = q, log[-2, qdcols]
        base0 = log[-1, [c["base_x"], c["base_y"], c["base_yaw"]]]
        if stop_below is not None and gaps[-1] < stop_below:
            break
    return np.concatenate(statuses), np.array(gaps)


def test_the_weighting_is_a_damper_the_held_pose_needs_the_posture_spring_too(omms_sym, omms_runtime_lib):
    """hold_lambda (experiment 4's lambda ramp, end-effectors held): with the limit weighting
    alone, joints 3 still creep onto their limits (within 80 chunks, 80 000 steps); with the
    scenario's posture term added they stay well inside, every step solved."""
    p = Planner(omms_runtime_lib)
    sc = load_scenario(SCEN / "soak" / "hold_lambda.toml", fk=omms_sym.fk)
    _, gaps_alone = _hold_chunks(p, replace(sc, posture_weight=0.0), 80, stop_below=np.radians(0.01))
    assert len(gaps_alone) > 11 and gaps_alone[-1] < np.radians(0.01) and gaps_alone[10] > np.radians(5.0)
    st_both, gaps_both = _hold_chunks(p, sc, 80)
    assert np.all(st_both == 0) and gaps_both.min() > np.radians(5.0)


def test_round_off_in_the_rate_does_not_switch_the_weighting(omms_sym):
    """Issue 14 item 6: a joint resting on its limit has qd_prev = +/-3e-13 of random sign; the
    factor must not jump with that sign (the old switch gave 0 or the cap, 1e3)."""
    cfg = omms_sym.cfg
    q = np.clip(np.zeros(cfg.nq), cfg.q_lo, cfg.q_hi)
    j = cfg.suffixes.index("l2")  # on its lower limit, gradient capped
    diag = []
    for rate in (-3e-13, 3e-13, 0.0, -LIMIT_RATE_RAMP / 2, -LIMIT_RATE_RAMP, -2 * LIMIT_RATE_RAMP):
        qd_prev = np.zeros(cfg.nq)
        qd_prev[j] = rate
        diag.append(_qp(omms_sym, q, qd_prev, 1.0)[0][j, j] - _qp(omms_sym, q, qd_prev, 0.0)[0][j, j])
    full = 2 * cfg.W[j] * LIMIT_GRADIENT_CAP
    assert max(abs(d) for d in diag[:3]) < 1e-12 * full  # smoothstep: ~3 (3e-10)^2 of the full factor
    assert diag[3] == pytest.approx(0.5 * full, rel=1e-12) and diag[4] == diag[5] == pytest.approx(full, rel=1e-12)


@pytest.mark.parametrize("backend", ["daqp", "osqp"])
def test_planners_agree_with_joints_resting_on_a_limit(backend, omms_sym, omms_runtime_lib):
    """scenarios/binding_static_tpc_limits.toml: joints 2 rest on their 0 deg limit while the TPC
    binds; compiled and reference planner agree to 1e-6 on either backend. The rates they rest
    with differ by backend since the QP's form x = [qd; s]: DAQP holds the (tightened) rate bound
    active, a rate of the sign that leaves the limit, where OSQP's (which solves with s substituted)
    are round-off of either sign, the case the ramp exists for (issue 14 item 6; the eliminated
    form gave both signs on DAQP too: this test's premise up to 3326041)."""
    sc = load_scenario(SCEN / "binding_static_tpc_limits.toml", fk=omms_sym.fk)
    assert sc.limit_weight == 1.0 and sc.tpc_on
    man = read_manifest(generated_dir(sc.cfg) / "manifest.json")
    with Planner(omms_runtime_lib) as p:
        p.set_backend(backend)
        st_c, log_c, cols = p.run_scenario(sc, no_timing=True)
    ref = ReferencePlanner(omms_sym.functions, sc.cfg, man["qp"]["osqp"]["settings"], backend=backend)
    st_r, log_r, cols_r = ref.run(sc)
    assert st_c == st_r and cols[: len(cols_r)] == cols_r and len(log_c) == len(log_r) == sc.n_steps
    assert st_c == 0  # every step solved on both (the diagonal form alone scaled 67 steps on OSQP)
    c = {n: i for i, n in enumerate(cols)}
    for s, leaving in (("l2", 1.0), ("r2", -1.0)):  # l2 on its lower limit, r2 on its upper
        j = sc.cfg.suffixes.index(s)
        q, qd = log_c[:, c[f"q_{s}"]], log_c[:, c[f"qd_{s}"]]
        on = (np.abs(q - (sc.cfg.q_lo[j] if s == "l2" else sc.cfg.q_hi[j])) < 1e-6) & (np.abs(qd) < 1e-9)
        if backend == "daqp":
            # measured: 89 steps, |qd| 2.2e-14 ... 2.1e-11 rad/s, every one leaving the limit
            assert on.sum() >= 50 and np.all(leaving * qd[on] > 0.0), s
        else:
            # measured: 88 steps, 84 leaving and 4 entering (l2; r2 the mirror): round-off of either sign
            assert on.sum() >= 50 and np.sum(qd[on] > 0) >= 2 and np.sum(qd[on] < 0) >= 2, s
    for prefix in ("qd_", "u_", "zmp_"):
        idx = [i for i, n in enumerate(cols) if n.startswith(prefix)]
        # measured: qd 2.5e-10 rad/s on DAQP, 9.4e-8 on OSQP
        assert np.max(np.abs(log_c[:, idx] - log_r[:, idx])) < 1e-6, prefix
    u = log_c[:, [c[f"u_{i + 1}"] for i in range(sc.cfg.ns)]]
    assert np.sum(u.max(axis=1) >= -1e-6) >= 200  # the TPC binds here too (264)
