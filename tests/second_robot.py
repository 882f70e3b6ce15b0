"""A second robot, written by the tests into tmp_path: a different tree than the OMMS.

Four omni wheels at 45/135/225/315 deg under a square support polygon, one 5-joint arm
mounted off-centre whose links have offset mass centres, a fixed (massless) tool link with a
tilted frame as the end-effector (position task) and a load point on the last link.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

WHEEL_RADIUS = 0.05
CONTACT_RADIUS = 0.28
WHEEL_ANGLES = (45.0, 135.0, 225.0, 315.0)

# name, parent, origin xyz, axis, limits (lo, hi), child mass, child mass centre, child inertia diag
ARM = [
    ("arm_1", "trunk", (0.10, 0.05, 0.30), (0, 0, 1), (-2.5, 2.5), 2.0, (0.0, 0.01, 0.05), (0.010, 0.010, 0.004)),
    ("arm_2", "link_1", (0.0, 0.0, 0.10), (0, 1, 0), (-1.6, 1.6), 1.5, (0.15, 0.0, 0.02), (0.002, 0.012, 0.012)),
    ("arm_3", "link_2", (0.30, 0.0, 0.0), (0, 1, 0), (-2.2, 2.2), 1.0, (0.12, 0.01, 0.0), (0.001, 0.006, 0.006)),
    ("arm_4", "link_3", (0.25, 0.0, 0.0), (1, 0, 0), (-3.0, 3.0), 0.5, (0.03, 0.0, 0.01), (0.0005, 0.0006, 0.0006)),
    ("arm_5", "link_4", (0.05, 0.0, 0.0), (0, 0, 1), (-2.8, 2.8), 0.3, (0.02, 0.005, 0.0), (0.0002, 0.0003, 0.0003)),
]


def _inertial(m, c, I):
    return (
        f'    <inertial><origin xyz="{c[0]!r} {c[1]!r} {c[2]!r}" rpy="0 0 0"/><mass value="{m!r}"/>'
        f'<inertia ixx="{I[0]!r}" ixy="0" ixz="0" iyy="{I[1]!r}" iyz="0" izz="{I[2]!r}"/></inertial>\n'
    )


def urdf_text() -> str:
    out = [
        '<?xml version="1.0"?>\n<robot name="quad">\n',
        '  <link name="trunk">\n' + _inertial(20.0, (0.02, -0.01, 0.10), (0.4, 0.5, 0.6)) + "  </link>\n",
    ]
    for i, a in enumerate(WHEEL_ANGLES, start=1):
        th = np.radians(a)
        ax = (float(np.cos(th)), float(np.sin(th)), 0.0)
        p = tuple(CONTACT_RADIUS * v for v in ax)
        out.append(
            f'  <link name="wheel_{i}">\n' + _inertial(1.0, (0.0, 0.0, 0.0), (0.002, 0.001, 0.001)) + "  </link>\n"
        )
        out.append(
            f'  <joint name="wheel_{i}_joint" type="continuous"><parent link="trunk"/><child link="wheel_{i}"/>'
            f'<origin xyz="{p[0]!r} {p[1]!r} 0" rpy="0 0 0"/><axis xyz="{ax[0]!r} {ax[1]!r} 0"/>'
            '<limit effort="50" velocity="10"/></joint>\n'
        )
    for k, (name, parent, xyz, axis, (lo, hi), m, c, I) in enumerate(ARM, start=1):
        out.append(f'  <link name="link_{k}">\n' + _inertial(m, c, I) + "  </link>\n")
        out.append(
            f'  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="link_{k}"/>'
            f'<origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="0 0 0"/><axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
            f'<limit lower="{lo!r}" upper="{hi!r}" effort="20" velocity="1.5"/></joint>\n'
        )
    out.append(
        '  <link name="tool"/>\n  <joint name="tool_joint" type="fixed"><parent link="link_5"/><child link="tool"/>'
        '<origin xyz="0.08 0 0.02" rpy="0 0.3 0.1"/></joint>\n'
    )
    out.append(
        '  <link name="payload"/>\n  <joint name="payload_joint" type="fixed"><parent link="link_5"/>'
        '<child link="payload"/><origin xyz="0.05 0.01 0" rpy="0 0 0"/></joint>\n'
    )
    out.append("</robot>\n")
    return "".join(out)


PLANNER = f"""
[robot]
name = "quad"
urdf = "quad.urdf"
root_link = "trunk"

[base]
type = "omni"
wheel_joints = ["wheel_1_joint", "wheel_2_joint", "wheel_3_joint", "wheel_4_joint"]
wheel_angles_deg = {list(WHEEL_ANGLES)}
wheel_radius = {WHEEL_RADIUS}
contact_radius = {CONTACT_RADIUS}

[joints]
names = ["wheel_1_joint", "wheel_2_joint", "wheel_3_joint", "wheel_4_joint", "arm_1", "arm_2", "arm_3", "arm_4", "arm_5"]
suffixes = ["w1", "w2", "w3", "w4", "a1", "a2", "a3", "a4", "a5"]
acceleration_limits = [6.0, 6.0, 6.0, 6.0, 2.0, 2.0, 2.0, 3.0, 3.0]
range_scale_low = 0.95
range_scale_high = 0.95
velocity_scale = 0.9
acceleration_scale = 0.9

[cost]
W = [0.3, 0.3, 0.3, 0.3, 1.5, 1.2, 1.0, 0.6, 0.5]

[support]
normal = [0.0, 0.0, 1.0]
csp = [[0.2, -0.2, -{WHEEL_RADIUS}], [0.2, 0.2, -{WHEEL_RADIUS}], [-0.2, 0.2, -{WHEEL_RADIUS}], [-0.2, -0.2, -{WHEEL_RADIUS}]]

[control]
sample_time = 0.02

[[end_effector]]
frame = "tool"
suffix = "t"
task = "position"

[[load]]
frame = "payload"
suffix = "p"

[solver]
eps_abs = 1e-10
eps_rel = 1e-10
max_iter = 4000
"""

SCENARIO = """
[scenario]
title = "second robot: reach forward with a growing payload"
model = "planner.toml"
duration = 1.6
tpc = true

[initial]
q_deg = [0.0, 0.0, 0.0, 0.0, 10.0, -20.0, 40.0, 0.0, 0.0]
base_pose = [0.0, 0.0, 0.0]
gravity = [0.0, 0.0, -9.81]

[task]
kind = "reach_plane_x"
target_x = 0.85
period = 1.6
feedback_gain = 1.0

[lambda]
profile = "constant"
value = 0.05

[load]
law = "ramp"
rate = 40.0
"""


def write_second_robot(folder: Path) -> tuple[Path, Path]:
    """Write quad.urdf, planner.toml and scenario.toml into folder; return (config, scenario)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "quad.urdf").write_text(urdf_text())
    (folder / "planner.toml").write_text(PLANNER.lstrip())
    (folder / "scenario.toml").write_text(SCENARIO.lstrip())
    return folder / "planner.toml", folder / "scenario.toml"
