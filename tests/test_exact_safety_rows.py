"""u <= 0 and the rate bounds hold exactly, not to OSQP's tolerance (issue 14, item 4).

The runtime tightens the tip-over rows and the rate bounds by twice the solver's stopping tolerance
(step.c tighten_rows, mirrored by the reference planner), so a solved step meets the original rows
of the generated QP with no violation at all, also while a tip-over row binds.
"""

import numpy as np
import pytest

from tipqp.generate.manifest import read_manifest
from tipqp.paths import repo_root
from tipqp.runtime_build import generated_dir
from tipqp.scenario.run import run_compiled
from tipqp.scenario.scenario import load_scenario
from tipqp.verify.qp_solutions import check_qp_solutions

SCENARIOS = repo_root() / "scenarios"


@pytest.fixture(scope="module", params=["binding_static_tpc.toml", "fig9_posture.toml"])
def solved_run(request, omms_sym, omms_runtime_lib):
    sc = load_scenario(SCENARIOS / request.param, fk=omms_sym.fk)
    status, log, cols = run_compiled(sc, omms_runtime_lib)
    return request.param, sc, status, log, cols


def test_tip_over_indicators_never_positive(solved_run):
    name, sc, status, log, cols = solved_run
    u = log[:, [cols.index(f"u_{i + 1}") for i in range(sc.cfg.ns)]]
    assert np.all(u <= 0.0), f"{name}: max u_j = {u.max()!r}"
    if name.startswith("binding"):
        # the TPC does bind there: the largest u_j is within 1e-6 N m s of zero
        assert u.max() > -1e-6, u.max()


def test_rebuilt_rows_hold_with_zero_violation(solved_run, omms_sym):
    name, sc, status, log, cols = solved_run
    settings = read_manifest(generated_dir(sc.cfg) / "manifest.json")["qp"]["osqp"]["settings"]
    results = {r.name: r for r in check_qp_solutions(sc, omms_sym, settings, log, cols)}
    tpc = next(r for n, r in results.items() if "TPC rows, max(A_T qd - B_T, 0)" in n)
    bounds = next(r for n, r in results.items() if "joint bounds" in n)
    assert tpc.max_error == 0.0, (name, tpc)
    assert bounds.max_error == 0.0, (name, bounds)
