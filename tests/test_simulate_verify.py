"""`tipqp verify --scenario`'s physical row (codegen/tipqp/verify/report.py: physical_row): the
replayed CoP matches the ZMP on a scenario where the robot stands, the row fails where it tips,
and it is skipped, with the reason, without MuJoCo."""

import importlib.util

import pytest

from tipqp.paths import repo_root
from tipqp.verify.report import PHYSICAL_TOL_M, physical_row

SCEN = repo_root() / "scenarios"


def test_skipped_with_the_reason_without_mujoco(monkeypatch, omms_runtime_lib):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "mujoco" else real(name, *a))
    r = physical_row(SCEN / "fig7.toml", omms_runtime_lib, 5)
    assert r.skipped and r.holds and "pip install -e '.[sim]'" in r.detail


def test_holds_where_the_robot_stands_and_fails_where_it_tips(omms_runtime_lib):
    pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")
    ok = physical_row(SCEN / "fig7.toml", omms_runtime_lib, 20)
    assert ok.holds and not ok.skipped and ok.samples == 20 and 0.0 < ok.max_error < PHYSICAL_TOL_M
    tips = physical_row(SCEN / "fig8_small_csp_no_tpc.toml", omms_runtime_lib, None)
    assert not tips.holds and "unloads at t = 1.70" in tips.detail
