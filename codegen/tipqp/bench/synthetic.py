"""Synthetic robots for the growth study: the OMMS's omni base (trunk and three wheels as in
scenarios/omms/omms.urdf) carrying two serial arms of n revolute joints each, and CSPs with k
edges. Each arm has the same reach (0.8 m) and mass (8 kg) whatever n, split evenly over its
links; axes cycle z, y, x so every n >= 6 arm is redundant for a 6-D pose task."""

from __future__ import annotations

from pathlib import Path

import numpy as np

ARM_LENGTH, ARM_MASS = 0.8, 8.0
AXES = ("0 0 1", "0 1 0", "1 0 0")
WHEEL_R, CONTACT_R = 0.06, 0.30


def _f(x) -> str:
    return repr(float(x))


def _inertial(mass: float, z: float, ixx: float, izz: float) -> str:
    return (
        f'    <inertial>\n      <origin xyz="0 0 {_f(z)}" rpy="0 0 0"/>\n      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(ixx)}" iyz="0" izz="{_f(izz)}"/>\n    </inertial>\n'
    )


def urdf(n: int, name: str) -> str:
    out = [
        '<?xml version="1.0"?>',
        f"<!-- tipqp bench: omni base + two {n}-joint arms (synthetic). -->",
        f'<robot name="{name}">',
        '  <link name="trunk">',
        _inertial(60.0, 0.6, 8.55, 2.7).rstrip("\n"),
        "  </link>",
    ]
    for w in range(3):
        a = 2.0 * np.pi * w / 3.0
        out += [
            f'  <joint name="wheel_{w + 1}_joint" type="continuous">',
            '    <parent link="trunk"/>',
            f'    <child link="wheel_{w + 1}"/>',
            f'    <origin xyz="{_f(CONTACT_R * np.cos(a))} {_f(CONTACT_R * np.sin(a))} 0" rpy="0 {_f(np.pi / 2)} {_f(a)}"/>',
            '    <axis xyz="0 0 1"/>',
            '    <limit effort="100" velocity="8"/>',
            "  </joint>",
            f'  <link name="wheel_{w + 1}">',
            _inertial(1.6, 0.0, 0.0017, 0.0031).rstrip("\n"),
            "  </link>",
        ]
    seg, m = ARM_LENGTH / n, ARM_MASS / n
    for side, y in (("left", 0.2), ("right", -0.2)):
        parent = "trunk"
        for j in range(n):
            link = f"{side}_link_{j + 1}"
            z0 = 0.4 if j == 0 else seg
            out += [
                f'  <joint name="{side}_joint_{j + 1}" type="revolute">',
                f'    <parent link="{parent}"/>',
                f'    <child link="{link}"/>',
                f'    <origin xyz="{0.07 if j == 0 else 0.0} {y if j == 0 else 0.0} {_f(z0)}" rpy="0 0 0"/>',
                f'    <axis xyz="{AXES[j % 3]}"/>',
                '    <limit lower="-2.5" upper="2.5" effort="100" velocity="2"/>',
                "  </joint>",
                f'  <link name="{link}">',
                _inertial(m, seg / 2.0, m * seg * seg / 12.0 + 1e-4, 1e-4).rstrip("\n"),
                "  </link>",
            ]
            parent = link
        for frame, z in (("ee", seg), ("load", seg / 2.0)):
            out += [
                f'  <joint name="{side}_{frame}_joint" type="fixed">',
                f'    <parent link="{parent}"/>',
                f'    <child link="{side}_{frame}"/>',
                f'    <origin xyz="0 0 {_f(z)}" rpy="0 0 0"/>',
                "  </joint>",
                f'  <link name="{side}_{frame}"/>',
            ]
    out.append("</robot>")
    return "\n".join(out) + "\n"


def csp(k: int, radius: float = 0.25) -> np.ndarray:
    """A regular k-gon inside the wheel contacts, counter-clockwise from +z, on z = -wheel radius."""
    a = 2.0 * np.pi * np.arange(k) / k
    return np.stack([radius * np.cos(a), radius * np.sin(a), np.full(k, -WHEEL_R)], axis=1)


def _vec(v) -> str:
    return "[" + ", ".join(repr(float(x)) if not isinstance(x, str) else f'"{x}"' for x in v) + "]"


def planner_toml(n: int, k: int, name: str, urdf_name: str) -> str:
    joints = [f"wheel_{w}_joint" for w in (1, 2, 3)] + [
        f"{s}_joint_{j}" for s in ("left", "right") for j in range(1, n + 1)
    ]
    suffixes = ["w1", "w2", "w3"] + [f"{s[0]}{j}" for s in ("left", "right") for j in range(1, n + 1)]
    W = [0.25] * 3 + [1.0] * (2 * n)
    acc = [5.0] * 3 + [2.0] * (2 * n)
    c = csp(k)
    return "\n".join(
        [
            f"# tipqp bench: synthetic robot, {n} joints per arm, CSP with {k} edges.",
            "[robot]",
            f'name = "{name}"',
            f'urdf = "{urdf_name}"',
            'root_link = "trunk"',
            "",
            "[base]",
            'type = "omni"',
            'wheel_joints = ["wheel_1_joint", "wheel_2_joint", "wheel_3_joint"]',
            "wheel_angles_deg = [0.0, 120.0, 240.0]",
            f"wheel_radius = {WHEEL_R}",
            f"contact_radius = {CONTACT_R}",
            "",
            "[joints]",
            f"names = {_vec(joints)}",
            f"suffixes = {_vec(suffixes)}",
            f"acceleration_limits = {_vec(acc)}",
            "range_scale_low = 0.95",
            "range_scale_high = 0.95",
            "velocity_scale = 0.9",
            "acceleration_scale = 0.9",
            "",
            "[cost]",
            f"W = {_vec(W)}",
            "",
            "[support]",
            "normal = [0.0, 0.0, 1.0]",
            "csp = [" + ", ".join(_vec(v) for v in c) + "]",
            "",
            "[control]",
            "sample_time = 0.025",
            "",
            '[[end_effector]]\nframe = "left_ee"\nsuffix = "l"\ntask = "pose"\n',
            '[[end_effector]]\nframe = "right_ee"\nsuffix = "r"\ntask = "pose"\n',
            '[[load]]\nframe = "left_load"\nsuffix = "l"\n',
            '[[load]]\nframe = "right_load"\nsuffix = "r"\n',
            "[solver]",
            "eps_abs = 1e-10",
            "eps_rel = 1e-10",
            "max_iter = 4000",
            "",
        ]
    )


def q0(n: int) -> np.ndarray:
    """A bent, non-singular start: every second arm joint at +-0.3 rad (mirrored between the arms)."""
    arm = np.array([0.3 if j % 2 else 0.0 for j in range(n)])
    return np.concatenate([np.zeros(3), arm, -arm])


def write_robot(folder: Path, n: int, k: int) -> Path:
    """Writes folder/robot.urdf and folder/planner.toml; returns the planner config path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    name = f"syn{n}e{k}"
    (folder / "robot.urdf").write_text(urdf(n, name))
    (folder / "planner.toml").write_text(planner_toml(n, k, name, "robot.urdf"))
    return folder / "planner.toml"
