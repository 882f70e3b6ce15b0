"""`tipqp verify` (run_verify, the CLI's entry) on robots whose planner rates are not simply
URDF joints: a differential base with joints locked at non-zero values (Pinocchio's reduced
model) and a planar base commanded by (vx, vy, wz), both copies of mecanum6 in tmp_path
(configs from tests/test_bases_config.py), generated into tmp_path."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
from test_bases_config import ARM, WHEELS, _write

from tipqp.generate.pipeline import generate
from tipqp.model.planner_config import load_planner_config
from tipqp.symbolic.model import load_symbolic_model
from tipqp.verify import checks
from tipqp.verify.numeric_model import NumericModel
from tipqp.verify.report import run_verify

LOCKED = {"joint_6": 0.7, "wheel_rl_joint": 1.3, "wheel_rr_joint": -0.4}


def _locked_config(root):
    return _write(
        root,
        'type = "differential"\nwheel_joints = ["wheel_fl_joint", "wheel_fr_joint"]\n'
        "wheel_radius = 0.05\ntrack_width = 0.38\naxle_x = 0.22",
        WHEELS[:2] + ARM[:5],
        LOCKED,
        tasks=("position",),
        support='csp = "wheels"\nextra_contacts = [[-0.22, 0.19, -0.05], [-0.22, -0.19, -0.05]]\ncsp_margin = 0.03',
    )


def _planar_config(root, tasks=("pose", "none")):
    return _write(
        root,
        'type = "planar"\nvelocity_limits = [0.8, 0.6, 1.2]',
        ["base_vx", "base_vy", "base_wz"] + ARM,
        {w: 0.0 for w in WHEELS},
        tasks=tasks,
    )


def _reach_scenario(root, q_deg):
    """A 2 s reach of the tool 0.9 m forward, TPC on (80 steps: the closed-loop checks)."""
    path = root / "reach.toml"
    path.write_text(f"""[scenario]
title = "reach"
model = "planner.toml"
duration = 2.0
tpc = true

[initial]
q_deg = {q_deg!r}
base_pose = [0.0, 0.0, 0.0]
gravity = [0.0, 0.0, -9.81]

[task]
kind = "reach_plane_x"
target_x = 0.9
period = 2.0
feedback_gain = 1.0

[lambda]
profile = "bell"
lambda_m = 0.36
period = 2.0

