"""The task-relaxing fallback: where the task equality and the TPC cannot both hold, the
runtime re-solves with the task as a penalty (TIPQP_WARN_TASK_RELAXED), tip-over and joint
limits still hard; without it the same step is infeasible."""

import json

import numpy as np
import pytest

from tipqp.paths import repo_root
from tipqp.runtime_build import generated_dir
from tipqp.scenario.reference_planner import ReferencePlanner
from tipqp.scenario.run import run_compiled
from tipqp.scenario.scenario import load_scenario

RELAXED = 13
SCALED = 15


@pytest.fixture(scope="module")
def relaxed_runs(omms_sym, omms_runtime_lib):
    sc = load_scenario(repo_root() / "scenarios" / "fig9_relaxed.toml", fk=omms_sym.fk)
    hard = load_scenario(repo_root() / "scenarios" / "fig9.toml", fk=omms_sym.fk)
    assert sc.task_relax_weight > 0 and hard.task_relax_weight == 0
    return sc, run_compiled(sc, omms_runtime_lib), run_compiled(hard, omms_runtime_lib)


def test_relaxation_only_where_the_hard_task_is_infeasible(relaxed_runs):
    sc, (st, log, cols), (st_hard, log_hard, _) = relaxed_runs
    status = log[:, cols.index("qp_status")]
    assert st == RELAXED and len(log) == sc.n_steps
    # after a relaxed step the hands return to their path, scaled where all at once is infeasible
    assert set(np.unique(status)) <= {0, RELAXED, SCALED}
    first = int(np.flatnonzero(status == RELAXED)[0])
    # Up to that step both runs are the same; the hard-task run stops there, infeasible.
    assert st_hard == 6 and len(log_hard) == first + 1
    qd = [cols.index(c) for c in cols if c.startswith("qd_")]
    assert np.max(np.abs(log[:first, qd] - log_hard[:first, qd])) < 1e-12
    # The hard task comes back as soon as it is feasible again.
    assert status[-1] == 0 and np.sum(status == RELAXED) < 20


def test_safety_holds_while_relaxed(relaxed_runs):
    sc, (_, log, cols), _ = relaxed_runs
    u = log[:, [cols.index(f"u_{i + 1}") for i in range(sc.cfg.ns)]]
    assert u.max() <= 1e-6
    ee = log[:, [cols.index(f"ee_pos_err_{e.suffix}") for e in sc.cfg.end_effectors]]
    relaxed = log[:, cols.index("qp_status")] == RELAXED
    assert ee[relaxed].max() > 1e-5  # the task really was given up a little ...
    assert ee.max() < 1e-3  # ... and by less than a millimetre
    cfg = sc.cfg
    rates = log[:, [cols.index(f"qd_{s}") for s in cfg.suffixes]]
    assert np.all(np.abs(rates) <= cfg.beta * cfg.qd_max + 1e-7)


def test_compiled_relaxation_matches_reference(relaxed_runs, omms_sym):
    sc, (st, log, cols), _ = relaxed_runs
    man = json.loads((generated_dir(omms_sym.cfg) / "manifest.json").read_text())
    st_r, log_r, cols_r = ReferencePlanner(omms_sym.functions, sc.cfg, man["qp"]["osqp"]["settings"]).run(sc)
    assert st_r == st == RELAXED and len(log_r) == len(log)
    assert np.array_equal(log[:, cols.index("qp_status")], log_r[:, cols_r.index("qp_status")])
    qd = [cols.index(f"qd_{s}") for s in sc.cfg.suffixes]
    qd_r = [cols_r.index(f"qd_{s}") for s in sc.cfg.suffixes]
    assert np.max(np.abs(log[:, qd] - log_r[:, qd_r])) < 1e-6


def test_negative_or_nonfinite_weight_is_rejected(omms_sym, omms_runtime_lib):
    from tipqp.runtime.binding import Planner

    sc = load_scenario(repo_root() / "scenarios" / "fig9_relaxed.toml", fk=omms_sym.fk, n_steps=1)
    p = Planner(omms_runtime_lib)
    p.init()
    args = (
        sc.q0,
        np.zeros(sc.cfg.nq),
        sc.base0,
        sc.g_C,
        sc.load[0],
        sc.csp,
        sc.ee_ref_p[1].ravel(),
        np.asarray(sc.ee_ref_R[1]).transpose(0, 2, 1).ravel(),
    )
    assert p.step(*args, task_relax_weight=-1.0).status == 11
    assert p.step(*args, task_relax_weight=float("nan")).status == 4
    assert p.step(*args, task_relax_weight=1000.0).status == 0
