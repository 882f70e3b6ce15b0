"""Experiment 2 (paper fig. 7) with the compiled planner: the safety and task claims of issue 2."""

import numpy as np
import pytest

from tipqp.paths import repo_root
from tipqp.scenario.run import run_compiled
from tipqp.scenario.scenario import load_scenario


@pytest.fixture(scope="module")
def fig7_log(omms_sym, omms_runtime_lib):
    sc = load_scenario(repo_root() / "scenarios" / "fig7.toml", fk=omms_sym.fk)
    status, log, cols = run_compiled(sc, omms_runtime_lib)
    return sc, status, log, {c: i for i, c in enumerate(cols)}


def test_runs_every_step(fig7_log):
    sc, status, log, c = fig7_log
    assert status == 0
    assert len(log) == sc.n_steps == 400
    assert np.all(log[:, c["qp_status"]] == 0)


def test_tipover_constraint_holds_at_every_step(fig7_log):
    sc, _, log, c = fig7_log
    u = log[:, [c[f"u_{i + 1}"] for i in range(sc.cfg.ns)]]
    assert u.max() <= 1e-6


def test_end_effectors_track_within_a_millimetre(fig7_log):
    _, _, log, c = fig7_log
    assert log[:, c["ee_pos_err_l"]].max() < 1e-3
    assert log[:, c["ee_pos_err_r"]].max() < 1e-3
    assert log[:, c["ee_rot_err_l"]].max() < 1e-3
    assert log[:, c["ee_rot_err_r"]].max() < 1e-3


def test_task_is_reached(fig7_log, omms_sym):
    """The end-effectors end on the plane x = 2 of the world frame (the base carried them there)."""
    sc, _, log, c = fig7_log
    assert sc.ee_ref_p[-1][:, 0] == pytest.approx([2.0, 2.0])
    assert log[-1, c["base_x"]] > 1.5
    assert log[-1, c["ee_pos_err_l"]] < 1e-3


def test_joint_rate_limits_hold(fig7_log):
    sc, _, log, c = fig7_log
    cfg = sc.cfg
    qd = log[:, [c[f"qd_{s}"] for s in cfg.suffixes]]
    assert np.all(np.abs(qd) <= cfg.beta * cfg.qd_max + 1e-7)
    acc = np.diff(np.vstack([np.zeros(cfg.nq), qd]), axis=0) / cfg.dt
    assert np.all(np.abs(acc) <= cfg.gamma * cfg.qdd_max + 1e-5)
