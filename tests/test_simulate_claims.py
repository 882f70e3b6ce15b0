"""The physical claims of `tipqp simulate` (docs/simulation.md), asserted on whole runs:

* replay of experiments 1-4: the centre of pressure of the simulated contact forces matches the
  planner's ZMP within 0.1 mm on every row (and a log shifted by one row does not);
* experiment 3's load law on the small CSP without the TPC (scenarios/fig8_small_csp_no_tpc.toml):
  a rear contact unloads within 5 ms of the time the planner's ZMP leaves the CSP.
"""

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")

from tipqp.paths import repo_root  # noqa: E402
from tipqp.sim.simulate import prepare, run  # noqa: E402

SCEN = repo_root() / "scenarios"
EXPERIMENTS = ["fig6", "fig7", "fig8", "fig9"]
COP_ZMP_MM = 0.1
UNLOAD_MS = 5.0


@pytest.fixture(scope="module")
def replays(omms_runtime_lib):
    return {name: run(prepare(SCEN / f"{name}.toml", lib=omms_runtime_lib), "replay") for name in EXPERIMENTS}


@pytest.fixture(scope="module")
def small_csp(omms_runtime_lib):
    return run(prepare(SCEN / "fig8_small_csp_no_tpc.toml", lib=omms_runtime_lib), "replay")


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_replayed_cop_is_the_planners_zmp(replays, name):
    a = replays[name]
    s, rows = a["summary"], a["rows"]
    # every planner row is compared: the robot stands on all contacts throughout
    assert s["rows_compared"] == s["rows"] == len(a["result"].log) and s["first_unload_t"] is None
    assert s["max_cop_zmp_mm"] < COP_ZMP_MM, s
    # sharp: the CoP against the next row's ZMP is off by more than the bound somewhere
    shifted = np.linalg.norm(rows["cop"][:-1] - rows["zmp"][1:], axis=1).max() * 1e3
    assert shifted > 3 * s["max_cop_zmp_mm"], (shifted, s["max_cop_zmp_mm"])


def test_small_csp_overload_unloads_a_rear_contact_when_the_zmp_leaves(small_csp):
    s = small_csp["summary"]
    assert s["zmp_crossing_t"] == pytest.approx(1.7022, abs=1e-3)  # the planner's own prediction
    assert s["first_unloaded_contact"] in (2, 3)  # p2, p3: the rear vertices, opposite p1
    assert abs(s["unload_minus_crossing_ms"]) < UNLOAD_MS, s
    # before the crossing the CoP still is the ZMP; after it the robot tips over the front edge
    assert s["max_cop_zmp_mm"] < COP_ZMP_MM and s["tipped"] and s["max_tilt_deg"] > 10.0
