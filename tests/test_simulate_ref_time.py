"""The closed loop follows the compiled planner's reference time (issue 14's task scaling; run.c,
scenario/ref_time.py): a step scaled above 1 leaves the reference ahead, a step without a task
row holds it, and the next steps ask for the reference at ref_t's target, not at row k + 1.
binding_reach_tpc's braking scales the task (the hands ahead of their path) and its QP fails from
t = 6.05 s; the safe command that follows leaves the reference behind."""

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")

from tipqp.interface import STATUS  # noqa: E402
from tipqp.paths import repo_root  # noqa: E402
from tipqp.scenario import ref_time  # noqa: E402
from tipqp.sim.drivers import closed_loop  # noqa: E402
from tipqp.sim.simulate import _planner, default_contact, prepare  # noqa: E402

SCENARIO = repo_root() / "scenarios" / "binding_reach_tpc.toml"


class Recorder:
    """The compiled planner, keeping the end-effector references each step was given."""

    def __init__(self, planner):
        self.planner, self.p, self.R, self.ee_p = planner, [], [], []

    def step(self, q, qd_prev, pose, g_C, load, csp, ee_ref_p, ee_ref_R, **kw):
        self.p.append(np.asarray(ee_ref_p, dtype=float).reshape(-1))
        self.R.append(np.asarray(ee_ref_R, dtype=float).reshape(-1))
        r = self.planner.step(q, qd_prev, pose, g_C, load, csp, ee_ref_p, ee_ref_R, **kw)
        self.ee_p.append(r.ee_p.reshape(-1, 3))  # the end-effectors in the world at t_k
        return r


@pytest.fixture(scope="module")
def loop(omms_runtime_lib):
    prep = prepare(SCENARIO, lib=omms_runtime_lib)
    rec = Recorder(_planner(prep))
    res = closed_loop(prep.sc, rec, default_contact(prep.sc))
    return prep.sc, res, rec


def _col(res, name):
    return res.log[:, res.cols.index(name)]


def test_the_closed_loop_scales_the_task(loop):
    sc, res, _ = loop
    st, s = _col(res, "qp_status").astype(int), _col(res, "task_scale")
    scaled = st == STATUS["TASK_SCALED"]
    assert len(res.log) == sc.n_steps
    # the compiled run scales 8 steps by 1.0005-1.074; the closed loop's own states do the same
    assert scaled.sum() >= 5 and s[scaled].min() > 1.0 and s[scaled].max() < 1.2
    assert np.any(s == 0.0)  # steps without a task row: the safe command after the QP fails


def test_ref_t_moves_by_the_part_of_the_stretch_each_command_covers(loop):
    sc, res, _ = loop
    dt, n = sc.cfg.dt, sc.n_steps
    s = _col(res, "task_scale")
    tau = _col(res, "ref_t") / dt
    want = np.empty(n)
    want[0] = 0.0
    for k in range(n - 1):
        want[k + 1] = ref_time.advance(want[k], ref_time.target(want[k], k, n), s[k])
    assert np.max(np.abs(tau - want)) < 1e-9
    late = tau - np.arange(n)
    # ahead after the scaled braking steps (measured 0.0034 steps at t = 6.2 s), on time again once a
    # step meets its task (s = 1), and a step further behind with each safe command after the QP
    # fails (5 steps at the end)
    scaled = s > 1.0
    assert late.max() > 1e-3 and np.all(late[1:][scaled[:-1]] > 0.0)
    assert np.all(np.abs(late[1:][s[:-1] == 1.0]) < 1e-9)
    assert late[-1] <= -4.0


def test_each_step_is_given_the_reference_at_its_target(loop):
    sc, res, rec = loop
    T = ref_time.targets_of_log(_col(res, "ref_t"), sc.cfg.dt, sc.n_steps)
    off_row = np.abs(T - np.arange(1, sc.n_steps + 1)) > 1e-6
    # a reference ahead by less than a step still asks for row k + 1 (the stretch is clamped to
    # [WAIT, CATCH_UP]); more than one step behind (steps 276-279, after the QP fails) asks for
    # tau + CATCH_UP, not row k + 1
    assert list(np.flatnonzero(off_row)) == list(range(sc.n_steps - 4, sc.n_steps))
    assert np.all(T[off_row] == ref_time.CATCH_UP + _col(res, "ref_t")[off_row] / sc.cfg.dt)
    err_p, err_R = 0.0, 0.0
    for k, Tk in enumerate(T):
        p, R = ref_time.ref_at(sc.ee_ref_p, sc.ee_ref_R, float(Tk))
        err_p = max(err_p, np.max(np.abs(rec.p[k] - p.reshape(-1))))
        err_R = max(err_R, np.max(np.abs(rec.R[k] - R.transpose(0, 2, 1).reshape(-1))))
    assert err_p < 1e-12 and err_R < 1e-12
    # the end-effector errors logged are to the reference at ref_t (run.c), not at t_k
    tau = _col(res, "ref_t") / sc.cfg.dt
    names = [f"ee_pos_err_{ee.suffix}" for ee in sc.cfg.end_effectors]
    logged = res.log[:, [res.cols.index(c) for c in names]]
    at_tau = np.array(
        [np.linalg.norm(ref_time.ref_at(sc.ee_ref_p, sc.ee_ref_R, t)[0] - p, axis=1) for t, p in zip(tau, rec.ee_p)]
    )
    at_row = np.array([np.linalg.norm(sc.ee_ref_p[k] - p, axis=1) for k, p in enumerate(rec.ee_p)])
    assert np.max(np.abs(logged - at_tau)) < 1e-12
    # the on-time rows read otherwise at the end (measured 0.12 mm: the quintic is nearly at rest)
    assert np.max(np.abs(logged - at_row)) > 5e-5