[load]
law = "none"
""")
    return path


def _verify(tmp_path, make_config, capsys, q_deg=None, samples=60):
    model = tmp_path / "model"
    model.mkdir()
    config = make_config(model)
    gdir = generate(config, out_root=tmp_path / "generated").outdir
    out = tmp_path / "verify.json"
    scenario = None if q_deg is None else _reach_scenario(model, q_deg)
    rc = run_verify(
        model=gdir, samples=samples, c_samples=30, json_path=str(out), work=tmp_path / "work", scenario=scenario
    )
    text = capsys.readouterr().out
    return rc, {r["name"]: r for r in json.loads(out.read_text())}, text, config


def test_verify_passes_with_locked_joints(tmp_path, capsys):
    rc, by, text, _ = _verify(tmp_path, _locked_config, capsys, q_deg=[0.0, 0.0, 0.0, 60.0, -110.0, -40.0, 0.0])
    assert rc == 0, text
    assert all(r["holds"] for r in by.values()), text
    # the numeric side is the reduced model: 13 body frames (locked links included), 7 rates
    assert by["frame placements (13 frames) vs Pinocchio numeric"]["max_error"] < 1e-12
    assert by["support wrench: CasADi vs Pinocchio numeric floating-base RNEA"]["max_error"] < 1e-12
    assert by["mass matrix, all rows, vs Pinocchio crba"]["max_error"] < 1e-12
    # adam cannot hold joint_6 at 0.7: its row says so and is not counted as a pass or a failure
    adam = by["adam-robotics third voice"]
    assert adam["skipped"] is True and adam["samples"] == 0
    assert "joint_6 = 0.7" in adam["detail"] and "cannot lock" in adam["detail"]
    # and MuJoCo's physical row reads only generated/<robot>, not a folder generated elsewhere
    physical = next(r for n, r in by.items() if n.startswith("physical:"))
    assert physical["skipped"] is True and "skipped" in physical["detail"]
    assert "2 skipped" in text
    _closed_loop_holds(by)


def _closed_loop_holds(by, units="rad/s"):
    loop = {n: r for n, r in by.items() if n.startswith(("closed loop", "QP solutions", "left invariance"))}
    # check 6's eight rows per QP backend (issue 16) and the left invariance
    assert len(loop) == 17 and all(r["samples"] == 80 for r in loop.values()), sorted(loop)
    # the row names its rates' units: rad/s, and m/s too for a planar base's (vx, vy)
    for b in ("osqp", "daqp"):
        assert by[f"closed loop reach [{b}]: compiled vs reference, max |qd| deviation ({units})"]["max_error"] < 1e-6


WHEEL_PLANE = "static ZMP on the wheel-contact plane"


def test_verify_passes_on_a_planar_base(tmp_path, capsys):
    rc, by, text, _ = _verify(tmp_path, _planar_config, capsys)
    assert rc == 0, text
    # skipped only: MuJoCo's row, and the wheel-contact plane of a base without wheels
    assert all(r["holds"] and (not r["skipped"] or n.startswith(("physical:", WHEEL_PLANE))) for n, r in by.items()), (
        text
    )
    # wheels locked at 0 are welded in adam too, so the third voice runs on the arm joints
    for name in (
        "support wrench: CasADi vs adam-robotics (body-fixed floating base)",
        "planner frame placements: CasADi vs adam-robotics",
    ):
        assert by[name]["samples"] == 60 and by[name]["max_error"] < 1e-12, by[name]
    assert by["frame Jacobians LOCAL_WORLD_ALIGNED (13 frames, over planner rates) vs Pinocchio"]["max_error"] < 1e-12


def test_verify_closed_loop_on_a_planar_base(tmp_path, capsys):
    """The compiled planner with the base commanded by (vx, vy, wz), against the reference planner,
    with one end-effector tracked (pose) and one only logged (task = "none")."""
    rc, by, text, _ = _verify(
        tmp_path,
        lambda root: _planar_config(root, tasks=("pose", "none")),
        capsys,
        q_deg=[0.0, 0.0, 0.0, 0.0, 60.0, -110.0, -40.0, 0.0, 0.0],
        samples=20,
    )
    assert rc == 0, text
    _closed_loop_holds(by, "rad/s, m/s")


def test_planar_rates_enter_the_free_flyer_through_P(tmp_path):
    cfg = load_planner_config(_planar_config(tmp_path))
    num = NumericModel(cfg)
    assert num.model.nv == 6 + 6
    np.testing.assert_array_equal(num.S[:6, :3], cfg.P[:, :3])
    np.testing.assert_array_equal(num.S[6:, :3], 0.0)  # no URDF joint carries a base rate
    np.testing.assert_array_equal(num.S[6:, 3:], np.eye(6))
    # the base-rate entries of q are no joint angles
    q = np.concatenate([[5.0, -3.0, 2.0], np.radians([10, 60, -110, -40, 20, 30])])
    q2 = q.copy()
    q2[:3] = 0.0
    np.testing.assert_array_equal(num.q_pin(q), num.q_pin(q2))


def test_numeric_model_really_holds_the_locked_values(tmp_path):
    """The checks can fail: a numeric model locked at other values disagrees with the export."""
    cfg = load_planner_config(_locked_config(tmp_path))
    sym = load_symbolic_model(cfg, tmp_path / "export")
    good = {r.name: r for r in checks.kinematics_checks(sym, 10)}
    assert all(r.holds for r in good.values())
    sym.cfg = replace(cfg, locked={**LOCKED, "joint_6": 0.2})
    bad = {r.name: r for r in checks.kinematics_checks(sym, 10)}
    fk = next(r for n, r in bad.items() if n.startswith("frame placements"))
    assert not fk.holds and fk.max_error > 1e-3
    sym.cfg = cfg


def test_verify_passes_on_a_fixed_base(tmp_path, capsys):
    """No base rates at all (P is 6 x 0): the arm alone, wheels welded at 0."""
    rc, by, text, _ = _verify(
        tmp_path, lambda root: _write(root, 'type = "fixed"', ARM, {w: 0.0 for w in WHEELS}), capsys, samples=30
    )
    assert rc == 0, text
    # skipped only: MuJoCo's row, and the wheel-contact plane of a base without wheels
    assert all(r["holds"] and (not r["skipped"] or n.startswith(("physical:", WHEEL_PLANE))) for n, r in by.items()), (
        text
    )
    assert by["support wrench: CasADi vs adam-robotics (body-fixed floating base)"]["max_error"] < 1e-12
