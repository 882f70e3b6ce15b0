"""`tipqp inspect` (issue 15): the numbers it prints against Pinocchio on the full (unreduced)
URDF model, and its IK against forward kinematics of the configuration it prints."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
from test_bases_config import ARM, _write

from tipqp.cli import main
from tipqp.paths import repo_root

OMMS_CFG = repo_root() / "scenarios" / "omms" / "planner.toml"
OMMS_URDF = repo_root() / "scenarios" / "omms" / "omms.urdf"
FIG7_Q_DEG = [0.0, 0.0, 0.0, 5.0, 0.0, 0.0, -90.0, 0.0, 0.0, -45.0, -5.0, 0.0, 0.0, 90.0, 0.0, 0.0, 45.0]
LOCKED = {"joint_6": 0.7, "wheel_fl_joint": 1.3, "wheel_fr_joint": -0.4, "wheel_rl_joint": 0.0, "wheel_rr_joint": 2.0}


def _full_model(urdf):
    """The URDF as Pinocchio reads it on a free flyer (left at the identity: frame C), nothing locked.
    (A fixed-base model puts the root link's inertia in the universe body, which centerOfMass
    leaves out of the total mass.)"""
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    return model, model.createData()


def _q_full(model, values: dict) -> np.ndarray:
    q = pin.neutral(model)
    for name, v in values.items():
        jm = model.joints[model.getJointId(name)]
        if jm.nq == 2:
            q[jm.idx_q : jm.idx_q + 2] = [np.cos(v), np.sin(v)]
        else:
            q[jm.idx_q] = v
    return q


def _vec(text: str, label: str) -> np.ndarray:
    m = re.search(re.escape(label) + r"[^\[]*\[([^\]]*)\]", text)
    assert m, f"no {label!r} in the output"
    return np.array([float(v) for v in m.group(1).split(",")])


def test_inspect_numbers_match_pinocchio_with_locked_joints(tmp_path, capsys):
    config = _write(
        tmp_path,
        'type = "planar"\nvelocity_limits = [0.8, 0.6, 1.2]',
        ["base_vx", "base_vy", "base_wz"] + ARM[:5],
        LOCKED,
    )
    q_arm_deg = [20.0, -35.0, 50.0, 10.0, -15.0]
    q_text = ",".join(str(v) for v in [0.0, 0.0, 0.0] + q_arm_deg)
    assert main(["inspect", "--config", str(config), "--q", q_text]) == 0
    out = capsys.readouterr().out
    model, data = _full_model(tmp_path / "mecanum6.urdf")
    q = _q_full(model, {**LOCKED, **dict(zip(ARM[:5], np.radians(q_arm_deg)))})
    com = np.array(pin.centerOfMass(model, data, q))
    printed = _vec(out, "centre of mass in C")
    np.testing.assert_allclose(printed, com, atol=1e-6)  # printed to 1e-6 m
    mass = float(re.search(r"total mass ([0-9.]+) kg", out).group(1))
    assert abs(mass - sum(i.mass for i in model.inertias)) < 1e-6
    # the tool's pose, and the static ZMP at rest: the CoM dropped onto the plane z = -0.05
    pin.framesForwardKinematics(model, data, q)
    tool = data.oMf[model.getFrameId("tool", pin.FrameType.BODY)]
    np.testing.assert_allclose(_vec(out, "ee   tool"), tool.translation, atol=1e-6)
    zmp = _vec(out, "static ZMP")
    np.testing.assert_allclose(zmp, [com[0], com[1], -0.05], atol=1e-6)
    assert "joint_6" in out.split("locked joints")[1] and "0.7" in out


def test_inspect_ik_reaches_a_pose_and_prints_a_start_configuration(capsys):
    model, data = _full_model(OMMS_URDF)
    names = [
        *(f"wheel_{k}_joint" for k in (1, 2, 3)),
        *(f"left_joint_{k}" for k in range(1, 8)),
        *(f"right_joint_{k}" for k in range(1, 8)),
    ]
    q_fig7 = _q_full(model, dict(zip(names, np.radians(FIG7_Q_DEG))))
    pin.framesForwardKinematics(model, data, q_fig7)
    target = data.oMf[model.getFrameId("left_ee", pin.FrameType.BODY)]
    rpy = np.degrees(pin.rpy.matrixToRpy(target.rotation))
    pose = ",".join(repr(float(v)) for v in [*target.translation, *rpy])
    assert main(["inspect", "--config", str(OMMS_CFG), "--ee", "left_ee", "--pose", pose]) == 0
    out = capsys.readouterr().out
    assert "reached after" in out
    q_deg = _vec(out, "  q =")
    assert len(q_deg) == 17 and np.all(q_deg[10:] == 0.0)  # the right arm is left where it was
    q = _q_full(model, dict(zip(names, np.radians(q_deg))))
    pin.framesForwardKinematics(model, data, q)
    got = data.oMf[model.getFrameId("left_ee", pin.FrameType.BODY)]
    assert np.linalg.norm(got.translation - target.translation) < 1e-8
    assert np.linalg.norm(pin.log3(target.rotation @ got.rotation.T)) < 1e-8
    # the configuration is inside the scaled ranges (eq. 31) the planner accepts as a start
    lo = np.degrees([model.lowerPositionLimit[model.joints[model.getJointId(n)].idx_q] for n in names[3:]])
    hi = np.degrees([model.upperPositionLimit[model.joints[model.getJointId(n)].idx_q] for n in names[3:]])
    assert np.all(q_deg[3:] >= lo + 0.05 * np.abs(lo) - 1e-9) and np.all(q_deg[3:] <= hi - 0.05 * np.abs(hi) + 1e-9)


def test_inspect_ik_out_of_reach_and_input_errors(capsys):
    assert main(["inspect", "--config", str(OMMS_CFG), "--ee", "left_ee", "--pose", "3,0,0"]) == 1
    out = capsys.readouterr().out
    assert "NOT reached" in out and "  q = [" in out
    for argv in (
        ["--q", "1,2,3"],
        ["--q", "0,0,0,90" + ",0" * 13],  # left_joint_1 beyond its scaled 28.5 deg
        ["--ee", "left_ee"],
        ["--ee", "nope", "--pose", "0,0,0"],
        ["--ee", "left_ee", "--pose", "1,2"],
    ):
        assert main(["inspect", "--config", str(OMMS_CFG), *argv]) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("tipqp: error:"), err
