"""Runtime faults of the compiled OMMS planner (issue 6, parts 3-5): each fault class has its own
status, the command stays finite and within the acceleration limits (the safe command where the QP
failed, the braking fallback where no QP could be formed), the re-planning trigger
fires before the ZMP leaves the CSP, stale libraries are refused, logs are reproducible."""

import numpy as np
import pytest

from tipqp.errors import TipqpError
from tipqp.interface import is_solved
from tipqp.paths import repo_root
from tipqp.runtime.binding import STATUS, Planner, StaleLibraryError
from tipqp.scenario.run import run_compiled, run_scenario
from tipqp.scenario.scenario import load_scenario

SCEN = repo_root() / "scenarios"


@pytest.fixture(scope="module")
def fig7(omms_sym):
    return load_scenario(SCEN / "fig7.toml", fk=omms_sym.fk, n_steps=40)


@pytest.fixture(scope="module")
def overload(omms_sym, omms_runtime_lib):
    sc = load_scenario(SCEN / "overload.toml", fk=omms_sym.fk)
    return sc, *Planner(omms_runtime_lib).run_scenario(sc, no_timing=True)


def _args(sc, k=0):
    return dict(
        q=sc.q0,
        qd_prev=np.zeros(sc.cfg.nq),
        base_pose=sc.base0,
        g_C=sc.g_C,
        load=sc.load[k],
        csp=sc.csp,
        ee_ref_p=sc.ee_ref_p[k + 1].reshape(-1),
        ee_ref_R=sc.ee_ref_R[k + 1].transpose(0, 2, 1).reshape(-1),
    )


def _brake(cfg):
    return cfg.gamma * cfg.qdd_max * cfg.dt


def _assert_brakes(qd, qd_prev, brake):
    """The fallback contract: each rate moved towards zero by at most brake[j], never past it."""
    assert np.all(np.isfinite(qd))
    assert np.all(np.abs(qd) <= np.abs(qd_prev) + 1e-15)
    assert np.all(np.abs(qd - qd_prev) <= brake + 1e-15)
    assert np.all(qd * qd_prev >= 0.0)
    moving = np.abs(qd_prev) > brake
    np.testing.assert_allclose(np.abs(qd[moving]), np.abs(qd_prev[moving]) - brake[moving], rtol=0, atol=1e-15)
    assert np.all(qd[~moving] == 0.0)


FAULTS = {
    "NONFINITE_INPUT": lambda a: {**a, "g_C": [0.0, np.nan, -9.81]},
    "QP_PRIMAL_INFEASIBLE": lambda a: {**a, "ee_ref_p": a["ee_ref_p"] + 1.0},  # 1 m in one step
    "QP_MAX_ITER": lambda a: {**a, "lam": 1e3},  # badly conditioned: OSQP stops at max_iter = 4000
    # OSQP solves with s substituted: 2 lambda A_T'A_T overflows its scaling and it finds P
    # non-convex (status_val 9). (The old
    # fault, g = -1e200, now gives coupling rows l = u = B_T beyond the solvers' 1e30: l > u after
    # clipping, QP_PRIMAL_INFEASIBLE before any solver runs, test_faults_extreme.)
    "QP_OTHER": lambda a: {**a, "lam": 1e50},
    "INPUT_RANGE": lambda a: {**a, "margin_threshold": -1.0},
}


# Where the QP with the task fails, the step first scales the task and then falls back to the safe
# command (TPC and rate rows hard, no task: planner.h); braking as such is left for the faults no
# QP can be formed for. A QP fault's command therefore keeps the acceleration rows (to the rows'
# tightening, 1e-9 here) and u <= 0, instead of being the braking command bit for bit.
QP_FAULTS = {"QP_PRIMAL_INFEASIBLE", "QP_MAX_ITER", "QP_OTHER"}
# the recovery's status where it gives a command: 1 m in one step is scaled to s = 0 (the hands
# held still); lambda = 1e3 stays at max_iter in every probe, so the safe command answers
RECOVERED = {"QP_PRIMAL_INFEASIBLE": STATUS["TASK_SCALED"]}
# OSQP's own failures: provoked on the OSQP backend by name (DAQP, the default, is the subject of
# test_daqp_solves_what_osqp_stops_on below)
OSQP_FAULTS = {"QP_MAX_ITER", "QP_OTHER"}


