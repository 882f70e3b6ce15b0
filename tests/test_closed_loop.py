"""The compiled planner against the Python reference planner on experiment 2's first 100 steps,
every QP solution checked without the solver, and the left invariance of the compiled planner."""

from tipqp.paths import repo_root
from tipqp.verify.closed_loop import compiled_vs_reference, left_invariance


def test_compiled_matches_reference_on_fig7(omms_sym, omms_runtime_lib):
    results = compiled_vs_reference(repo_root() / "scenarios" / "fig7.toml", omms_runtime_lib, omms_sym, steps=100)
    assert len(results) == 8
    for r in results:
        assert r.samples == 100, r
        assert r.holds, r
    dev = [r for r in results if "compiled vs reference" in r.name]
    assert len(dev) == 3 and all(r.max_error < 1e-6 for r in dev)
    kkt = next(r for r in results if "KKT" in r.name)
    assert kkt.max_error < 1e-8 and kkt.detail.startswith("0 multipliers of the wrong sign"), kkt


def test_left_invariance_of_the_compiled_planner(omms_sym, omms_runtime_lib):
    r = left_invariance(repo_root() / "scenarios" / "fig7.toml", omms_runtime_lib, omms_sym, steps=60, yaw=-0.7, offset=(-4.0, 2.5))
    assert r.samples == 60 and r.max_error < 1e-8, r


def test_both_planners_fail_at_the_same_step_of_fig9_and_brake(omms_sym, omms_runtime_lib):
    """Experiment 4 becomes infeasible: both planners report it at the same step, same status."""
    import json

    import numpy as np

    from tipqp.runtime_build import generated_dir
    from tipqp.scenario.reference_planner import ReferencePlanner
    from tipqp.scenario.run import run_compiled
    from tipqp.scenario.scenario import load_scenario

    sc = load_scenario(repo_root() / "scenarios" / "fig9.toml", fk=omms_sym.fk)
    st_c, log_c, cols = run_compiled(sc, omms_runtime_lib)
    man = json.loads((generated_dir(omms_sym.cfg) / "manifest.json").read_text())
    st_r, log_r, cols_r = ReferencePlanner(omms_sym.functions, sc.cfg, man["qp"]["osqp"]["settings"]).run(sc)
    assert st_c == st_r == 6
    assert len(log_c) == len(log_r) < sc.n_steps
    c, r = cols.index, cols_r.index
    qd_c = log_c[:, [c(f"qd_{s}") for s in sc.cfg.suffixes]]
    qd_r = log_r[:, [r(f"qd_{s}") for s in sc.cfg.suffixes]]
    assert np.max(np.abs(qd_c - qd_r)) < 1e-6
    # The failing step's command brakes: no rate grows, and each falls by at most gamma*qdd_max*dt.
    prev, last = qd_c[-2], qd_c[-1]
    assert np.all(np.abs(last) <= np.abs(prev) + 1e-15)
    assert np.all(np.abs(prev) - np.abs(last) <= sc.cfg.gamma * sc.cfg.qdd_max * sc.cfg.dt + 1e-12)
