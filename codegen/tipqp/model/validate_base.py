"""Checks that the base kinematics of planner.toml match the URDF's wheel joints.

omni/mecanum/differential bases map wheel spin rates to the trunk twist (V_C = P qdot_w), which
is only meaningful for joints that can spin without end: a prismatic "wheel", or a revolute one
with limits, would make the planner command rates the robot cannot sustain.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import TipqpError


def check_wheel_joints(path: Path, urdf: Path, urdf_joints: dict, wheels: list[str]) -> None:
    """Every base.wheel_joints entry that is a URDF joint is continuous (or revolute without a finite range)."""
    for i, w in enumerate(wheels):
        j = urdf_joints.get(w)
        if j is None:  # a virtual base rate (planar base): no URDF joint to check
            continue
        spins = j.type == "continuous" or (
            j.type == "revolute" and not (math.isfinite(j.lower) or math.isfinite(j.upper))
        )
        if not spins:
            what = f"{w} of type {j.type}" + (f" with range [{j.lower:g}, {j.upper:g}]" if j.type == "revolute" else "")
            raise TipqpError(
                path,
                f"base.wheel_joints[{i}]",
                f"a continuous joint of {Path(urdf).name} (a wheel spins without end)",
                what,
            )
