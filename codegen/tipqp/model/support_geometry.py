"""Frame C and the support geometry of planner.toml checked against the URDF (issue 15).

Frame C is the free flyer's body, and the exporter puts the free flyer on the URDF's root link,
so `robot.root_link` must name that link: any other link would silently be ignored (issue 15:
a support plane 0.0985 m below the ground, the ZMP off by 10.6 mm).

The wheels are measured in C from the URDF: each wheel joint's origin (its centre), its spin
axis, and its radius from a <collision> cylinder (along the spin axis) or sphere on the wheel
link. The typed base geometry (order, angles, positions, track, axle, radius, axis sign) must
agree with them within TOL_M metres and TOL_AXIS (unit axis components); the wheel contacts are
the measured centres r below along z of C. Extra contacts and an explicit CSP whose normal is
the wheel plane's must lie on that plane: they are refused, never projected.

A joint the planner moves must not carry a support contact: the CSP is rigid in C. A planned
joint that brings any link it moves within CLEARANCE_M of the support plane (or below it) at
the reference pose (every planned joint at 0 clamped into its URDF range, locked joints at
their values) is a leg, and refused; a legged robot is planned as a fixed stance with its legs
in joints.locked and the CSP typed at its feet (docs/model.md, "Frame C and the support").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import TipqpError
from . import exact
from .urdf_tree import UrdfTree

TOL_M = 1e-6  # m: typed lengths vs the URDF's
TOL_AXIS = 1e-6  # unit spin axis components (about 1e-6 rad)
CLEARANCE_M = 0.05  # m above the support plane that a link moved by a planned joint must keep


@dataclass(frozen=True)
class Wheel:
    joint: str
    centre: list[float]  # joint origin in C (m)
    axis: list[float]  # unit spin axis in C
    radius: float | None  # of its collision cylinder or sphere, None when it has none
    shape: str  # which collision shape gave the radius


def check_root_link(path: Path, tree: UrdfTree, root_link: str) -> None:
    if root_link == tree.root:
        return
    chain = tree.chain(root_link)
    kinds = {tree.joints[j].type for j in chain}
    how = "fixed joints" if kinds == {"fixed"} else "joints " + ", ".join(sorted(kinds))
    raise TipqpError(
        path,
        "robot.root_link",
        f"the root link of {tree.file.name}, '{tree.root}' (frame C carries the free flyer, which the "
        "exporter puts on the URDF's root)",
        f"'{root_link}', {len(chain)} {how} below it",
        hint=f'root_link = "{tree.root}": the wheels and the support plane are then measured in that frame',
    )


def measure_wheels(path: Path, tree: UrdfTree, wheels: list[str], locked: dict[str, float]) -> list[Wheel]:
    """Each wheel joint's centre, axis and radius in C; a wheel moved by a planned joint is refused."""
    out = []
    for i, w in enumerate(wheels):
        j = tree.joints[w]
        for above in tree.chain(j.parent):
            if tree.joints[above].type != "fixed" and above not in locked:
                raise TipqpError(
                    path,
                    f"base.wheel_joints[{i}]",
                    f"a wheel mounted rigidly on C (only fixed or locked joints between {tree.root} and it)",
                    f"{w} moved by the planned joint {above}",
                )
        _, centre, axis = tree.joint_frame(w, locked)
        radius, shape = _collision_radius(tree, j.child, j.axis)
        out.append(Wheel(w, centre, axis, radius, shape))
    return out


def _collision_radius(tree: UrdfTree, link: str, axis_local) -> tuple[float | None, str]:
    """The largest collision cylinder coaxial with the spin axis, or sphere, of the wheel link."""
    a = np.asarray(axis_local, float) / math.sqrt(sum(c * c for c in axis_local))
    best, shape = None, ""
    for k, s in enumerate(tree.shapes.get(link, [])):
        if s.kind == "cylinder":
            R = _rpy_matrix(s.rpy)
            if abs(abs(float(R[:, 2] @ a)) - 1.0) > TOL_AXIS:
                continue  # a cylinder across the spin axis is no tyre
        elif s.kind != "sphere":
            continue
        if best is None or s.radius > best:
            best, shape = s.radius, f"collision {s.kind} #{k + 1}"
    return best, shape


def _rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _fmt(v) -> str:
    return "(" + ", ".join(f"{float(c):.6g}" for c in v) + ")"


