"""`tipqp init URDF`: a commented starter planner.toml from what the URDF says.

Every joint is listed, planned (wheels, then each arm) or locked, with its type and range; the
base geometry is measured from the URDF (tools/urdf_survey.py) and the CSP is the wheel
contacts' hull; what the URDF cannot say (acceleration limits, weights, the load points, a
wheel radius without a collision shape) is marked TODO. The file is then loaded as `tipqp
generate` would, and the first problem left, if any, is printed.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

from ..errors import TipqpError
from ..model.joint_locking import LOCKABLE, unit
from ..model.planner_config import load_planner_config
from .urdf_survey import Survey, Wheel, survey

_BARE = re.compile(r"[A-Za-z0-9_-]+\Z")
WHEEL_ACC = 5.0  # rad/s^2, TODO in the file: the URDF has no acceleration limits
ARM_ACC = 2.0
WHEEL_W = 0.25
ARM_W = 1.0
CSP_MARGIN = 0.02  # m


def init_config(urdf: Path, out: Path, force: bool = False) -> tuple[Survey, str | None]:
    """Write the starter config; return the survey and the first load error (None: it loads)."""
    urdf = Path(urdf)
    if not urdf.is_file():
        raise TipqpError(urdf, None, "a URDF file", "no such file")
    out = Path(out)
    if out.exists() and not force:
        raise TipqpError(out, None, "a file that does not exist yet (or --force)", "an existing file")
    s = survey(urdf.resolve())
    text = render(s, os.path.relpath(urdf.resolve(), out.resolve().parent))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    try:
        load_planner_config(out)
    except TipqpError as exc:
        return s, str(exc).splitlines()[0]
    return s, None


def _q(s: str) -> str:
    return json.dumps(s)


def _key(s: str) -> str:
    return s if _BARE.match(s) else json.dumps(s)


def _num(v: float) -> str:
    return repr(float(v))


def _len(v: float) -> str:
    """A length measured from the URDF, to 1e-9 m (the config checks it to 1e-6 m)."""
    return repr(round(float(v), 9) + 0.0)


def _deg(v: float) -> str:
    return repr(round(float(v) % 360.0, 6) % 360.0 + 0.0)


def _range(s: Survey, name: str) -> str:
    j = s.joints[name]
    if j.type == "continuous":
        return "continuous"
    return f"{j.type} [{j.lower:.6g}, {j.upper:.6g}] {unit(j.type)}"


def _base(s: Survey) -> tuple[str, list[Wheel], list[str]]:
    """The [base] table, the wheels in planner order and the wheel suffixes."""
    ws = s.wheels
    lines: list[str] = []
    radius = [w.radius for w in ws]
    axes_y = all(abs(w.axis[0]) <= 1e-6 and abs(abs(w.axis[1]) - 1.0) <= 1e-6 for w in ws)
    radial = all(
        abs(w.axis[0] * w.centre[1] - w.axis[1] * w.centre[0]) <= 1e-6
        and w.axis[0] * w.centre[0] + w.axis[1] * w.centre[1] > 0
        for w in ws
    )
    if not ws or any(r is None for r in radius):
        lines += [
            'type = "fixed"  # TODO: no drive wheels found (continuous joints on C with a wheel-like collision',
            "#   shape or name); a legged robot is planned as a fixed stance (legs locked, CSP at the feet)",
        ]
        return "\n".join(lines), [], []
    r0 = float(ws[0].radius)  # type: ignore[arg-type]
    shown = _len(r0) if "ESTIMATED" not in ws[0].radius_from else repr(round(r0, 4))
    rline = [f"wheel_radius = {shown}  # m: {ws[0].radius_from}"]
    if any(abs(float(r) - float(ws[0].radius)) > 1e-9 for r in radius):  # type: ignore[arg-type]
        rline.append("# TODO: the wheels' radii differ: " + ", ".join(f"{w.joint} {w.radius:.6g}" for w in ws))
    if "ESTIMATED" in ws[0].radius_from:
        rline.append("# TODO: check the radius: the URDF gives no collision cylinder or sphere for the wheels")
    if len(ws) == 2 and axes_y:
        left, right = sorted(ws, key=lambda w: -w.centre[1])
        order = [left, right]
        lines += [
            'type = "differential"',
            f"wheel_joints = [{_q(left.joint)}, {_q(right.joint)}]  # [left, right]",
            *rline,
            f"track_width = {_len(left.centre[1] - right.centre[1])}  # m, between the wheel centres",
            f"axle_x = {_len(left.centre[0])}  # m, the axle's x in C",
        ]
        bad = [w.joint for w in order if w.axis[1] < 0]
        if bad:
            lines.append(f"# TODO: {', '.join(bad)} spin about -y of C; tipqp needs +y (forward for a positive rate)")
        return "\n".join(lines), order, ["wl", "wr"]
    if len(ws) >= 3 and radial:
        angles = [math.degrees(math.atan2(w.axis[1], w.axis[0])) for w in ws]
        d = [w.axis[0] * w.centre[0] + w.axis[1] * w.centre[1] for w in ws]
        lines += [
            'type = "omni"',
            "wheel_joints = [" + ", ".join(_q(w.joint) for w in ws) + "]",
            "wheel_angles_deg = [" + ", ".join(_deg(a) for a in angles) + "]  # radial spin axes in C",
            *rline,
            f"contact_radius = {_len(d[0])}  # m, wheel centres from C along their axes",
        ]
        if max(d) - min(d) > 1e-9:
            lines.append("# TODO: the wheels are at different distances from C: " + ", ".join(f"{v:.6g}" for v in d))
        return "\n".join(lines), ws, [f"w{i + 1}" for i in range(len(ws))]
    if len(ws) == 4 and axes_y:
        lines += [
            'type = "mecanum"',
            "wheel_joints = [" + ", ".join(_q(w.joint) for w in ws) + "]",
            "wheel_positions = [" + ", ".join(f"[{_len(w.centre[0])}, {_len(w.centre[1])}]" for w in ws) + "]",
            "roller_angles_deg = ["
            + ", ".join("45.0" if w.centre[0] * w.centre[1] > 0 else "-45.0" for w in ws)
            + "]  # TODO: the rollers are not in the URDF; the usual X layout",
            *rline,
        ]
        return "\n".join(lines), ws, [f"w{i + 1}" for i in range(len(ws))]
    lines += [
        'type = "fixed"  # TODO: wheels found but no known layout (differential, omni, mecanum): '
        + ", ".join(w.joint for w in ws),
    ]
    return "\n".join(lines), [], []


def render(s: Survey, urdf_rel: str) -> str:
    base, wheels, wsuf = _base(s)
    planned: list[tuple[str, str, float, float, str]] = []  # name, suffix, acc, W, note
    for w, suf in zip(wheels, wsuf):
        planned.append((w.joint, suf, WHEEL_ACC, WHEEL_W, "wheel"))
    for arm in s.arms:
        for k, j in enumerate(arm.joints, start=1):
            planned.append((j, f"{arm.side}{k}", ARM_ACC, ARM_W, f"arm {arm.side}"))
    names = {p[0] for p in planned}
    locked = [n for n, j in s.joints.items() if j.type != "fixed" and n not in names]
    on_the_way = {j for arm in s.arms for j in arm.on_the_way}
    mass = sum(s.masses.values())
    out = [
        f"# Starter planner configuration written by `tipqp init {s.urdf.name}` (a proposal: read every",
        '# line; TODO marks what the URDF cannot say). Fields: docs/model.md, "Planner configuration".',
        f"# {s.urdf.name}: {len(s.joints)} joints, {sum(j.type != 'fixed' for j in s.joints.values())} movable; "
        f"total mass {f'{mass:.6g} kg' if not s.urdf_problem else 'unknown'}; {len(wheels)} drive wheels, "
        f"{len(s.arms)} arms found.",
        *([f"# TODO: tipqp refuses this URDF as it is; fix it first: {s.urdf_problem}"] if s.urdf_problem else []),
        "",
        "[robot]",
        f"name = {_q(s.robot_name)}  # C symbol prefix: tipqp_{s.robot_name}_*",
        f"urdf = {_q(urdf_rel)}  # relative to this file",
        f"root_link = {_q(s.root)}  # frame C: the URDF's root link",
        "",
        "[base]",
        base,
        "",
        "[joints]",
        "# Planner order: the wheels first, then each arm. Position and velocity limits come from the URDF.",
        "names = [",
    ]
    for n, _, _, _, note in planned:
        out.append(f"  {_q(n)},  # {note}: {_range(s, n)}")
    out += ["]", "suffixes = [" + ", ".join(_q(p[1]) for p in planned) + "]"]
    out.append(
        "# TODO: acceleration limits (rad/s^2, m/s^2 for prismatic joints): the URDF has none; these are placeholders"
    )
    out.append("acceleration_limits = [" + ", ".join(_num(p[2]) for p in planned) + "]")
    out += [
        "range_scale_low = 0.95    # l (eq. 31)",
        "range_scale_high = 0.95   # h (eq. 31)",
        "velocity_scale = 0.9      # beta (eq. 32)",
        "acceleration_scale = 0.9  # gamma (eq. 33)",
        "",
        "[joints.locked]",
        "# Every other movable joint, held at 0 clamped into its range (rad, or m for prismatic joints).",
        "# To plan one, move it into joints.names (with a suffix, an acceleration limit and a weight).",
    ]
    for n in locked:
        jtype = s.joints[n].type
        if jtype not in LOCKABLE:
            out.append(f"# TODO: {n} is a {jtype} joint: tipqp can neither plan nor lock it")
            continue
        why = "  (between C and an arm: plan it to use it)" if n in on_the_way else ""
        out.append(f"{_key(n)} = {_num(s.lock_value(n))}  # {_range(s, n)}{why}")
    out += [
        "",
        "[cost]",
        "# TODO: W of eq. 39, the weight of each joint rate (placeholders: wheels cheap, arms 1)",
        "W = [" + ", ".join(_num(p[3]) for p in planned) + "]",
        "",
        "[support]",
        "normal = [0.0, 0.0, 1.0]  # the ground, parallel to C's xy plane",
    ]
    if wheels:
        out += ['csp = "wheels"  # the convex hull of the wheel contacts (measured from the URDF) ...']
        if s.extra_contacts:
            out.append("extra_contacts = [  # lowest points of spheres touching the ground (casters)")
            for link, p in s.extra_contacts:
                out.append(f"  [{_len(p[0])}, {_len(p[1])}, {_len(p[2])}],  # {link}")
            out.append("]")
        elif len(wheels) < 3:
            out.append("# TODO: two wheels span no polygon: add support.extra_contacts (casters) [[x, y, z], ...] in C")
        out.append(f"csp_margin = {_num(CSP_MARGIN)}  # ... moved this far inwards (m). TODO: choose the margin")
    else:
        out += [
            "# TODO: the support polygon's vertices in C, counter-clockwise seen from +z (a placeholder square)",
            "csp = [[0.2, -0.2, 0.0], [0.2, 0.2, 0.0], [-0.2, 0.2, 0.0], [-0.2, -0.2, 0.0]]",
        ]
    out += ["", "[control]", "sample_time = 0.025  # s", ""]
    for arm in s.arms:
        ee = arm.ee_candidates[0]
        out += [
            "[[end_effector]]",
            f"frame = {_q(ee)}  # links fixed to {arm.joints[-1]}: {', '.join(arm.ee_candidates[:6])}",
            f"suffix = {_q(arm.side)}",
            'task = "pose"  # "pose" (6-D), "position" (3-D) or "none"',
            "",
        ]
    if not s.arms:
        out += [
            "# TODO: no arm found (a run of >= 6 revolute joints); name the frame to track",
            "[[end_effector]]",
            f"frame = {_q(s.root)}",
            'suffix = "e"',
            'task = "none"',
            "",
        ]
    for arm in s.arms:
        out += [
            "[[load]]  # TODO: where the payload's weight acts (a frame of the URDF)",
            f"frame = {_q(arm.ee_candidates[0])}",
            f"suffix = {_q(arm.side)}",
            "",
        ]
    out += ["[solver]", 'backend = "daqp"', "eps_abs = 1e-10", "eps_rel = 1e-10", "max_iter = 4000", ""]
    return "\n".join(out)
