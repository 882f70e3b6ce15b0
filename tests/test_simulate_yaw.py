"""A yawed start (the prototype's 0.7 rad, issue 17): the simulated robot starts turned in the world,
so the base servo, the loads along gravity and the contacts work in a frame that is not C.

* experiment 2 yawed: the reach plane x = 2 m is the world's, so the motion differs from the
  unyawed run; the replayed CoP is still the planner's ZMP within 0.1 mm (the prototype: 0.13 mm);
* experiment 3 yawed: the hands are held, so in C the run is the unyawed one, and so is the CoP.
"""

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")

from tipqp.paths import repo_root  # noqa: E402
from tipqp.sim.claims import COP_ZMP_MM, shifted_mm  # noqa: E402
from tipqp.sim.simulate import prepare, run  # noqa: E402

SCEN = repo_root() / "scenarios"
YAW = 0.7
# experiment 2 yawed: the planner stops at t = 4.03 s (a joint brakes into its limit), the last
# two rows with acceleration jumps the 2 ms contacts lag behind (docs/simulation.md): the 150 rows
# before them
STEPS = {"fig7": 150, "fig8": 60}


def yawed(name, tmp_path):
    src = SCEN / f"{name}.toml"
    text = src.read_text()
    start = "base_pose = [0.0, 0.0, 0.0]"
    assert start in text
    text = text.replace(start, f"base_pose = [0.0, 0.0, {YAW}]")
    text = text.replace('model = "omms/planner.toml"', f'model = "{SCEN / "omms" / "planner.toml"}"')
    out = tmp_path / f"{name}_yawed.toml"
    out.write_text(text)
    return out


@pytest.fixture(scope="module")
def runs(omms_runtime_lib, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("yawed")
    out = {}
    for name, steps in STEPS.items():
        out[name, 0.0] = None if name == "fig7" else run(prepare(SCEN / f"{name}.toml", steps, lib=omms_runtime_lib))
        out[name, YAW] = run(prepare(yawed(name, tmp), steps, lib=omms_runtime_lib))
    return out


@pytest.mark.parametrize("name", list(STEPS))
def test_yawed_start_cop_is_the_planners_zmp(runs, name):
    a = runs[name, YAW]
    s = a["summary"]
    # the robot starts turned: the simulated trunk's yaw is the scenario's
    _, _, _, _, pose = a["result"].sim.trace.arrays(a["result"].sim.support.points)
    assert pose[0, 2] == pytest.approx(YAW, abs=1e-6)
    assert s["rows_compared"] == s["rows"] == STEPS[name] and s["first_unload_t"] is None
    assert s["max_cop_zmp_mm"] < COP_ZMP_MM, s
    assert shifted_mm(a) > 3 * s["max_cop_zmp_mm"]


def test_a_held_task_is_the_same_in_c_whatever_the_yaw(runs):
    plain, turned = runs["fig8", 0.0]["rows"], runs["fig8", YAW]["rows"]
    # the planner is left-invariant (verify check 5); the simulation must be as well
    assert np.abs(plain["zmp"] - turned["zmp"]).max() < 1e-9
    assert np.abs(plain["cop"] - turned["cop"]).max() < 1e-9
    assert np.abs(plain["forces"] - turned["forces"]).max() < 1e-6  # N, of about 300 N per contact
