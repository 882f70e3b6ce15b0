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
