"""Robustness beyond the paper (docs/simulation.md, "Robustness"): closed loop on the binding
scenario with the trunk's mass centre 2 cm forward of where the planner believes it. Given the
true CSP the robot tips before the TPC even binds; kept 6 mm inside (the margin measured by
`python -m tipqp.sim.robustness scenarios/binding_static_tpc.toml --steps 120`) it stands."""

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")

from tipqp.paths import repo_root  # noqa: E402
from tipqp.sim.contacts import edge_distances  # noqa: E402
from tipqp.sim.robustness import CASES, outcome, shrink  # noqa: E402
from tipqp.sim.simulate import prepare  # noqa: E402

SCENARIO = repo_root() / "scenarios" / "binding_static_tpc.toml"
STEPS = 120
COM = "trunk mass centre 2 cm forward"
NEEDED_MM = 6.0


@pytest.fixture(scope="module")
def prep(omms_runtime_lib):
    return prepare(SCENARIO, STEPS, lib=omms_runtime_lib)


def test_shrink_moves_every_edge_inwards():
    csp = np.array([[0.15, 0.0, -0.06], [-0.147, 0.2546, -0.06], [-0.147, -0.2546, -0.06]])
    s = shrink(csp, 0.004)
    d = edge_distances(s[:, :2], csp)
    # each new vertex lies 4 mm inside both edges through its old vertex
    for i in range(3):
        assert sorted(d[i])[:2] == pytest.approx([0.004, 0.004], abs=1e-12)


@pytest.mark.parametrize("m_mm, expected", [(0.0, "unloads"), (NEEDED_MM / 2, "unloads"), (NEEDED_MM, "loaded")])
def test_mass_centre_error_needs_the_measured_margin(prep, m_mm, expected):
    contact, error = CASES[COM]
    kind, s = outcome(prep, contact, error, m_mm)
    assert kind == expected, s
    if expected == "unloads":
        # the CoP reached the edge before the planner's ZMP did: it believed the robot safe
        assert s["min_zmp_margin_mm"] >= m_mm - 1e-6 or s["first_unload_t"] < 1.725
    else:
        assert s["rows"] == STEPS and s["planner_first_fault_t"] is None and s["min_cop_margin_mm"] > 0.0


@pytest.mark.parametrize("m_mm, expected", [(0.0, "unloads"), (1.0, "loaded")])
def test_a_binding_tpc_needs_a_margin_even_with_the_right_model(prep, m_mm, expected):
    # on the edge the rear contacts carry nothing: the contacts' compliance (the trunk pitches
    # forward by micrometres) and the ZMP's being a step-start prediction unload them
    kind, s = outcome(prep, *CASES["nominal"], m_mm)
    assert kind == expected, s
