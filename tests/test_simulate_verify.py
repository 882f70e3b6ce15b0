"""`tipqp verify --scenario`'s physical row (codegen/tipqp/verify/report.py: physical_row): the
replayed CoP matches the ZMP on the rows where the robot stands on every contact, a tip is named
in the row, and it is skipped, with the reason, without MuJoCo."""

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


def test_compares_the_rows_where_the_robot_stands_and_names_the_unload(omms_runtime_lib):
    pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")
    ok = physical_row(SCEN / "fig7.toml", omms_runtime_lib, 20)
    assert ok.holds and not ok.skipped and ok.samples == 20 and 0.0 < ok.max_error < PHYSICAL_TOL_M
    assert "not compared" not in ok.detail
    # the ZMP leaves the CSP at 1.70 s (row 68): the 69 rows before are compared, the unload named
    tips = physical_row(SCEN / "fig8_small_csp_no_tpc.toml", omms_runtime_lib, None)
    assert tips.holds and tips.samples == 69 and tips.max_error < PHYSICAL_TOL_M
    assert "31 rows not compared: a contact unloads at t = 1.70" in tips.detail
