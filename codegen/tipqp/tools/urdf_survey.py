"""What `tipqp init` proposes for a URDF: wheels, arms, support contacts, the rest locked.

Heuristics, each stated in the starter config it feeds (the user decides):
* a wheel is a continuous joint mounted on C through fixed or prismatic (suspension) joints
  only, spinning about an axis in C's xy plane, whose child has a <collision> cylinder along
  the axis or a sphere, or whose name says "wheel" (not "caster");
* an arm is a serial run of at least ARM_MIN revolute joints (each the only movable child of
  the one before), started where the movable tree branches, and not below another arm (a
  finger); its end-effector candidates are the links rigidly attached (fixed joints) to its
  last joint's child;
* a support contact besides the wheels (a caster) is the lowest point of a collision sphere
  on another link that touches the wheels' ground plane at the reference pose;
* every other movable joint is locked at 0 clamped into its range (rad or m).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import TipqpError
from ..model.joint_locking import LOCKABLE
from ..model.urdf_inertials import check_urdf_inertials
from ..model.urdf_limits import UrdfJoint, read_urdf_joints, read_urdf_root
from ..model.urdf_tree import UrdfTree, read_urdf_tree

ARM_MIN = 6  # revolute joints in a row that make an arm
ON_PLANE_M = 1e-6  # a caster touches the wheel plane within this (the config check's tolerance)
_EE_WORDS = ("tcp", "tool", "ee", "end_effector", "grasp", "flange", "tip", "palm", "hand", "gripper")


@dataclass
class Wheel:
    joint: str
    centre: list[float]  # in C at the reference pose
    axis: list[float]  # unit, in C
    radius: float | None
    radius_from: str  # where the radius came from (collision shape, inertia estimate) or ""


@dataclass
class Arm:
    joints: list[str]
    side: str  # a short name for suffixes: "l", "r", "a", ...
    ee_candidates: list[str]  # links rigidly on the last joint's child, preferred first
    on_the_way: list[str]  # movable joints between C and the arm (a torso lift), proposed locked


@dataclass
class Survey:
    urdf: Path
    robot_name: str
    root: str
    joints: dict[str, UrdfJoint]
    tree: UrdfTree
    wheels: list[Wheel]
    arms: list[Arm]
    extra_contacts: list[tuple[str, list[float]]] = field(default_factory=list)  # (link, point in C)
    masses: dict[str, float] = field(default_factory=dict)
    urdf_problem: str | None = None  # why tipqp refuses the URDF's mass data, if it does

    def lock_value(self, name: str) -> float:
        j = self.joints[name]
        return min(max(0.0, j.lower), j.upper)


def survey(urdf: Path) -> Survey:
    joints, _ = read_urdf_joints(urdf)
    root_el = read_urdf_root(urdf)
    problem = None
    try:
        masses = check_urdf_inertials(urdf, root_el)
    except TipqpError as exc:
        if "<inertial>" not in (exc.field or ""):
            raise  # not a tree of links (or not a URDF at all): nothing to propose
        # bad mass data: the starter config is still useful, and says what to fix in the URDF first
        problem, masses = str(exc).splitlines()[0], {}
        _check_one_root(urdf, root_el)  # the mass check stopped before its tree check
    tree = read_urdf_tree(urdf, root_el)
    ref = {n: min(max(0.0, j.lower), j.upper) for n, j in joints.items() if j.type in LOCKABLE}
    wheels = [w for n in joints if (w := _wheel(tree, joints, root_el, n, ref)) is not None]
    below_wheels = {link for w in wheels for link in tree.subtree_links(w.joint)}
    arms = _arms(tree, joints, {w.joint for w in wheels}, below_wheels)
    extra = _extra_contacts(tree, wheels, below_wheels, ref)
    name = _robot_name(root_el.get("name") or "")
    return Survey(urdf, name, tree.root, joints, tree, wheels, arms, extra, masses, problem)


def _check_one_root(urdf: Path, root_el: ET.Element) -> None:
    children = [c.get("link") for j in root_el.findall("joint") for c in j.findall("child")]
    links = [ln.get("name") for ln in root_el.findall("link")]
    roots = [ln for ln in links if ln not in children]
    if len(roots) != 1 or len(set(children)) != len(children):
        raise TipqpError(
            urdf, "<link>", "one root link and one parent joint per other link (a tree)", f"{len(roots)} roots"
        )


def _robot_name(raw: str) -> str:
    """The URDF's robot name in tipqp's robot-name rule (model/names.py), or "robot"."""
    name = re.sub(r"[^a-z0-9]+", "_", raw.lower()).strip("_")
    name = re.sub(r"^[0-9_]+", "", name)[:32].rstrip("_")
    return name or "robot"


def _unit(v) -> list[float]:
    n = math.sqrt(sum(c * c for c in v))
    return [c / n for c in v]


def _rpy(rpy) -> np.ndarray:
    r, p, y = rpy
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _wheel(tree: UrdfTree, joints: dict, root_el: ET.Element, name: str, ref: dict) -> Wheel | None:
    j = joints[name]
    if j.type != "continuous" or "caster" in name.lower():
        return None
    if any(tree.joints[a].type not in ("fixed", "prismatic") for a in tree.chain(tree.joints[name].parent)):
        return None  # moved by a revolute joint: a caster's wheel or a finger, not a drive wheel
    _, centre, axis = tree.joint_frame(name, ref)
    if abs(axis[2]) > 1e-6:
        return None
    child = tree.joints[name].child
    radius, source = _collision_radius(tree, child, tree.joints[name].axis)
    if radius is None and "wheel" not in name.lower():
        return None
    if radius is None:
        radius, source = _inertia_radius(root_el, child, tree.joints[name].axis)
    return Wheel(name, centre, axis, radius, source)


def _collision_radius(tree: UrdfTree, link: str, axis_local) -> tuple[float | None, str]:
    a = np.array(_unit(axis_local))
    best, source = None, ""
    for k, s in enumerate(tree.shapes.get(link, [])):
        coaxial = s.kind == "cylinder" and abs(abs(float(_rpy(s.rpy)[:, 2] @ a)) - 1.0) <= 1e-6
        if (coaxial or s.kind == "sphere") and (best is None or s.radius > best):
            best, source = s.radius, f"the collision {s.kind} #{k + 1} of {link}"
    return best, source


def _inertia_radius(root_el: ET.Element, link: str, axis_local) -> tuple[float | None, str]:
    """A solid disc's radius from the moment about the spin axis, r = sqrt(2 I / m): an estimate."""
    el = next((ln for ln in root_el.findall("link") if ln.get("name") == link), None)
    inertial = el.find("inertial") if el is not None else None
    if inertial is None:
        return None, ""
    mass_el, t = inertial.find("mass"), inertial.find("inertia")
    if mass_el is None or t is None or float(mass_el.get("value", "0")) <= 0:
        return None, ""
    m = float(mass_el.get("value", "0"))
    I = np.array(
        [
            [float(t.get("ixx", 0)), float(t.get("ixy", 0)), float(t.get("ixz", 0))],
            [float(t.get("ixy", 0)), float(t.get("iyy", 0)), float(t.get("iyz", 0))],
            [float(t.get("ixz", 0)), float(t.get("iyz", 0)), float(t.get("izz", 0))],
        ]
    )
    origin = inertial.find("origin")
    R = _rpy([float(v) for v in origin.get("rpy", "0 0 0").split()]) if origin is not None else np.eye(3)
    a = np.array(_unit(axis_local))
    Ia = float(a @ R @ I @ R.T @ a)
    return math.sqrt(2.0 * Ia / m), f"ESTIMATED from the inertia of {link} as a solid disc, sqrt(2 I / m)"


