"""Issue 15, items 1, 2 and 6: frame C is the URDF's root, the wheels and the support plane are
measured in the URDF and the typed base geometry is checked against them, and a planned joint
that carries a support contact (a leg) is refused; legs locked are a fixed stance."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from support_robots import FOOT_Z, R_WHEEL, TRACK, differential_urdf, write_differential, write_quadruped

from tipqp.errors import TipqpError
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root


def _refused(path, field: str, *found: str) -> str:
    with pytest.raises(TipqpError) as exc:
        load_planner_config(path)
    msg = str(exc.value)
    assert f"field '{field}'" in msg, msg
    for f in found:
        assert f in msg, msg
    return msg


# ---- item 1: frame C ----


def test_root_link_other_than_the_urdf_root_is_refused(tmp_path):
    # base_link sits at axle height, 0.0985 m above the URDF's root: the free flyer would stay on
    # base_footprint and the support plane land 0.0985 m below the ground (issue 15, item 1)
    msg = _refused(write_differential(tmp_path, root="base_link"), "robot.root_link", "'base_footprint'", "'base_link'")
    assert "1 fixed joints below it" in msg and 'root_link = "base_footprint"' in msg


def test_wheel_contacts_are_measured_in_the_root_frame(tmp_path):
    support = 'csp = "wheels"\nextra_contacts = [[-0.25, 0.15, 0.0], [-0.25, -0.15, 0.0]]'
    cfg = load_planner_config(write_differential(tmp_path, support=support))
    # wheel centres 0.0985 m up in base_footprint, radius 0.0985: the contacts, and the CSP, on z = 0
    rows = sorted(map(tuple, np.round(cfg.csp, 12).tolist()))
    assert rows == [(-0.25, -0.15, 0.0), (-0.25, 0.15, 0.0), (0.0, -TRACK / 2, 0.0), (0.0, TRACK / 2, 0.0)]


def test_explicit_csp_off_the_wheel_plane_is_refused(tmp_path):
    # a user who thinks of C at axle height types the CSP r below it: 0.0985 m under the ground
    z = -R_WHEEL
    csp = f"csp = [[0.1, -0.15, {z}], [0.1, 0.15, {z}], [-0.2, 0.15, {z}], [-0.2, -0.15, {z}]]"
    _refused(write_differential(tmp_path, support=csp), "support.csp[0]", "-0.0985 m off it", "wheel-contact plane")


# ---- item 2: the typed base geometry against the URDF ----


@pytest.mark.parametrize(
    "fields, field, found",
    [
        (
            dict(
                wheels='["wheel_right_joint", "wheel_left_joint"]',
                names='["wheel_right_joint", "wheel_left_joint", "arm_1", "arm_2"]',
            ),
            "base.wheel_joints",
            ("[left, right]", "wheel_right_joint at y = -0.2022"),
        ),
        (dict(track="0.60"), "base.track_width", ("expected 0.4044 m", "found 0.6")),
        (
            dict(radius="0.2"),
            "base.wheel_radius",
            ("expected 0.0985 m", "collision cylinder #1 of wheel_left_joint", "found 0.2"),
        ),
        (dict(axle_x="0.1"), "base.axle_x", ("expected 0 m", "found 0.1")),
        (
            dict(support='csp = "wheels"\nextra_contacts = [[-0.25, 0.15, 0.05], [-0.25, -0.15, 0.0]]'),
            "support.extra_contacts[0]",
            ("0.05 m off it",),
        ),
        (dict(normal="[0.0, 0.1, 1.0]"), "support.normal", ("wheel-contact plane",)),
    ],
    ids=["wheel-order", "track", "radius", "axle", "extra-contact-off-plane", "tilted-normal-wheels"],
)
def test_differential_geometry_mismatch_is_refused(tmp_path, fields, field, found):
    path = write_differential(tmp_path, **fields)
    _refused(path, field, *found)


def test_wheel_axis_sign_is_refused(tmp_path):
    path = write_differential(tmp_path, urdf=differential_urdf(right_axis="0 -1 0"))
    _refused(path, "base.wheel_joints[1]", "wheel_right_joint spins about (0, -1, 0)", "the axis sign")


def test_wheel_on_a_planned_suspension_is_refused_and_locked_is_measured(tmp_path):
    urdf = differential_urdf(suspension=True)
    path = write_differential(tmp_path, urdf=urdf, locked="lock_unplanned = true\n")
    # the suspension locked at 0: the wheels are rigid in C and measured where they are
    assert load_planner_config(path).csp[:, 2] == pytest.approx(0.0, abs=1e-15)
    path = write_differential(
        tmp_path,
        urdf=urdf,
        names='["wheel_left_joint", "wheel_right_joint", "suspension_left", "arm_1"]',
        locked="locked = { suspension_right = 0.0, arm_2 = 0.0 }\n",
    )
    _refused(path, "base.wheel_joints[0]", "wheel_left_joint moved by the planned joint suspension_left")


def _copy(tmp_path, robot: str, edits: list[tuple[str, str]]):
    src = repo_root() / "scenarios" / robot
    for f in src.iterdir():
        if f.suffix in (".urdf", ".toml"):
            shutil.copy(f, tmp_path / f.name)
    text = (tmp_path / "planner.toml").read_text()
    for old, new in edits:
        assert old in text
        text = text.replace(old, new)
    (tmp_path / "planner.toml").write_text(text)
    return tmp_path / "planner.toml"


@pytest.mark.parametrize(
    "robot, edits, field, found",
    [
        (
            "mecanum6",
            [("[[0.22, 0.19], [0.22, -0.19]", "[[0.22, -0.19], [0.22, 0.19]")],
            "base.wheel_positions[0]",
            (
                "[0.22, 0.19], the centre of wheel_fl_joint",
                "the wheel order: wheel_fl_joint is at base.wheel_positions[1]",
            ),
        ),
        (
            "omms",
            [("wheel_angles_deg = [0.0, 120.0, 240.0]", "wheel_angles_deg = [120.0, 0.0, 240.0]")],
            "base.wheel_angles_deg[0]",
            ("expected 0, the radial spin axis (1, ", "found 120 (the wheel order: that is base.wheel_angles_deg[1])"),
        ),
        (
            "omms",
            [("wheel_angles_deg = [0.0, 120.0, 240.0]", "wheel_angles_deg = [180.0, 300.0, 60.0]")],
            "base.wheel_angles_deg[0]",
            ("found 180 (the axis sign",),
        ),
        ("omms", [("contact_radius = 0.30", "contact_radius = 0.35")], "base.contact_radius", ("expected 0.3 m",)),
        (
            "omms",
            [
                (
                    "[[0.15, 0.0, -0.06], [-0.147, 0.2546, -0.06], [-0.147, -0.2546, -0.06]]",
                    "[[0.15, 0.0, 0.0], [-0.147, 0.2546, 0.0], [-0.147, -0.2546, 0.0]]",
                )
            ],
            "support.csp[0]",
            ("0.06 m off it",),
        ),
    ],
    ids=["mecanum-order", "omni-order", "omni-axis-sign", "omni-contact-radius", "omni-csp-height"],
)
def test_shipped_robot_geometry_mismatch_is_refused(tmp_path, robot, edits, field, found):
    path = _copy(tmp_path, robot, edits)
    _refused(path, field, *found)


def test_shipped_robots_agree_with_their_urdfs():
    for robot in ("omms", "mecanum6"):
        load_planner_config(repo_root() / "scenarios" / robot / "planner.toml")


# ---- item 6: legs ----


def test_planned_legs_are_refused(tmp_path):
    msg = _refused(write_quadruped(tmp_path, legs_locked=False), "joints.names[3]", "hip_fl moves link")
    assert "lock a leg in joints.locked for a fixed stance" in msg


def test_planned_legs_are_refused_on_a_fixed_base_too(tmp_path):
    _refused(write_quadruped(tmp_path, legs_locked=False, base="fixed"), "joints.names[0]", "hip_fl moves link")


def test_locked_legs_are_a_fixed_stance(tmp_path):
    cfg = load_planner_config(write_quadruped(tmp_path, legs_locked=True))
    assert cfg.joints == ["base_vx", "base_vy", "base_wz", "arm_1", "arm_2"]
    assert set(cfg.locked) == {j for j in cfg.locked if j.startswith(("hip_", "knee_"))} and len(cfg.locked) == 8
    assert cfg.csp[0, 2] == FOOT_Z


def test_leg_joints_named_as_wheels_are_refused(tmp_path):
    # a URDF without wheel joints under a wheeled base type
    _refused(
        write_quadruped(tmp_path, legs_locked=False, base="differential"),
        "base.wheel_joints[0]",
        "a continuous joint",
        "hip_fl of type revolute",
    )


def test_cli_refusal_is_one_line_exit_2(tmp_path, capsys):
    from tipqp.cli import main

    rc = main(["generate", "--config", str(write_differential(tmp_path, track="0.60")), "--out", str(tmp_path / "g")])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err, err
    first = err.splitlines()[0]
    assert first.startswith("tipqp: error: ") and "field 'base.track_width'" in first, err
    assert "expected 0.4044 m, the distance between wheel_left_joint and wheel_right_joint" in first, err
    assert not (tmp_path / "g").exists()


def test_scenario_csp_off_the_wheel_plane_is_refused(tmp_path):
    from tipqp.scenario.scenario import load_scenario

    def fk(q):  # the task anchor only; the CSP check does not need the kinematics
        return np.zeros((2, 3)), np.tile(np.eye(3), (2, 1, 1))

    text = (repo_root() / "scenarios" / "fig7.toml").read_text()
    model = (repo_root() / "scenarios" / "omms" / "planner.toml").as_posix()
    text = text.replace('model = "omms/planner.toml"', f'model = "{model}"')
    (tmp_path / "ok.toml").write_text(text)
    assert load_scenario(tmp_path / "ok.toml", fk).csp[0][2] == -0.06
    (tmp_path / "bad.toml").write_text(text.replace(", -0.06]", ", 0.0]"))
    with pytest.raises(TipqpError) as exc:
        load_scenario(tmp_path / "bad.toml", fk)
    assert "field 'support.csp[0]'" in str(exc.value) and "0.06 m off it" in str(exc.value), str(exc.value)
