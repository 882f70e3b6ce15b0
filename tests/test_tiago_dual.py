"""The third shipped robot (issue 15): PAL's TIAGo++ from the pinned pip package example-robot-data,
its URDF written by scenarios/tiago_dual/make_urdf.py, its config by `tipqp init` plus the edits the
config's header names, and a scenario in which its TPC binds."""

from __future__ import annotations

import csv
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from tipqp.cli import main
from tipqp.model.planner_config import load_planner_config
from tipqp.model.urdf_inertials import check_urdf_inertials
from tipqp.model.urdf_limits import read_urdf_joints, read_urdf_root
from tipqp.paths import repo_root

FOLDER = repo_root() / "scenarios" / "tiago_dual"
SCENARIO = repo_root() / "scenarios" / "tiago_dual_load.toml"


@pytest.fixture(scope="module")
def urdf(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiago") / "tiago_dual.urdf"
    subprocess.run([sys.executable, str(FOLDER / "make_urdf.py"), str(out)], check=True, capture_output=True)
    return out


def test_make_urdf_writes_the_urdf_setup_uses_and_changes_only_mass_data(urdf):
    assert urdf.read_bytes() == (FOLDER / "tiago_dual.urdf").read_bytes(), "rerun make_urdf.py (bash .ci/setup)"
    sys.path.insert(0, str(FOLDER))
    try:
        import make_urdf
    finally:
        sys.path.pop(0)
    published = make_urdf.source_urdf()
    masses = check_urdf_inertials(urdf, read_urdf_root(urdf))  # the published one is refused
    pub_joints, pub_links = read_urdf_joints(published)
    joints, links = read_urdf_joints(urdf)
    assert joints == pub_joints and links == pub_links
    assert len(joints) == 129 and sum(j.type != "fixed" for j in joints.values()) == 101
    # only the two 1 mg antennas lose their mass: the total is the published one less 2 mg
    pub_total = sum(float(m.get("value")) for m in read_urdf_root(published).iter("mass"))
    assert abs(sum(masses.values()) - (pub_total - 2e-6)) < 1e-9


def test_the_config_is_init_plus_the_stated_edits(urdf, tmp_path, capsys):
    out = tmp_path / "planner.toml"
    assert main(["init", str(urdf), "--out", str(out)]) == 0, capsys.readouterr().out
    proposed, shipped = tomllib.loads(out.read_text()), tomllib.loads((FOLDER / "planner.toml").read_text())
    for table in ("base", "support", "control", "solver"):
        assert proposed[table] == shipped[table], table
    same = ("names", "suffixes", "locked", "range_scale_low", "range_scale_high", "velocity_scale")
    assert {k: proposed["joints"][k] for k in same} == {k: shipped["joints"][k] for k in same}
    assert proposed["end_effector"] == shipped["end_effector"]
    # the edits: acceleration limits, W, the load frames (the header says why)
    assert [ld["frame"] for ld in shipped["load"]] == ["hand_left_grasping_frame", "hand_right_grasping_frame"]
    cfg = load_planner_config(FOLDER / "planner.toml")
    assert cfg.base["type"] == "differential" and cfg.base["track_width"] == 0.4044
    assert cfg.base["wheel_radius"] == 0.0985 and len(cfg.locked) == 85 and cfg.nq == 16
    # the CSP: two wheel contacts and four casters' at z = 0 (C is base_footprint, on the ground), 2 cm in
    assert cfg.ns == 6 and np.all(cfg.csp[:, 2] == 0.0) and abs(cfg.csp[:, 0].max() - 0.1335) < 1e-12


def test_the_tpc_binds_holding_a_growing_load(tmp_path):
    from tipqp.scenario.run import run_scenario

    summary = run_scenario(SCENARIO, tmp_path / "run", steps=None, no_timing=True)
    assert summary["status"] == "ok" and summary["steps"] == 200 and summary["task_relaxed_steps"] == 0
    with open(tmp_path / "run" / "log.csv") as f:
        rows = list(csv.DictReader(f))
    u = np.array([[float(r[f"u_{k}"]) for k in range(1, 7)] for r in rows])
    zmp_x = np.array([float(r["zmp_x"]) for r in rows])
    active = np.flatnonzero(u.max(axis=1) > -1e-6)
    # measured: from t = 3.075 s a TPC row binds in 59 steps, the ZMP held on the front edge
    # (x = 0.1335 m) with u_j <= 0 exactly, while both hands stay within 15 um of their pose
    assert len(active) >= 50 and float(rows[active[0]]["t"]) == pytest.approx(3.075)
    assert u.max() <= 0.0 and abs(zmp_x.max() - 0.1335) < 1e-9
    assert max(float(r[k]) for r in rows for k in ("ee_pos_err_l", "ee_pos_err_r")) < 2e-5
    # the base drives forward under the held hands
    assert float(rows[-1]["base_x"]) > 0.1
