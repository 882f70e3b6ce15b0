"""Which URDF joints the planner holds still, and at what value (joints.locked, joints.lock_unplanned).

A published robot has tens of joints nobody plans (fingers, casters, a head), so the locked table
takes glob patterns besides names, and `lock_unplanned = true` holds every movable joint left
over at its URDF zero clamped into its range. When several entries match one joint the most
specific wins: an exact name over any pattern, then the pattern with the most characters that
are not wildcards (`*`, `?`, `[...]`); two equally specific patterns with different values for
the same joint are refused, since which one the user meant cannot be told.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path

from ..errors import TipqpError
from .fields import Table, check_number

LOCKABLE = ("revolute", "continuous", "prismatic")
# Below this a value at a URDF limit written with fewer digits (3.14159 for 3.141592) still
# counts as outside: the limit is the robot's, the tolerance is only for round-off.
RANGE_TOL = 1e-12
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_BRACKET = re.compile(r"\[[^\]]*\]")


@dataclass(frozen=True)
class LockSpec:
    """joints.locked as written (file order) and joints.lock_unplanned."""

    entries: dict[str, object]
    lock_unplanned: bool


def read_lock_spec(jt: Table, path: Path) -> LockSpec:
    raw = jt.raw("locked", {})
    if not isinstance(raw, dict):
        raise TipqpError(path, "joints.locked", "a table { joint_name_or_pattern = value }", raw)
    return LockSpec(dict(raw), jt.boolean("lock_unplanned", False))


def unit(jtype: str) -> str:
    """The unit a joint's position is written in by configs and messages (SI: rad or m)."""
    return "m" if jtype == "prismatic" else "rad"


def field_of(key: str) -> str:
    """The TOML path of one locked entry, quoted when the key is not bare ("hand_*")."""
    return f"joints.locked.{key}" if _BARE_KEY.fullmatch(key) else f'joints.locked."{key}"'


def is_pattern(key: str) -> bool:
    return any(c in key for c in "*?[")


def specificity(pattern: str) -> int:
    """Characters of the pattern that are not wildcards (a bracket expression counts none)."""
    return len(_BRACKET.sub("", pattern).replace("*", "").replace("?", ""))


def resolve_locked(
    spec: LockSpec, urdf_joints: dict, planned: list[str], virtual: list[str], urdf: Path, path: Path
) -> dict[str, float]:
    """URDF joint -> value for every joint held still; every movable joint is planned or locked."""
    planned_set = set(planned) | set(virtual)
    values = {k: check_number(v, path, field_of(k)) for k, v in spec.entries.items()}
    for k in values:
        j = urdf_joints.get(k)
        if j is not None and j.type not in LOCKABLE:
            raise TipqpError(
                path, field_of(k), f"a movable joint ({', '.join(LOCKABLE)}) of {urdf.name}", f"{k} of type {j.type}"
            )
    free = [n for n, j in urdf_joints.items() if j.type in LOCKABLE and n not in planned_set]
    winner: dict[str, str] = {}  # joint -> the locked key that sets it
    matched_any = {k: k in urdf_joints for k in values}
    for name in free:
        if name in values:
            winner[name] = name
            continue
        hits = [k for k in values if is_pattern(k) and k not in urdf_joints and fnmatchcase(name, k)]
        for k in hits:
            matched_any[k] = True
        if not hits:
            continue
        best = max(specificity(k) for k in hits)
        top = [k for k in hits if specificity(k) == best]
        if len({values[k] for k in top}) > 1:
            raise TipqpError(
                path,
                field_of(top[0]),
                f"one value for {name} (equally specific patterns {', '.join(map(repr, top))} match it; "
                "add an exact entry for it or make one pattern more specific)",
                ", ".join(f"{values[k]!r}" for k in top),
            )
        winner[name] = top[0]
    unmatched = [k for k, hit in matched_any.items() if not hit]
    if unmatched:
        raise TipqpError(
            path,
            field_of(unmatched[0]) if len(unmatched) == 1 else "joints.locked",
            f"names or patterns that each match a movable joint of {urdf.name} not in joints.names",
            f"{len(unmatched)} matching none: {', '.join(unmatched)}",
        )
    locked = {name: values[key] for name, key in winner.items()}
    _check_ranges(values, winner, urdf_joints, path)
    if spec.lock_unplanned:
        for name in free:
            if name not in locked:
                j = urdf_joints[name]
                # a URDF with lower > upper is refused where a planned joint's limits are read;
                # a locked one only needs a value the URDF allows, and max/min picks the bound
                locked[name] = min(max(0.0, j.lower), j.upper)
    _check_complete(urdf_joints, planned_set, locked, urdf, path)
    return dict(sorted(locked.items()))


def _check_ranges(values: dict, winner: dict, urdf_joints: dict, path: Path) -> None:
    """Each entry's value inside the URDF range of every joint it locks; the first entry with
    joints outside names all of them, each with its range in its unit."""
    outside: dict[str, list[str]] = {}
    for name, key in winner.items():
        j = urdf_joints[name]
        if j.type != "continuous" and not j.lower - RANGE_TOL <= values[key] <= j.upper + RANGE_TOL:
            outside.setdefault(key, []).append(f"{name} [{j.lower:g}, {j.upper:g}] {unit(j.type)}")
    if outside:
        key, joints = next(iter(outside.items()))
        units = sorted({unit(urdf_joints[n].type) for n, k in winner.items() if k == key})
        raise TipqpError(
            path,
            field_of(key),
            f"a value within the URDF range of {'each joint it locks' if is_pattern(key) else 'the joint'}",
            f"{values[key]!r} {'/'.join(units)}, outside {'; '.join(joints)}",
        )


def _check_complete(urdf_joints: dict, planned: set, locked: dict, urdf: Path, path: Path) -> None:
    """Every movable joint neither planned nor locked, all named in one message."""
    missing = [n for n, j in urdf_joints.items() if j.type != "fixed" and n not in planned and n not in locked]
    if missing:
        shown = [
            n if urdf_joints[n].type in LOCKABLE else f"{n} ({urdf_joints[n].type}, cannot be locked)" for n in missing
        ]
        raise TipqpError(
            path,
            "joints.names",
            f"every movable joint of {urdf.name} listed or in joints.locked (names or patterns such as "
            '"hand_*" = 0.0 in [joints.locked], or joints.lock_unplanned = true)',
            f"{len(missing)} missing: {', '.join(shown)}",
        )
