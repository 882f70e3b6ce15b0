"""Small URDFs for the support-geometry tests, written into tmp_path: a differential base whose
URDF root is on the ground (base_footprint, base_link at axle height, the published layout of
the issue-15 robot: wheel radius 0.0985 m, track 0.4044 m) and a quadruped with an arm."""

from __future__ import annotations

from pathlib import Path

R_WHEEL, TRACK = 0.0985, 0.4044


def _inertial(m: float, z: float = 0.0) -> str:
    i = 0.01 * m
    return (
        f'<inertial><origin xyz="0 0 {z!r}" rpy="0 0 0"/><mass value="{m!r}"/>'
        f'<inertia ixx="{i!r}" ixy="0" ixz="0" iyy="{i!r}" iyz="0" izz="{i!r}"/></inertial>'
    )


def _joint(name, jtype, parent, child, xyz, axis="0 0 1", rpy="0 0 0", limits=True) -> str:
    lim = (
        '<limit lower="-1.5" upper="1.5" effort="50" velocity="2"/>' if limits else '<limit effort="50" velocity="20"/>'
    )
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/>' + ("" if jtype == "fixed" else f'<axis xyz="{axis}"/>{lim}') + "</joint>\n"
    )


def differential_urdf(right_axis: str = "0 1 0", suspension: bool = False) -> str:
    out = ['<?xml version="1.0"?>\n<robot name="diff">\n', '<link name="base_footprint"/>\n']
    out.append(_joint("footprint_joint", "fixed", "base_footprint", "base_link", f"0 0 {R_WHEEL!r}"))
    # a published URDF's mesh, by a package path not installed here (Pinocchio's geometry parser refuses it)
    mesh = '<collision><geometry><mesh filename="package://absent/base.stl"/></geometry></collision>'
    out.append(f'<link name="base_link">{_inertial(25.0, 0.15)}{mesh}</link>\n')
    for side, y, axis in (("left", TRACK / 2, "0 1 0"), ("right", -TRACK / 2, right_axis)):
        parent = "base_link"
        if suspension:
            out.append(_joint(f"suspension_{side}", "revolute", "base_link", f"hub_{side}", f"0 {y!r} 0", "1 0 0"))
            out.append(f'<link name="hub_{side}">{_inertial(0.5)}</link>\n')
            parent, xyz = f"hub_{side}", "0 0 0"
        else:
            xyz = f"0 {y!r} 0"
        out.append(_joint(f"wheel_{side}_joint", "continuous", parent, f"wheel_{side}", xyz, axis, limits=False))
        out.append(
            f'<link name="wheel_{side}">{_inertial(1.0)}<collision><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>'
            f'<geometry><cylinder radius="{R_WHEEL!r}" length="0.04"/></geometry></collision></link>\n'
        )
    for name, x, y in (("caster_left", -0.25, 0.15), ("caster_right", -0.25, -0.15)):
        out.append(_joint(f"{name}_joint", "fixed", "base_link", name, f"{x} {y} -0.07"))
        out.append(
            f'<link name="{name}"><collision><geometry><sphere radius="0.0285"/></geometry></collision></link>\n'
        )
    out.append(_joint("arm_1", "revolute", "base_link", "arm_link_1", "0.1 0 0.5"))
    out.append(f'<link name="arm_link_1">{_inertial(2.0, 0.1)}</link>\n')
    out.append(_joint("arm_2", "revolute", "arm_link_1", "arm_link_2", "0 0 0.2", "0 1 0"))
    out.append(f'<link name="arm_link_2">{_inertial(1.0, 0.15)}</link>\n')
    out.append(_joint("tool_joint", "fixed", "arm_link_2", "tool", "0 0 0.3"))
    out.append('<link name="tool"/>\n</robot>\n')
    return "".join(out)


DIFFERENTIAL_TOML = """[robot]
name = "diff"
urdf = "diff.urdf"
root_link = "{root}"

[base]
type = "differential"
wheel_joints = {wheels}
wheel_radius = {radius}
track_width = {track}
axle_x = {axle_x}

[joints]
names = {names}
suffixes = ["wl", "wr", "a1", "a2"]
{locked}acceleration_limits = [5.0, 5.0, 2.0, 2.0]
range_scale_low = 0.95
range_scale_high = 0.95
velocity_scale = 0.9
acceleration_scale = 0.9

[cost]
W = [0.3, 0.3, 1.0, 1.0]

[support]
normal = {normal}
{support}

[control]
sample_time = 0.025

[[end_effector]]
frame = "tool"
suffix = "t"
task = "position"
"""