def _assert_safe(r, qd_prev, brake, moving_within_limits):
    assert np.all(np.isfinite(r.qd)) and r.u.max() <= 0.0
    # rates beyond what the position rows (31) allow at this pose are pulled inside them at once:
    # the rate box, not the acceleration rows alone, bounds the command then
    if moving_within_limits:
        assert np.all(np.abs(r.qd - qd_prev) <= brake + 1e-9)


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_each_fault_has_its_status_and_stays_within_the_acceleration_limits(fault, fig7, omms_runtime_lib):
    p = Planner(omms_runtime_lib)
    if fault in OSQP_FAULTS:
        p.set_backend("osqp")
    brake = _brake(fig7.cfg)
    ok = p.step(**_args(fig7), brake=brake)
    assert ok.status == STATUS["OK"]
    # a robot in motion: the rates of a solved step (this fault's status), and large rates (any
    # fault: the joint bounds may already make the QP infeasible)
    for qd_prev, want in ((ok.qd, RECOVERED.get(fault, STATUS[fault])), (np.linspace(-0.6, 0.6, fig7.cfg.nq), None)):
        args = FAULTS[fault]({**_args(fig7), "qd_prev": qd_prev})
        r = p.step(**args, brake=brake)
        assert r.status == want if want is not None else not is_solved(r.status), r.status_str
        if fault in QP_FAULTS:
            _assert_safe(r, qd_prev, brake, want is not None)
        else:
            _assert_brakes(r.qd, qd_prev, brake)
        assert all(np.all(np.isfinite(getattr(r, k))) for k in ("u", "zmp", "F_S", "V_C", "ee_p", "ee_R"))
    # without a brake vector the documented fallback is an immediate stop (for a QP fault: the
    # safe command nearest to rest, rest itself but for the rows' tightening where a joint sits
    # on a limit of the start pose)
    r = p.step(**FAULTS[fault]({**_args(fig7), "qd_prev": ok.qd}))
    if fault not in RECOVERED:
        assert r.status == STATUS[fault]
        assert np.all(r.qd == 0.0) if fault not in QP_FAULTS else np.all(np.abs(r.qd) <= 1e-8)


def test_daqp_solves_what_osqp_stops_on(fig7, omms_runtime_lib):
    """lambda = 1e3 (OSQP: max_iter in every probe, then the safe command) is an ordinary QP for the
    active set: solved, task met, u <= 0; lambda = 1e50, which OSQP finds non-convex, DAQP's data
    update refuses as infeasible (no iteration), and the step answers with the safe command (u <= 0)."""
    p = Planner(omms_runtime_lib)
    assert p.backend == "daqp"
    brake = _brake(fig7.cfg)
    ok = p.step(**_args(fig7), brake=brake)
    assert ok.status == STATUS["OK"]
    r = p.step(**FAULTS["QP_MAX_ITER"]({**_args(fig7), "qd_prev": ok.qd}), brake=brake)
    assert r.status == STATUS["OK"] and r.task_scale == 1.0 and r.u.max() <= 0.0, r.status_str
    assert 0 < r.qp_iter <= 50, r.qp_iter
    r = p.step(**FAULTS["QP_OTHER"]({**_args(fig7), "qd_prev": ok.qd}), brake=brake)
    assert r.status == STATUS["QP_PRIMAL_INFEASIBLE"], r.status_str
    _assert_safe(r, ok.qd, brake, True)