def check_base_geometry(path: Path, tree: UrdfTree, info: dict, measured: list[Wheel]) -> None:
    """The typed [base] geometry against the measured wheels (one mistake, one line)."""
    urdf = tree.file.name
    r = info["wheel_radius"]
    for w in measured:
        if w.radius is not None and abs(w.radius - r) > TOL_M:
            raise TipqpError(
                path, "base.wheel_radius", f"{w.radius:.6g} m, the {w.shape} of {w.joint}'s link in {urdf}", r
            )
    z = [w.centre[2] for w in measured]
    if max(z) - min(z) > TOL_M:
        k = int(np.argmax(np.abs(np.array(z) - z[0])))
        raise TipqpError(
            path,
            f"base.wheel_joints[{k}]",
            f"wheel centres at one height in C (the ground is parallel to C's xy plane), like {measured[0].joint} "
            f"at z = {z[0]:.6g} m",
            f"{measured[k].joint} at z = {z[k]:.6g} m in {urdf}",
        )
    for i, w in enumerate(measured):
        if abs(w.axis[2]) > TOL_AXIS:
            raise TipqpError(
                path,
                f"base.wheel_joints[{i}]",
                "a wheel spinning about an axis in the xy plane of C",
                f"{w.joint} spins about {_fmt(w.axis)} in C ({urdf})",
            )
    kind = info["type"]
    if kind == "omni":
        _check_omni(path, urdf, info, measured)
    elif kind == "mecanum":
        _check_axes_y(path, urdf, measured)
        _check_positions(path, urdf, "base.wheel_positions", info["wheel_positions"], measured)
    elif kind == "differential":
        _check_differential(path, urdf, info, measured)


def _check_omni(path: Path, urdf: str, info: dict, measured: list[Wheel]) -> None:
    typed = [exact.sin_cos_deg(a) for a in info["wheel_angles_deg"]]  # (sin, cos)
    d = info["contact_radius"]
    for i, w in enumerate(measured):
        s, c = typed[i]
        if abs(w.axis[0] - c) > TOL_AXIS or abs(w.axis[1] - s) > TOL_AXIS:
            deg = math.degrees(math.atan2(w.axis[1], w.axis[0]))
            note = ""
            other = [k for k, (s2, c2) in enumerate(typed) if abs(w.axis[0] - c2) + abs(w.axis[1] - s2) <= TOL_AXIS]
            if other:
                note = f" (the wheel order: that is base.wheel_angles_deg[{other[0]}])"
            elif abs(w.axis[0] + c) + abs(w.axis[1] + s) <= 2 * TOL_AXIS:
                note = " (the axis sign: the URDF axis points inwards)"
            raise TipqpError(
                path,
                f"base.wheel_angles_deg[{i}]",
                f"{deg:.6g}, the radial spin axis {_fmt(w.axis)} of {w.joint} in C ({urdf})",
                f"{info['wheel_angles_deg'][i]:g}{note}",
            )
        along = w.centre[0] * c + w.centre[1] * s
        across = -w.centre[0] * s + w.centre[1] * c
        if abs(along - d) > TOL_M or abs(across) > TOL_M:
            raise TipqpError(
                path,
                "base.contact_radius",
                f"{along:.6g} m, the distance of {w.joint}'s centre from C along its spin axis in {urdf}"
                + (f" (and the centre on that axis: it is {across:.6g} m beside it)" if abs(across) > TOL_M else ""),
                d,
            )


def _check_axes_y(path: Path, urdf: str, measured: list[Wheel]) -> None:
    for i, w in enumerate(measured):
        if abs(w.axis[0]) > TOL_AXIS or abs(w.axis[1] - 1.0) > TOL_AXIS:
            sign = " (the axis sign: -y)" if abs(w.axis[1] + 1.0) <= TOL_AXIS else ""
            raise TipqpError(
                path,
                f"base.wheel_joints[{i}]",
                "a wheel spinning about +y of C (a positive rate drives the base forward)",
                f"{w.joint} spins about {_fmt(w.axis)} in C ({urdf}){sign}",
            )


def _check_positions(path: Path, urdf: str, field_name: str, typed: list, measured: list[Wheel]) -> None:
    for i, w in enumerate(measured):
        x, y = typed[i]
        if abs(w.centre[0] - x) > TOL_M or abs(w.centre[1] - y) > TOL_M:
            other = [
                k
                for k, (x2, y2) in enumerate(typed)
                if abs(w.centre[0] - x2) <= TOL_M and abs(w.centre[1] - y2) <= TOL_M
            ]
            note = f" (the wheel order: {w.joint} is at {field_name}[{other[0]}])" if other else ""
            raise TipqpError(
                path,
                f"{field_name}[{i}]",
                f"[{w.centre[0]:.6g}, {w.centre[1]:.6g}], the centre of {w.joint} in C ({urdf})",
                f"[{x:g}, {y:g}]{note}",
            )


