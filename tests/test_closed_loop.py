"""The compiled planner against the Python reference planner on experiment 2's first 100 steps."""

from tipqp.paths import repo_root
from tipqp.verify.closed_loop import compiled_vs_reference


def test_compiled_matches_reference_on_fig7(omms_sym, omms_runtime_lib):
    results = compiled_vs_reference(repo_root() / "scenarios" / "fig7.toml", omms_runtime_lib, omms_sym, steps=100)
    assert len(results) == 3
    for r in results:
        assert r.samples == 100, r
        assert r.max_error < 1e-6, r
