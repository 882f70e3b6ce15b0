"""A step load in the MuJoCo replay (scenarios/hands_waypoints.toml: the left hand picks up 40 N
at t = 2 s): the simulator applies the law's step at its time, the soft contacts take it up
within a few time constants, and the rows in that window are left out of the CoP vs ZMP
comparison (counted in the summary) rather than compared with a rigid-body ZMP that has no lag."""

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")

from tipqp.paths import repo_root  # noqa: E402
from tipqp.sim.claims import COP_ZMP_MM  # noqa: E402
from tipqp.sim.drivers import _load_fn  # noqa: E402
from tipqp.sim.outputs import LAG_TIME_CONSTANTS  # noqa: E402
from tipqp.sim.simulate import prepare, run  # noqa: E402

SCENARIO = repo_root() / "scenarios" / "hands_waypoints.toml"
STEPS = 88  # 2.2 s: the step at row 80 and seven rows after it
STEP_T = 2.0


@pytest.fixture(scope="module")
def replay():
    return run(prepare(SCENARIO, STEPS))


def test_the_step_is_applied_at_its_time():
    loads = _load_fn(prepare(SCENARIO, STEPS).sc, 1.0)
    left_before, left_at = loads([STEP_T - 1e-4, STEP_T])[:, 0]
    # not ramped over the step before it (20 N halfway, as interpolating the rows would give)
    assert left_before == 0.0 and left_at == 40.0


def test_the_rows_after_the_step_are_left_out_and_counted(replay):
    s, r = replay["summary"], replay["rows"]
    tau = s["contact_time_constant_s"]
    assert s["load_steps_t"] == [STEP_T] and s["lag_window_s"] == pytest.approx(LAG_TIME_CONSTANTS * tau)
    # the replay samples rows every 25 ms: one row (the step's own) falls in the 20 ms window
    assert s["rows"] == s["rows_standing"] == STEPS and s["rows_after_load_step"] == 1
    assert s["rows_compared"] == STEPS - 1
    k = int(np.argmin(abs(r["t"] - STEP_T)))
    assert not r["compared"][k] and r["compared"][k + 1]
    # at the step the contacts have not taken it up: the CoP is over 10 tolerances off ...
    assert r["err"][k] * 1e3 > 10 * COP_ZMP_MM
    # ... and it is the lag: 6 ms (3 time constants) later the CoP is within the tolerance of the
    # row's ZMP, and every compared row is
    tr = replay["trace"]
    i = int(np.argmin(abs(tr["t"] - (STEP_T + 3 * tau))))
    assert np.linalg.norm(tr["cop"][i] - r["zmp"][k]) * 1e3 < COP_ZMP_MM
    assert s["max_cop_zmp_mm"] < COP_ZMP_MM and s["max_cop_zmp_mm"] == pytest.approx(
        r["err"][r["compared"]].max() * 1e3
    )
