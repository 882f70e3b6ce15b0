"""Units by joint type: a prismatic joint's position is metres and its rate m/s wherever a user
reads or writes one (scenario keys, range messages, figure labels); a revolute or continuous
joint's position is written in degrees and logged in radians.

The planned joints' types come from cfg.joint_types: the URDF type, or `virtual_linear` /
`virtual_angular` for a planar base's (vx, vy) and wz rates.
"""

from __future__ import annotations

from typing import Literal, overload

import numpy as np

from ..errors import TipqpError
from ..model.fields import Table

LINEAR = ("prismatic", "virtual_linear")


def is_linear(jtype: str) -> bool:
    return jtype in LINEAR


def written_unit(jtype: str) -> str:
    """The unit of a position as the scenario writes it."""
    return "m" if is_linear(jtype) else "deg"


def rate_unit(jtype: str) -> str:
    return "m/s" if is_linear(jtype) else "rad/s"


def to_written(jtype: str, value: float) -> float:
    """A position (rad or m, as planned and logged) in the scenario's unit."""
    return float(value) if is_linear(jtype) else float(np.degrees(value))


# required=True never returns None (it raises instead): said to mypy so callers need no check.
@overload
def read_joint_vector(tab: Table, key: str, cfg, required: Literal[True]) -> tuple[np.ndarray, str]: ...
@overload
def read_joint_vector(tab: Table, key: str, cfg, required: bool) -> tuple[np.ndarray | None, str]: ...


def read_joint_vector(tab: Table, key: str, cfg, required: bool) -> tuple[np.ndarray | None, str]:
    """`<key>` (nq numbers, each in its joint's unit: degrees for revolute and continuous joints,
    metres for prismatic ones) or `<key>_deg` (only when no planned joint is prismatic), as
    rad / m in the planner's joint order; and the field it came from."""
    deg_key = f"{key}_deg"
    field, field_deg = f"{tab.prefix}.{key}", f"{tab.prefix}.{deg_key}"
    if tab.has(key) and tab.has(deg_key):
        raise TipqpError(tab.file, field_deg, f"either {field} or {field_deg}, not both", "both")
    if tab.has(deg_key):
        prismatic = [n for n, t in zip(cfg.joints, cfg.joint_types) if t == "prismatic"]
        if prismatic:
            raise TipqpError(
                tab.file,
                field_deg,
                f"{field} (degrees for revolute joints, metres for prismatic ones) for a robot with a "
                "planned prismatic joint: a _deg key cannot hold metres",
                f"prismatic joint{'s' * (len(prismatic) > 1)} {', '.join(prismatic)}",
            )
        return np.radians(tab.vector(deg_key, cfg.nq)), field_deg
    if not tab.has(key):
        if required:
            raise TipqpError(
                tab.file, field, f"{field} (or {field_deg} for a robot without prismatic joints)", "nothing"
            )
        return None, field
    values = tab.vector(key, cfg.nq)
    return np.array([v if is_linear(t) else np.radians(v) for v, t in zip(values, cfg.joint_types)]), field


def check_in_range(cfg, q: np.ndarray, file, field: str) -> None:
    """Each entry inside its joint's scaled range (eq. 31), the message in the joint's unit."""
    for j in range(cfg.nq):
        if not cfg.q_lo[j] - 1e-12 <= q[j] <= cfg.q_hi[j] + 1e-12:
            t = cfg.joint_types[j]
            lo, hi = to_written(t, cfg.q_lo[j]), to_written(t, cfg.q_hi[j])
            raise TipqpError(
                file,
                f"{field}[{j}]",
                f"{cfg.joints[j]} within its scaled range [{lo:.6g}, {hi:.6g}] {written_unit(t)}",
                f"{to_written(t, q[j]):.6g} {written_unit(t)}",
            )
