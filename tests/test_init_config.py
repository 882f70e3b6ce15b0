"""`tipqp init URDF` (issue 15): a starter planner.toml that lists every joint, proposes the
wheels, the arms and the CSP from the URDF, locks the rest, and loads; on the OMMS it
generates. A differential robot with casters, a torso lift and a gripper is written here."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from tipqp.cli import main
from tipqp.generate.pipeline import generate
from tipqp.model.planner_config import load_planner_config
from tipqp.model.urdf_limits import read_urdf_joints
from tipqp.paths import repo_root

OMMS = repo_root() / "scenarios" / "omms" / "omms.urdf"


def _inertial(m=1.0, c="0 0 0"):
    return (
        f'<inertial><origin xyz="{c}" rpy="0 0 0"/><mass value="{m}"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
    )


def _link(name, m=1.0, collision=""):
    return f'<link name="{name}">{_inertial(m)}{collision}</link>\n'


def _joint(name, jtype, parent, child, xyz, axis="0 0 1", lim="-2 2"):
    lo, hi = lim.split()
    limit = f'<limit lower="{lo}" upper="{hi}" effort="10" velocity="1.5"/>' if jtype != "fixed" else ""
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>{limit}</joint>\n'
    )


def sphere(r):
    return f'<collision><geometry><sphere radius="{r}"/></geometry></collision>'


def diffbot_urdf() -> str:
    """base_footprint on the ground; wheels r = 0.1 at y = +-0.2; casters r = 0.03 at x = +-0.25;
    a torso lift, a 6-joint arm with a tool frame, a two-finger gripper."""
    out = ['<?xml version="1.0"?>\n<robot name="Diff-Bot 2">\n', '<link name="base_footprint"/>\n']
    out.append(_link("base_link", 20.0) + _joint("base_joint", "fixed", "base_footprint", "base_link", "0 0 0.1"))
    for side, y in (("left", 0.2), ("right", -0.2)):
        out.append(_link(f"wheel_{side}_link", 1.0, sphere(0.1)))
        out.append(_joint(f"wheel_{side}_joint", "continuous", "base_link", f"wheel_{side}_link", f"0 {y} 0", "0 1 0"))
    for name, x in (("front", 0.25), ("back", -0.25)):
        out.append(_link(f"caster_{name}_1_link", 0.2))
        out.append(_joint(f"caster_{name}_1_joint", "continuous", "base_link", f"caster_{name}_1_link", f"{x} 0 0"))
        out.append(_link(f"caster_{name}_2_link", 0.1, sphere(0.03)))
        out.append(
            _joint(
                f"caster_{name}_2_joint",
                "continuous",
                f"caster_{name}_1_link",
                f"caster_{name}_2_link",
                "0 0 -0.07",
                "0 1 0",
            )
        )
    out.append(
        _link("torso_link", 5.0)
        + _joint("torso_lift_joint", "prismatic", "base_link", "torso_link", "0 0 0.3", lim="0 0.3")
    )
    parent = "torso_link"
    axes = ["0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0"]
    for k, ax in enumerate(axes, start=1):
        out.append(
            _link(f"arm_{k}_link", 1.0)
            + _joint(f"arm_{k}_joint", "revolute", parent, f"arm_{k}_link", "0.05 0 0.1", ax)
        )
        parent = f"arm_{k}_link"
    out.append('<link name="arm_tool_link"/>\n' + _joint("arm_tool_joint", "fixed", parent, "arm_tool_link", "0.1 0 0"))
    for f, y in (("a", 0.02), ("b", -0.02)):
        out.append(_link(f"finger_{f}_link", 0.05))
        out.append(
            _joint(f"finger_{f}_joint", "prismatic", parent, f"finger_{f}_link", f"0.08 {y} 0", "0 1 0", "0 0.04")
        )
    out.append("</robot>\n")
    return "".join(out)


def test_init_on_the_omms_generates(tmp_path, capsys):
    out = tmp_path / "omms" / "planner.toml"
    assert main(["init", str(OMMS), "--out", str(out)]) == 0
    assert "it loads" in capsys.readouterr().out
    cfg = load_planner_config(out)
    shipped = load_planner_config(repo_root() / "scenarios" / "omms" / "planner.toml")
    assert cfg.joints == shipped.joints and cfg.suffixes == shipped.suffixes
    assert cfg.base["wheel_angles_deg"] == [0.0, 120.0, 240.0] and cfg.base["contact_radius"] == 0.3
    # the OMMS URDF has no collision shapes: the radius is estimated from the wheel's inertia
    # as a solid disc (I = m r^2 / 2 about the spin axis) and marked TODO
    assert cfg.base["wheel_radius"] == pytest.approx(np.sqrt(2 * 0.0031 / 1.6), abs=1e-4)
    assert "TODO: check the radius" in out.read_text()
    assert [e.frame for e in cfg.end_effectors] == ["left_ee", "right_ee"]
    # P is the shipped one scaled by the radius ratio (the same layout, another wheel)
    np.testing.assert_allclose(cfg.P / cfg.base["wheel_radius"], shipped.P / 0.06, atol=1e-12)
    res = generate(out, out_root=tmp_path / "generated")
    assert (res.outdir / "manifest.json").is_file() and res.robot == "omms"


def test_init_proposes_wheels_arm_casters_and_locks_the_rest(tmp_path, capsys):
    urdf = tmp_path / "diffbot.urdf"
    urdf.write_text(diffbot_urdf())
    out = tmp_path / "cfg" / "planner.toml"
    assert main(["init", str(urdf), "--out", str(out)]) == 0, capsys.readouterr().out
    text = out.read_text()
    cfg = load_planner_config(out)
    assert cfg.robot == "diff_bot_2" and cfg.root_link == "base_footprint"
    assert cfg.base["type"] == "differential" and cfg.wheel_joints == ["wheel_left_joint", "wheel_right_joint"]
    assert cfg.base["track_width"] == 0.4 and cfg.base["wheel_radius"] == 0.1 and cfg.base["axle_x"] == 0.0
    assert cfg.joints == ["wheel_left_joint", "wheel_right_joint"] + [f"arm_{k}_joint" for k in range(1, 7)]
    # every other movable joint is locked, each listed with its type and range
    joints, _ = read_urdf_joints(urdf)
    movable = {n for n, j in joints.items() if j.type != "fixed"}
    assert set(cfg.locked) == movable - set(cfg.joints)
    assert cfg.locked["torso_lift_joint"] == 0.0 and cfg.locked["finger_a_joint"] == 0.0
    assert "torso_lift_joint = 0.0  # prismatic [0, 0.3] m  (between C and an arm" in text
    assert "caster_front_2_joint = 0.0  # continuous" in text
    # the casters' lowest points are extra contacts: the CSP is the hull of 2 wheels + 2 casters
    raw = tomllib.loads(text)["support"]
    assert raw["extra_contacts"] == [[-0.25, 0.0, 0.0], [0.25, 0.0, 0.0]]
    assert cfg.ns == 4 and np.allclose(cfg.csp[:, 2], 0.0)
    assert [e.frame for e in cfg.end_effectors] == ["arm_tool_link"] and [ld.frame for ld in cfg.loads] == [
        "arm_tool_link"
    ]


def test_init_refuses_to_overwrite_and_reports_a_config_that_does_not_load(tmp_path, capsys):
    out = tmp_path / "planner.toml"
    out.write_text("keep me")
    assert main(["init", str(OMMS), "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err and out.read_text() == "keep me"
    # two wheels and no caster span no support polygon: written, the TODO says so, the load
    # error is printed and the exit status is 1
    urdf = tmp_path / "stick.urdf"
    urdf.write_text(
        '<?xml version="1.0"?><robot name="stick">'
        + _link("base", 2.0)
        + "".join(
            _link(f"w{k}", 1.0, sphere(0.1)) + _joint(f"w{k}_joint", "continuous", "base", f"w{k}", f"0 {y} 0", "0 1 0")
            for k, y in ((1, 0.2), (2, -0.2))
        )
        + _link("l1")
        + _joint("j1", "revolute", "base", "l1", "0 0 0.5")
        + "</robot>"
    )
    rc = main(["init", str(urdf), "--out", str(tmp_path / "stick.toml")])
    printed = capsys.readouterr().out
    assert rc == 1 and "does not load yet" in printed and "support" in printed
    text = (tmp_path / "stick.toml").read_text()
    assert "j1 = 0.0  # revolute [-2, 2] rad" in text and "TODO: two wheels span no polygon" in text


def test_init_on_a_urdf_tipqp_refuses(tmp_path, capsys):
    # not a tree of links (a xacro macro file has none): one line, exit 2, nothing written
    macro = tmp_path / "macro.urdf"
    macro.write_text('<?xml version="1.0"?><robot name="m"><joint name="j" type="fixed"/></robot>')
    assert main(["init", str(macro), "--out", str(tmp_path / "m.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "parent link" in err and not (tmp_path / "m.toml").exists()
    # bad mass data (mass 0 with a rotational inertia, which no body has): the proposal is written,
    # its first line says what to fix in the URDF, and the load error is printed (exit 1)
    urdf = tmp_path / "diffbot.urdf"
    urdf.write_text(
        diffbot_urdf().replace(
            '<link name="base_footprint"/>', '<link name="base_footprint">' + _inertial(0.0) + "</link>"
        )
    )
    out = tmp_path / "d.toml"
    assert main(["init", str(urdf), "--out", str(out)]) == 1
    assert "expected 0 on a link of mass 0" in capsys.readouterr().out
    text = out.read_text()
    assert "# TODO: tipqp refuses this URDF as it is; fix it first:" in text and "link base_footprint" in text
    assert 'wheel_joints = ["wheel_left_joint", "wheel_right_joint"]' in text
    # mass 0 with a zero inertia, as published URDFs write a frame, is a massless link: it loads
    massless = _inertial(0.0).replace('"0.01"', '"0"')
    urdf.write_text(
        diffbot_urdf().replace('<link name="base_footprint"/>', f'<link name="base_footprint">{massless}</link>')
    )
    assert main(["init", str(urdf), "--out", str(out), "--force"]) == 0, capsys.readouterr().out
