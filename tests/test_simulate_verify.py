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


def test_compares_the_rows_where_the_robot_stands_and_names_the_unload(omms_runtime_lib, tmp_path):
    pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")
    ok = physical_row(SCEN / "fig7.toml", omms_runtime_lib, 20)
    assert ok.holds and not ok.skipped and ok.samples == 20 and 0.0 < ok.max_error < PHYSICAL_TOL_M
    assert "not compared" not in ok.detail
    # the simulated robot stands on its wheels: the small CSP's overload (ZMP 15 mm outside the
    # CSP) leaves every contact loaded, and every row is compared
    out = physical_row(SCEN / "fig8_small_csp_no_tpc.toml", omms_runtime_lib, None)
    assert out.holds and out.samples == 100 and out.max_error < PHYSICAL_TOL_M and "not compared" not in out.detail
    # the dynamic reach without the TPC with 150 t N on each hand (not 17 t N) tips the robot over
    # wheel 1 at t = 4.426 s (row 177): the 178 rows before are compared, the unload named
    src = SCEN / "binding_reach_no_tpc.toml"
    heavy = tmp_path / "heavy_reach.toml"
    text = src.read_text().replace("rate = 17.0", "rate = 150.0")
    heavy.write_text(text.replace('model = "omms/planner.toml"', f'model = "{SCEN / "omms" / "planner.toml"}"'))
    tips = physical_row(heavy, omms_runtime_lib, 185)
    assert tips.holds and tips.samples == 178 and tips.max_error < PHYSICAL_TOL_M
    assert "7 rows not compared: a contact unloads at t = 4.42" in tips.detail
