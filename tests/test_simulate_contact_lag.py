"""Why tiago_dual_load's physical row fails (0.169 mm at t = 4.5 s, docs/simulation.md,
"Acceleration jumps"): the commanded acceleration jumps at the midpoint before the row, and the
soft contacts take up only part of the jump of the forces at once; on TIAGo++'s four loaded
contacts one mode takes 65 % (a single contact 90 %: MuJoCo's impedance d), the rest sinks in and
comes back with the contact dynamics. The CoP is then short of the ZMP by a fixed share of the
ZMP's step, and with contacts that take up 99 % at once the row agrees to 0.008 mm: neither the
servo's reference nor the ZMP's being a step average is the cause."""

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")

from tipqp.paths import repo_root  # noqa: E402
from tipqp.scenario.run import run_compiled  # noqa: E402
from tipqp.sim.claims import COP_ZMP_MM  # noqa: E402
from tipqp.sim.compliance import immediate_shares  # noqa: E402
from tipqp.sim.mjcf import ContactModel  # noqa: E402
from tipqp.sim.simulate import prepare, run  # noqa: E402

TIAGO = repo_root() / "scenarios" / "tiago_dual_load.toml"
JUMP_ROW = 180  # t = 4.5 s: the ZMP steps 5.37 mm back inside (1.78 mm at row 179)
STEPS = JUMP_ROW + 2
STIFF = (0.99, 0.99)


@pytest.fixture(scope="module")
def tiago():
    # prepare builds the runtime with build_for_config, in the session's TIPQP_WORK_DIR: the same
    # cached build the other tiago_dual tests use
    prep = prepare(TIAGO, STEPS)
    log = run_compiled(prep.sc, prep.lib, prep.input_hash, no_timing=True, progress=False)
    return {
        "default": run(prep, log=log),
        "stiff": run(prep, contact=ContactModel(impedance=STIFF), log=log),
    }


def _err_mm(a):
    return a["rows"]["err"] * 1e3


def test_the_row_fails_by_a_fixed_share_of_the_zmps_step(tiago):
    a = tiago["default"]
    err, zmp = _err_mm(a), a["rows"]["zmp"] * 1e3
    assert a["summary"]["load_steps_t"] == []  # a ramp: no load step to leave out
    assert err[JUMP_ROW] > COP_ZMP_MM  # measured 0.169 mm: the verify row fails here
    step = np.linalg.norm(np.diff(zmp, axis=0), axis=1)  # step[k - 1]: ZMP_k - ZMP_{k-1}
    # a linear response of the contacts: the same share at both jumps (measured 3.11 % and 3.14 %)
    share = err[[JUMP_ROW - 1, JUMP_ROW]] / step[[JUMP_ROW - 2, JUMP_ROW - 1]]
    assert np.all((share > 0.028) & (share < 0.035)), share
    assert step[JUMP_ROW - 1] > 5.0 and err[JUMP_ROW + 1] < 0.02  # one row on: 0.011 mm


def test_contacts_that_take_up_the_jump_at_once_agree_with_the_zmp(tiago):
    a = tiago["stiff"]
    err = _err_mm(a)
    assert a["summary"]["contact_impedance"] == list(STIFF)
    assert err[JUMP_ROW] < 0.01  # measured 0.0076 mm
    assert a["summary"]["max_cop_zmp_mm"] < 0.02  # measured 0.0098 mm over the 182 rows


def test_a_mode_of_tiagos_loaded_contacts_takes_up_less_than_one_contact(tiago, omms_runtime_lib):
    # after the run: TIAGo++ on its two drive wheels and the two front casters (the rear ones lifted)
    shares = immediate_shares(tiago["default"]["result"].sim)
    assert len(shares) == 3 and shares.min() < 0.7  # measured 0.974, 0.873, 0.654
    stiff = immediate_shares(tiago["stiff"]["result"].sim)
    assert stiff.min() > 0.95
    # the OMMS on its three wheel contacts: each mode near the single contact's 0.9
    omms = run(prepare(repo_root() / "scenarios" / "fig8.toml", 10, lib=omms_runtime_lib))
    shares = immediate_shares(omms["result"].sim)
    assert len(shares) == 3 and shares.min() > 0.85  # measured 0.964, 0.895, 0.890
