"""The mecanum6 robot with the joints a published mobile manipulator brings along, written into
tmp_path: a prismatic torso lift carrying a head, two hands of finger joints on the tool flange
and a caster. Used by the locking and the joint-unit tests."""

from __future__ import annotations

import re
from pathlib import Path

from tipqp.paths import repo_root

SRC = repo_root() / "scenarios" / "mecanum6"
WHEELS = ["wheel_fl_joint", "wheel_fr_joint", "wheel_rl_joint", "wheel_rr_joint"]
ARM = ["joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6"]
LIFT = ("torso_lift", 0.0, 0.35)  # prismatic, m
HEAD = ("head_pan", -1.2, 1.2)  # revolute, rad
# finger joints of each hand (revolute): name -> (lower, upper) rad
FINGERS = {f"hand_{side}_finger_{k}": (lo, 1.4) for side, lo in (("left", 0.0), ("right", 0.1)) for k in range(1, 5)}
FINGERS["hand_left_thumb"] = (-0.6, 0.6)
CASTER = "caster_swivel"  # continuous


def _inertial(m: float) -> str:
    return (
        f'<inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="{m!r}"/>'
        '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>'
    )


def _joint(name, jtype, parent, child, xyz, axis, lim=None, velocity=1.0) -> str:
    limit = f'<limit effort="50" velocity="{velocity!r}"' + (
        f' lower="{lim[0]!r}" upper="{lim[1]!r}"/>' if lim else "/>"
    )
    return (
        f'  <joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>{limit}</joint>\n'
        f'  <link name="{child}">{_inertial(0.05 if "finger" in name or "thumb" in name else 2.0)}</link>\n'
    )


def urdf_text() -> str:
    extra = _joint(LIFT[0], "prismatic", "base", "torso", "-0.1 0 0.2", "0 0 1", LIFT[1:], velocity=0.1)
    extra += _joint(HEAD[0], "revolute", "torso", "head", "0 0 0.3", "0 0 1", HEAD[1:])
    extra += _joint(CASTER, "continuous", "base", "caster", "-0.25 0 -0.02", "0 0 1")
    for k, (name, lim) in enumerate(FINGERS.items()):
        extra += _joint(name, "revolute", "link_6", f"{name}_link", f"0.02 {0.01 * k!r} 0.05", "0 1 0", lim)
    text = (SRC / "mecanum6.urdf").read_text()
    return text.replace("</robot>", extra + "</robot>")


def write_config(tmp_path: Path, joints_extra: str = "", locked: str = "", names=None) -> Path:
    """planner.toml for the lift robot: wheels and arm planned (plus `names`' extra joints),
    `joints_extra` appended to [joints], `locked` the body of a [joints.locked] table."""
    (tmp_path / "lift.urdf").write_text(urdf_text())
    planned = WHEELS + ARM + list(names or [])
    n = len(planned)
    text = (SRC / "planner.toml").read_text()
    text = text.replace('name = "mecanum6"', 'name = "lift"').replace('urdf = "mecanum6.urdf"', 'urdf = "lift.urdf"')
    text = re.sub(r"names = \[[^\]]*\]", f"names = {planned!r}", text, count=1)
    suffixes = [f"w{i + 1}" for i in range(4)] + [f"a{i + 1}" for i in range(6)] + [f"x{i + 1}" for i in range(n - 10)]
    text = re.sub(r"suffixes = \[[^\]]*\]", f"suffixes = {suffixes!r}", text, count=1)
    text = re.sub(r"acceleration_limits = \[[^\]]*\]", f"acceleration_limits = {[3.0] * n!r}", text, count=1)
    text = re.sub(r"W = \[[^\]]*\]", f"W = {[1.0] * n!r}", text, count=1)
    text = text.replace("acceleration_scale = 0.9\n", "acceleration_scale = 0.9\n" + joints_extra + "\n", 1)
    if locked:
        text = text.replace("\n[cost]", f"\n[joints.locked]\n{locked}\n\n[cost]", 1)
    p = tmp_path / "planner.toml"
    p.write_text(text)
    return p