@pytest.mark.parametrize("exp", [0, 4, 8, 10, 11, 12, 14, 16, 20, 50])
def test_daqp_over_lambda_solves_to_1e10_and_stays_safe_beyond(exp, fig7, omms_runtime_lib):
    """The range of lambda DAQP solves, measured on experiment 2's first state after one solved
    step: up to 1e10 in 1-2 iterations with the task met; beyond, the least-distance transform of
    H = diag(2 W, 2 lambda) is too ill-conditioned (measured: 1e11 and 1e16-1e50 end primal
    infeasible, 1e12-1e14 in the task-scaling search), and whatever the status, the command keeps
    u <= 0 and the acceleration rows."""
    brake = _brake(fig7.cfg)
    with Planner(omms_runtime_lib) as p:
        assert p.backend == "daqp"
        ok = p.step(**_args(fig7), brake=brake)
        r = p.step(**{**_args(fig7), "qd_prev": ok.qd, "lam": 10.0**exp}, brake=brake)
    assert ok.status == STATUS["OK"]
    if exp <= 10:
        assert r.status == STATUS["OK"] and r.task_scale == 1.0 and 0 < r.qp_iter <= 2, r.status_str
    else:
        assert r.status in (STATUS["OK"], STATUS["TASK_SCALED"], STATUS["QP_PRIMAL_INFEASIBLE"]), r.status_str
    _assert_safe(r, ok.qd, brake, True)


def test_fallback_from_nonfinite_rates_uses_the_last_solved_command(fig7, omms_runtime_lib):
    p = Planner(omms_runtime_lib)
    brake = _brake(fig7.cfg)
    first = p.step(**_args(fig7), brake=brake)
    ok = p.step(**{**_args(fig7), "qd_prev": first.qd}, brake=brake)
    assert first.status == ok.status == STATUS["OK"] and np.any(ok.qd != 0.0)
    bad = np.full(fig7.cfg.nq, np.nan)
    r = p.step(**{**_args(fig7), "qd_prev": bad}, brake=brake)
    assert r.status == STATUS["NONFINITE_INPUT"]
    _assert_brakes(r.qd, ok.qd, brake)


def test_repeated_faults_decay_to_rest_in_the_predicted_number_of_steps(fig7, omms_runtime_lib):
    p = Planner(omms_runtime_lib)
    brake = _brake(fig7.cfg)
    qd = np.linspace(-0.6, 0.6, fig7.cfg.nq)
    steps_needed = int(np.max(np.ceil(np.abs(qd) / brake)))
    for k in range(steps_needed + 2):
        r = p.step(**{**_args(fig7), "qd_prev": qd, "g_C": [np.inf, 0, 0]}, brake=brake)
        assert r.status == STATUS["NONFINITE_INPUT"]
        _assert_brakes(r.qd, qd, brake)
        qd = r.qd
        assert np.any(qd != 0.0) == (k < steps_needed - 1)


def test_margin_trigger_fires_before_the_zmp_leaves_the_csp(overload):
    sc, st, log, cols = overload
    c = {n: i for i, n in enumerate(cols)}
    assert cols[-3:] == ["margin", "task_scale", "ref_t"] and cols.index("dual_res") == len(cols) - 4  # appended
    status = log[:, c["qp_status"]].astype(int)
    u = log[:, [c[f"u_{j + 1}"] for j in range(sc.cfg.ns)]]
    np.testing.assert_array_equal(log[:, c["margin"]], -u.max(axis=1))
    # the ZMP (in C) against the CSP's edges, independent of u: outside when beyond any edge line
    zmp = log[:, [c["zmp_x"], c["zmp_y"]]]
    P = sc.csp[:, :2]
    E = np.roll(P, -1, axis=0) - P
    outward = np.stack([E[:, 1], -E[:, 0]], axis=1) / np.linalg.norm(E, axis=1)[:, None]
    dist = np.einsum("kij,ij->ki", zmp[:, None, :] - P[None], outward)  # > 0: beyond edge j
    outside = np.flatnonzero(dist.max(axis=1) > 1e-6)
    low = np.flatnonzero(status == STATUS["MARGIN_LOW"])
    fault = np.flatnonzero((status != 0) & (status != STATUS["MARGIN_LOW"]))
    assert len(outside) and len(low) and len(fault), (len(outside), len(low), len(fault))
    assert st == STATUS["QP_PRIMAL_INFEASIBLE"] and status[fault[0]] == st
    # order on the log: solved with margin -> MARGIN_LOW (still solved) -> QP infeasible -> ZMP out
    assert low[0] < fault[0] <= outside[0], (low[0], fault[0], outside[0])
    assert fault[0] - low[0] >= 3  # at least 75 ms of warning at 40 Hz
    assert np.all(status[: low[0]] == 0) and np.all(log[: low[0], c["margin"]] >= sc.margin_threshold)
    assert np.all(log[low[0] : fault[0], c["margin"]] < sc.margin_threshold)
    # while solved the ZMP is inside (u <= 0 to OSQP's tolerance)
    assert np.all(u[: fault[0]] <= 1e-6)
    # the run went on after the fault (continue_on_fault) with the safe command, then (no rate keeps
    # u <= 0 any more) the least tip-over's, each within the acceleration limits
    assert len(log) == sc.n_steps
    assert np.all(status[fault[0] + 1 :] == STATUS["TIP_UNAVOIDABLE"])
    assert u[fault[0]].max() <= 0.0
    qd = log[:, [c[f"qd_{s}"] for s in sc.cfg.suffixes]]
    brake = _brake(sc.cfg)
    for k in fault:
        assert np.all(np.abs(qd[k] - qd[k - 1]) <= brake + 1e-9), k