def write_differential(folder: Path, urdf: str | None = None, **fields) -> Path:
    """The differential robot and its config; fields override the config's defaults (as TOML text)."""
    (folder / "diff.urdf").write_text(urdf or differential_urdf())
    values = dict(
        root="base_footprint",
        wheels='["wheel_left_joint", "wheel_right_joint"]',
        names='["wheel_left_joint", "wheel_right_joint", "arm_1", "arm_2"]',
        radius=repr(R_WHEEL),
        track=repr(TRACK),
        axle_x="0.0",
        locked="",
        normal="[0.0, 0.0, 1.0]",
        support='csp = "wheels"\nextra_contacts = [[-0.25, 0.15, 0.0], [-0.25, -0.15, 0.0]]\ncsp_margin = 0.02',
    )
    values.update(fields)
    (folder / "planner.toml").write_text(DIFFERENTIAL_TOML.format(**values))
    return folder / "planner.toml"


LEGS = [
    (f"hip_{c}", f"knee_{c}", x, y)
    for c, x, y in (("fl", 0.2, 0.15), ("fr", 0.2, -0.15), ("rl", -0.2, 0.15), ("rr", -0.2, -0.15))
]
FOOT_Z = -0.42  # the sphere feet's lowest points with straight legs


def quadruped_urdf() -> str:
    out = ['<?xml version="1.0"?>\n<robot name="quad">\n', f'<link name="trunk">{_inertial(12.0)}</link>\n']
    for hip, knee, x, y in LEGS:
        c = hip[4:]
        out.append(_joint(hip, "revolute", "trunk", f"thigh_{c}", f"{x} {y} 0", "0 1 0"))
        out.append(f'<link name="thigh_{c}">{_inertial(1.0, -0.1)}</link>\n')
        out.append(_joint(knee, "revolute", f"thigh_{c}", f"shank_{c}", "0 0 -0.2", "0 1 0"))
        out.append(f'<link name="shank_{c}">{_inertial(0.5, -0.1)}</link>\n')
        out.append(_joint(f"foot_{c}_joint", "fixed", f"shank_{c}", f"foot_{c}", "0 0 -0.2"))
        out.append(
            f'<link name="foot_{c}"><collision><geometry><sphere radius="0.02"/></geometry></collision></link>\n'
        )
    out.append(_joint("arm_1", "revolute", "trunk", "arm_link_1", "0.1 0 0.1"))
    out.append(f'<link name="arm_link_1">{_inertial(1.0, 0.1)}</link>\n')
    out.append(_joint("arm_2", "revolute", "arm_link_1", "arm_link_2", "0 0 0.2", "0 1 0"))
    out.append(f'<link name="arm_link_2">{_inertial(0.5, 0.15)}</link>\n')
    out.append(_joint("tool_joint", "fixed", "arm_link_2", "tool", "0 0 0.3"))
    out.append('<link name="tool"/>\n</robot>\n')
    return "".join(out)


BASES = {
    "planar": 'type = "planar"\nvelocity_limits = [0.5, 0.5, 1.0]',
    "fixed": 'type = "fixed"',
    # two leg joints posing as the wheels of a differential base
    "differential": 'type = "differential"\nwheel_joints = ["hip_fl", "hip_fr"]\nwheel_radius = 0.02\ntrack_width = 0.3',
}


def write_quadruped(folder: Path, legs_locked: bool, base: str = "planar") -> Path:
    """A base (BASES) on four legs; the legs planned or locked straight (a fixed stance)."""
    (folder / "quad.urdf").write_text(quadruped_urdf())
    legs = [j for hip, knee, _, _ in LEGS for j in (hip, knee)]
    if base == "differential":
        legs = ["hip_fl", "hip_fr"] + [j for j in legs if j not in ("hip_fl", "hip_fr")]
    names = (["base_vx", "base_vy", "base_wz"] if base == "planar" else []) + ([] if legs_locked else legs)
    names += ["arm_1", "arm_2"]
    locked = "locked = { " + ", ".join(f"{j} = 0.0" for j in legs) + " }\n" if legs_locked else ""
    n = len(names)
    base_table = BASES[base]
    csp = [[0.2, -0.15, FOOT_Z], [0.2, 0.15, FOOT_Z], [-0.2, 0.15, FOOT_Z], [-0.2, -0.15, FOOT_Z]]
    (folder / "planner.toml").write_text(
        f"""[robot]
name = "quad"
urdf = "quad.urdf"
root_link = "trunk"

[base]
{base_table}

[joints]
names = {names!r}
suffixes = {[f"j{i}" for i in range(n)]!r}
{locked}acceleration_limits = {[2.0] * n!r}
range_scale_low = 0.95
range_scale_high = 0.95
velocity_scale = 0.9
acceleration_scale = 0.9

[cost]
W = {[1.0] * n!r}

[support]
normal = [0.0, 0.0, 1.0]
csp = {csp!r}

[control]
sample_time = 0.025

[[end_effector]]
frame = "tool"
suffix = "t"
task = "position"
"""
    )
    return folder / "planner.toml"