def _check_differential(path: Path, urdf: str, info: dict, measured: list[Wheel]) -> None:
    left, right = measured
    if left.centre[1] < right.centre[1]:
        raise TipqpError(
            path,
            "base.wheel_joints",
            "[left, right]: the first wheel at +y of C",
            f"{left.joint} at y = {left.centre[1]:.6g} m, {right.joint} at y = {right.centre[1]:.6g} m ({urdf})",
        )
    _check_axes_y(path, urdf, measured)
    track = left.centre[1] - right.centre[1]
    if abs(track - info["track_width"]) > TOL_M:
        raise TipqpError(
            path,
            "base.track_width",
            f"{track:.6g} m, the distance between {left.joint} and {right.joint} in {urdf}",
            info["track_width"],
        )
    if abs(left.centre[1] + right.centre[1]) > TOL_M:
        raise TipqpError(
            path,
            "base.wheel_joints",
            "wheels at y = +-track_width/2 in C (C midway between them)",
            f"y = {left.centre[1]:.6g} and {right.centre[1]:.6g} m ({urdf})",
        )
    for w in measured:
        if abs(w.centre[0] - info["axle_x"]) > TOL_M:
            raise TipqpError(
                path, "base.axle_x", f"{w.centre[0]:.6g} m, the x of {w.joint} in C ({urdf})", info["axle_x"]
            )


def wheel_contacts(info: dict, measured: list[Wheel]) -> np.ndarray:
    """Ground contacts (n x 3, in C): each measured centre, the wheel radius below it along z of C."""
    r = float(info["wheel_radius"])
    return np.array([[w.centre[0], w.centre[1], w.centre[2] - r] for w in measured])


def check_on_plane(path: Path, field_name: str, points, contacts: np.ndarray, normal, what: str) -> None:
    """points (typed) on the plane of the wheel contacts with the given normal: refused, not projected."""
    for i, p in enumerate(points):
        h = exact.dot([p[k] - contacts[0][k] for k in range(3)], normal)
        if abs(h) > TOL_M:
            raise TipqpError(
                path,
                f"{field_name}[{i}]",
                f"{what} on the wheel-contact plane (through {_fmt(contacts[0])} in C, from the URDF)",
                f"{list(p)}, {h:.6g} m off it",
            )


def check_scenario_csp(path: Path, field_name: str, csp: np.ndarray, cfg) -> None:
    """A scenario's CSP for a wheeled robot on level ground lies on the wheel-contact plane too."""
    contacts = cfg.base.get("wheel_contacts")
    if contacts is not None and normal_is_wheel_plane(cfg.normal):
        check_on_plane(path, field_name, csp.tolist(), np.asarray(contacts), cfg.normal, "CSP vertices")


def normal_is_wheel_plane(normal) -> bool:
    """The wheels touch a plane parallel to C's xy plane: is support.normal that plane's normal?"""
    return abs(normal[0]) <= TOL_AXIS and abs(normal[1]) <= TOL_AXIS and normal[2] > 0


def check_no_planned_support(
    path: Path, tree: UrdfTree, names: list[str], skip: set[str], locked: dict[str, float], point, normal, ranges: dict
) -> None:
    """No planned joint (other than the wheels) moves a link onto the support plane at the reference pose."""
    ref = dict(locked)
    for n in names:
        if n in tree.joints and n not in locked:
            lo, hi = ranges[n]
            ref[n] = min(max(0.0, lo), hi)
    done = {link for w in skip if w in tree.joints for link in tree.subtree_links(w)}
    for i, n in enumerate(names):
        if n in skip or n not in tree.joints:
            continue
        for link in tree.subtree_links(n):
            if link in done:  # below a wheel, or measured for an earlier joint that moves it too
                continue
            done.add(link)
            h = _lowest(tree, link, ref, point, normal)
            if h < CLEARANCE_M:
                raise TipqpError(
                    path,
                    f"joints.names[{i}]",
                    "planned joints that move no support contact (the CSP is rigid in C: lock a leg in "
                    "joints.locked for a fixed stance, with the CSP at its feet)",
                    f"{n} moves link {link} to {h:.4g} m from the support plane at the reference pose "
                    f"(closer than {CLEARANCE_M} m)",
                )


def _lowest(tree: UrdfTree, link: str, values: dict, point, normal) -> float:
    """Height above the support plane of the lowest point of link: its origin and collision shapes."""
    R, p = (np.array(x) for x in tree.placement(link, values))
    n = np.asarray(normal, float)
    base = float((p - np.asarray(point, float)) @ n)
    low = base
    for s in tree.shapes.get(link, []):
        Rs = R @ _rpy_matrix(s.rpy)
        h = base + float((R @ np.asarray(s.xyz)) @ n)
        if s.kind == "sphere":
            h -= s.radius
        elif s.kind == "cylinder":
            u = abs(float(Rs[:, 2] @ n))
            h -= s.length / 2.0 * u + s.radius * math.sqrt(max(0.0, 1.0 - u * u))
        elif s.kind == "box":
            h -= sum(s.size[k] / 2.0 * abs(float(Rs[:, k] @ n)) for k in range(3))
        low = min(low, h)
    return low
