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


def read_urdf_joints(path: Path) -> tuple[dict[str, UrdfJoint], set[str]]:
    """Joints by name and the set of link names."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise TipqpError(path, None, "a readable URDF (XML)", str(exc)) from None
    if root.tag != "robot":
        raise TipqpError(path, "<robot>", "a <robot> root element", f"<{root.tag}>")
    links = {link.get("name") for link in root.findall("link")}
    joints = {}
    for j in root.findall("joint"):
        name, jtype = j.get("name"), j.get("type")
        lim = j.find("limit")
        lo, hi, vel = -math.inf, math.inf, math.inf
        if lim is not None:
            vel = float(lim.get("velocity", "inf"))
            if jtype != "continuous":
                lo = float(lim.get("lower", "0"))
                hi = float(lim.get("upper", "0"))
        joints[name] = UrdfJoint(name, jtype, lo, hi, vel)
    return joints, links