def _movable_parent(tree: UrdfTree, joints: dict, name: str) -> str | None:
    for above in reversed(tree.chain(tree.joints[name].parent)):
        if joints[above].type != "fixed":
            return above
    return None


def _arms(tree: UrdfTree, joints: dict, wheels: set, below_wheels: set) -> list[Arm]:
    movable = [n for n, j in joints.items() if j.type != "fixed" and n not in wheels]
    movable = [n for n in movable if tree.joints[n].parent not in below_wheels]
    parent = {n: _movable_parent(tree, joints, n) for n in movable}
    kids: dict[str | None, list[str]] = {}
    for n in movable:
        kids.setdefault(parent[n], []).append(n)
    arms: list[Arm] = []
    for start in movable:
        p = parent[start]
        if joints[start].type != "revolute" or (p is not None and joints[p].type == "revolute" and len(kids[p]) == 1):
            continue  # not the first joint of a revolute run
        run = [start]
        while len(kids.get(run[-1], [])) == 1 and joints[kids[run[-1]][0]].type == "revolute":
            run.append(kids[run[-1]][0])
        if len(run) >= ARM_MIN:
            on_the_way = [a for a in tree.chain(tree.joints[start].parent) if joints[a].type != "fixed"]
            arms.append(Arm(run, "", _ee_candidates(tree, run[-1]), on_the_way))
    # a run below another arm is a finger of its hand (a 7-joint finger chain passes ARM_MIN)
    in_arms = {j for arm in arms for j in arm.joints}
    arms = [arm for arm in arms if not in_arms & set(arm.on_the_way)]
    _name_sides(arms)
    return arms


def _ee_candidates(tree: UrdfTree, last: str) -> list[str]:
    """Links fixed to the last arm joint's child, named like a tool first, then the deepest."""
    child = tree.joints[last].child
    found, stack = [(child, 0)], [(child, 0)]
    while stack:
        link, depth = stack.pop()
        for j in tree.children.get(link, []):
            if tree.joints[j].type == "fixed":
                found.append((tree.joints[j].child, depth + 1))
                stack.append((tree.joints[j].child, depth + 1))

    def rank(item):
        link, depth = item
        words = [i for i, w in enumerate(_EE_WORDS) if re.search(rf"(^|_){w}($|_|\d)", link.lower())]
        return (min(words) if words else len(_EE_WORDS), -depth, link)

    return [link for link, _ in sorted(found, key=rank)]


def _name_sides(arms: list[Arm]) -> None:
    used: set[str] = set()
    for arm in arms:
        text = " ".join(arm.joints).lower()
        side = "l" if "left" in text else "r" if "right" in text else ""
        if not side or side in used:
            side = next(c for c in "abcdefghijkmnopqstuvxyz" if c not in used)
        used.add(side)
        arm.side = side


def _extra_contacts(tree: UrdfTree, wheels: list[Wheel], below_wheels: set, ref: dict) -> list:
    """Lowest points of spheres and cylinders on other links that touch the wheels' ground plane."""
    if not wheels or any(w.radius is None for w in wheels):
        return []
    ground = wheels[0].centre[2] - float(wheels[0].radius)  # type: ignore[arg-type]
    out = []
    for link, shapes in sorted(tree.shapes.items()):
        if link in below_wheels:
            continue
        R, p = (np.array(x) for x in tree.placement(link, ref))
        for s in shapes:
            if s.kind != "sphere":
                continue  # a caster wheel; a cylinder's lowest point depends on its tilt
            c = p + R @ np.array(s.xyz)
            if abs(c[2] - s.radius - ground) <= ON_PLANE_M:
                out.append((link, [float(c[0]), float(c[1]), ground]))
    return out
