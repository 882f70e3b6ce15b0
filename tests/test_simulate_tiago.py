"""`tipqp simulate` on the third shipped robot (tiago_dual: two drive wheels and four casters, a
redundant support): a rear caster lifts as the growing load moves the CoP forward, while the
robot stands on the other five contacts; the CoP is compared with the ZMP past that lift."""

import pytest

pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")

from tipqp.paths import repo_root  # noqa: E402
from tipqp.sim.claims import COP_ZMP_MM  # noqa: E402
from tipqp.sim.simulate import prepare, run  # noqa: E402

SCENARIO = repo_root() / "scenarios" / "tiago_dual_load.toml"
STEPS = 100  # 2.5 s: the caster lifts at t = 1.80 s


@pytest.fixture(scope="module")
def replay():
    # prepare builds the runtime with build_for_config, in the session's TIPQP_WORK_DIR: the same
    # cached build the other tiago_dual tests use
    return run(prepare(SCENARIO, STEPS))


def test_a_caster_lifts_and_the_robot_stands_on_the_rest(replay):
    s = replay["summary"]
    assert s["support"] == "wheels" and len(s["contacts"]) == 6  # two wheels, four casters
    # a rear caster (x = -0.1895 m) unloads ...
    assert (
        s["first_unload_t"] == pytest.approx(1.80, abs=0.02) and s["contacts"][s["first_unloaded_contact"] - 1][0] < 0
    )
    # ... while the loaded contacts still span an area around the CoP: every row is compared
    assert s["support_lost_t"] is None and not s["tipped"] and s["rows_compared"] == s["rows"] == STEPS
    assert s["max_cop_zmp_mm"] < COP_ZMP_MM and s["min_cop_support_margin_mm"] > 10.0