def test_margin_trigger_needs_tpc_and_a_positive_threshold(fig7, omms_runtime_lib):
    p = Planner(omms_runtime_lib)
    r = p.step(**_args(fig7), margin_threshold=1e6)
    assert r.status == STATUS["MARGIN_LOW"] and r.margin > 0 and np.all(np.isfinite(r.qd))
    assert np.isclose(r.margin, -r.u.max(), rtol=0, atol=0)
    assert p.step(**_args(fig7), margin_threshold=1e6, tpc_on=False).status == STATUS["OK"]
    assert p.step(**_args(fig7), margin_threshold=0.0).status == STATUS["OK"]


def test_scenario_margin_threshold_is_validated(tmp_path, omms_sym):
    text = (
        (SCEN / "overload.toml")
        .read_text()
        .replace('model = "omms/planner.toml"', f'model = "{SCEN / "omms" / "planner.toml"}"')
    )
    for bad, expected in (("-0.5", "a number >= 0.0"), ("nan", "a finite number"), ('"high"', "a number")):
        p = tmp_path / "s.toml"
        p.write_text(text.replace("margin_threshold = 0.5", f"margin_threshold = {bad}"))
        with pytest.raises(TipqpError, match="scenario.margin_threshold") as e:
            load_scenario(p, fk=omms_sym.fk)
        assert expected in str(e.value)


def test_library_from_other_generated_code_is_refused(fig7, omms_runtime_lib):
    p = Planner(omms_runtime_lib)
    real = p.dims.manifest_hash.decode()
    p.check_hash(real)
    with pytest.raises(StaleLibraryError):
        p.check_hash("0" * 64)
    p.release()  # run_compiled loads its own Planner: one live planner per library
    with pytest.raises(TipqpError, match="tipqp build") as e:
        run_compiled(fig7, omms_runtime_lib, "0" * 64)
    assert "TIPQP_MANIFEST_HASH" in str(e.value) and real[:16] in str(e.value)
    status, log, _ = run_compiled(fig7, omms_runtime_lib, real)
    assert status == 0 and len(log) == 40


def test_two_runs_give_byte_identical_logs_without_timing(tmp_path, omms_runtime_lib):
    logs = []
    for k in (1, 2):
        summary = run_scenario(SCEN / "fig7.toml", tmp_path / f"run{k}", steps=40, no_timing=True)
        assert summary["status"] == "ok" and summary["steps"] == 40
        logs.append((tmp_path / f"run{k}" / "log.csv").read_bytes())
    assert logs[0] == logs[1]
    header = logs[0].splitlines()[0].decode().split(",")
    assert "step_us" in header and header[-3:] == ["margin", "task_scale", "ref_t"]
