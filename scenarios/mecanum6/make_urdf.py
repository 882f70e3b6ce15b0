"""Writes mecanum6.urdf: a four-wheel mecanum base carrying one 6-joint arm (tipqp's second example).

    /work/venv/bin/python scenarios/mecanum6/make_urdf.py scenarios/mecanum6/mecanum6.urdf

The numbers are a plausible mid-size mobile manipulator, not a product: a 0.6 x 0.4 x 0.2 m
40 kg base on four 0.05 m mecanum wheels, and an arm with a UR-like layout (pan, three
parallel pitch joints, a wrist yaw and a wrist pitch) of 17 kg. Frame C ("base") has its
origin level with the wheel axles, on the base's vertical centre line; the ground is
z = -0.05 in C. Inertias are those of uniform boxes and cylinders of the stated sizes. The
output is byte-deterministic (fixed formatting, no time stamps).
"""

from __future__ import annotations

import sys
from pathlib import Path

WHEEL_RADIUS = 0.05
WHEEL_CENTRES = {"fl": (0.22, 0.19), "fr": (0.22, -0.19), "rl": (-0.22, 0.19), "rr": (-0.22, -0.19)}

# (name, parent origin xyz, axis, lower, upper, velocity, mass, com xyz in link, box size for inertia)
ARM = [
    ("joint_1", (0.0, 0.0, 0.09), (0, 0, 1), -3.1416, 3.1416, 2.0, 3.7, (0.0, 0.0, 0.0), (0.12, 0.12, 0.12)),
    ("joint_2", (0.0, 0.13, 0.0), (0, 1, 0), -3.1416, 3.1416, 2.0, 8.4, (0.0, 0.0, 0.2125), (0.1, 0.1, 0.425)),
    ("joint_3", (0.0, -0.12, 0.425), (0, 1, 0), -3.1416, 3.1416, 2.5, 2.3, (0.0, 0.0, 0.195), (0.08, 0.08, 0.39)),
    ("joint_4", (0.0, 0.0, 0.39), (0, 1, 0), -3.1416, 3.1416, 3.0, 1.2, (0.0, 0.09, 0.0), (0.07, 0.07, 0.07)),
    ("joint_5", (0.0, 0.09, 0.0), (0, 0, 1), -3.1416, 3.1416, 3.0, 1.2, (0.0, 0.0, 0.09), (0.07, 0.07, 0.07)),
    ("joint_6", (0.0, 0.0, 0.09), (0, 1, 0), -3.1416, 3.1416, 3.0, 0.25, (0.0, 0.04, 0.0), (0.06, 0.06, 0.04)),
]
ARM_MOUNT = (0.15, 0.0, 0.2)
EE_OFFSET = (0.0, 0.12, 0.0)  # tool point beyond joint 6 along its axis


def f(x: float) -> str:
    return repr(float(x))


def vec(v) -> str:
    return " ".join(f(x) for x in v)


def box_inertia(m, size) -> str:
    a, b, c = size
    ixx, iyy, izz = m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12
    return f'<inertia ixx="{f(ixx)}" ixy="0.0" ixz="0.0" iyy="{f(iyy)}" iyz="0.0" izz="{f(izz)}"/>'


def link(name, m=None, com=(0, 0, 0), inertia="") -> str:
    if m is None:
        return f'  <link name="{name}"/>\n'
    return (
        f'  <link name="{name}">\n    <inertial>\n      <origin xyz="{vec(com)}" rpy="0.0 0.0 0.0"/>\n'
        f'      <mass value="{f(m)}"/>\n      {inertia}\n    </inertial>\n  </link>\n'
    )


def joint(name, jtype, parent, child, xyz, axis=None, limit=None) -> str:
    s = f'  <joint name="{name}" type="{jtype}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    s += f'    <origin xyz="{vec(xyz)}" rpy="0.0 0.0 0.0"/>\n'
    if axis is not None:
        s += f'    <axis xyz="{vec(axis)}"/>\n'
    if limit is not None:
        lo, hi, vel = limit
        lims = f'lower="{f(lo)}" upper="{f(hi)}" ' if lo is not None else ""
        s += f'    <limit {lims}effort="100.0" velocity="{f(vel)}"/>\n'
    return s + "  </joint>\n"


def urdf() -> str:
    out = ['<?xml version="1.0"?>\n<robot name="mecanum6">\n']
    out.append(link("base", 40.0, (0.0, 0.0, 0.1), box_inertia(40.0, (0.6, 0.4, 0.2))))
    wheel_m, r = 1.0, WHEEL_RADIUS
    # A solid disc 0.04 m wide: spin axis y.
    i_spin, i_tr = 0.5 * wheel_m * r * r, wheel_m * (3 * r * r + 0.04**2) / 12
    wheel_inertia = f'<inertia ixx="{f(i_tr)}" ixy="0.0" ixz="0.0" iyy="{f(i_spin)}" iyz="0.0" izz="{f(i_tr)}"/>'
    for key, (x, y) in WHEEL_CENTRES.items():
        out.append(
            joint(
                f"wheel_{key}_joint", "continuous", "base", f"wheel_{key}", (x, y, 0.0), (0, 1, 0), (None, None, 20.0)
            )
        )
        out.append(link(f"wheel_{key}", wheel_m, (0, 0, 0), wheel_inertia))
    out.append(joint("arm_mount", "fixed", "base", "arm_base", ARM_MOUNT))
    out.append(link("arm_base"))
    parent = "arm_base"
    for k, (name, xyz, axis, lo, hi, vel, m, com, size) in enumerate(ARM, start=1):
        child = f"link_{k}"
        out.append(joint(name, "revolute", parent, child, xyz, axis, (lo, hi, vel)))
        out.append(link(child, m, com, box_inertia(m, size)))
        parent = child
    out.append(joint("tool_joint", "fixed", parent, "tool", EE_OFFSET))
    out.append(link("tool"))
    out.append("</robot>\n")
    return "".join(out)


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: make_urdf.py OUT.urdf", file=sys.stderr)
        return 2
    Path(argv[1]).write_text(urdf())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
