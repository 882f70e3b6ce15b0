"""Joint facts read straight from the URDF (type, limits), independent of Pinocchio's parser."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from ..errors import TipqpError


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str
    lower: float
    upper: float
    velocity: float


def read_urdf_root(path: Path) -> ET.Element:
    """The parsed <robot> element; any reading or XML problem is one TipqpError line."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError, ValueError, LookupError) as exc:
        # ValueError/LookupError: an XML declaration naming an encoding Python does not know.
        raise TipqpError(path, None, "a readable URDF (XML)", " ".join(str(exc).split())) from None
    if root.tag != "robot":
        raise TipqpError(path, "<robot>", "a <robot> root element", f"<{root.tag}>")
    return root


def read_urdf_joints(path: Path) -> tuple[dict[str, UrdfJoint], set[str]]:
    """Joints by name and the set of link names."""
    root = read_urdf_root(path)
    links = {link.get("name") for link in root.findall("link")}
    if None in links:
        raise TipqpError(path, "<link>", "a name attribute on every link", "a link without one")
    joints = {}
    for i, j in enumerate(root.findall("joint")):
        name, jtype = j.get("name"), j.get("type")
        if not name:
            raise TipqpError(path, f"<joint> #{i + 1}", "a name attribute", "none")
        if jtype not in _JOINT_TYPES:
            raise TipqpError(path, f"joint {name} type", "one of " + ", ".join(_JOINT_TYPES), jtype)
        if name in joints:
            raise TipqpError(path, f"joint {name}", "distinct joint names", "a second joint of that name")
        lim = j.find("limit")
        lo, hi, vel = -math.inf, math.inf, math.inf
        if lim is not None:
            vel = _limit(path, name, lim, "velocity", "inf")
            if jtype != "continuous":
                lo = _limit(path, name, lim, "lower", "0")
                hi = _limit(path, name, lim, "upper", "0")
        joints[name] = UrdfJoint(name, jtype, lo, hi, vel)
    return joints, links


_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


def _limit(path: Path, joint: str, lim, attr: str, default: str) -> float:
    """One <limit> attribute as a number (NaN is refused; an infinite bound means none)."""
    text = lim.get(attr, default)
    try:
        value = float(text)
    except ValueError:
        raise TipqpError(path, f"joint {joint} <limit {attr}>", "a number", text) from None
    if math.isnan(value):
        raise TipqpError(path, f"joint {joint} <limit {attr}>", "a number, not NaN", text)
    return value
