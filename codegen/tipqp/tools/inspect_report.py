"""`tipqp inspect --config planner.toml`: the configured robot at a configuration, as text.

Joints (type, scaled range, value), locked joints, rigid bodies and their masses, the total
mass, the centre of mass, every link's position, the end-effector and load frames' poses and
the static ZMP with its distance to the CSP's edges, all in C. With --ee FRAME --pose ... a
damped least-squares IK (tools/ik.py) prints a start configuration in the scenario's units:
degrees for revolute and continuous joints, metres for prismatic ones.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import TipqpError
from ..model.planner_config import load_planner_config
from ..scenario.joint_units import check_in_range, is_linear, written_unit
from ..scenario.joint_units import to_written as written
from .ik import chain_joints, rpy_matrix, solve_ik
from .robot_model import RobotModel, csp_margin, static_zmp


def _numbers(text: str, flag: str, counts: tuple[int, ...], what: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) not in counts or not all(math.isfinite(v) for v in vals):
        raise TipqpError(None, flag, what, text)
    return vals


def to_planner(types: list[str], values: list[float]) -> np.ndarray:
    """Scenario units (deg, or m for prismatic joints) -> the planner's (rad, m)."""
    return np.array([v if is_linear(t) else math.radians(v) for v, t in zip(values, types)])


def to_written(types: list[str], q) -> list[float]:
    return [written(t, v) for t, v in zip(types, q)]


def mid_range(cfg) -> np.ndarray:
    """The middle of each scaled range (0 for a joint without one)."""
    lo, hi = np.asarray(cfg.q_lo, float), np.asarray(cfg.q_hi, float)
    bounded = np.isfinite(lo) & np.isfinite(hi)
    return np.where(bounded, 0.5 * (np.where(bounded, lo, 0.0) + np.where(bounded, hi, 0.0)), 0.0)


def _fmt(v) -> str:
    return "[" + ", ".join(f"{round(float(c), 6) + 0.0:.6f}" for c in v) + "]"


def _rpy_deg(R) -> str:
    return _fmt(np.degrees(pin.rpy.matrixToRpy(R)))


def inspect(config: Path, q_text: str | None = None, ee: str | None = None, pose_text: str | None = None, out=None):
    """Print the report; return the exit status (1 when the IK does not reach the pose)."""
    out = out or sys.stdout
    cfg = load_planner_config(config)
    rm = RobotModel(cfg)
    types = rm.types
    what = f"{cfg.nq} comma-separated numbers (deg, m for prismatic joints) in joints.names order"
    q = np.zeros(cfg.nq) if q_text is None else to_planner(types, _numbers(q_text, "--q", (cfg.nq,), what))
    if q_text is None:
        q = np.clip(q, cfg.q_lo, cfg.q_hi)  # every joint at 0, or its nearest bound
    check_in_range(cfg, q, None, "--q")
    status = 0
    if ee is not None:
        if not rm.has_frame(ee):
            raise TipqpError(None, "--ee", f"a frame of {cfg.urdf.name}", ee)
        target = _numbers(pose_text or "", "--pose", (3, 6), "x,y,z (m, in C) or x,y,z,roll,pitch,yaw (deg)")
        R_t = rpy_matrix(*np.radians(target[3:])) if len(target) == 6 else None
        # the joints moving the frame start at --q, then (if that does not reach the pose, or
        # without --q) at mid-range: all at 0 is often a straight arm (singular) on its limits
        mid = q.copy()
        chain = chain_joints(rm, ee, q)
        mid[chain] = mid_range(cfg)[chain]
        res = solve_ik(rm, ee, target[:3], R_t, q if q_text is not None else mid)
        if not res.converged and q_text is not None:
            again = solve_ik(rm, ee, target[:3], R_t, mid)
            if again.converged or again.position_error < res.position_error:
                res = again
        q = res.q
        status = 0 if res.converged else 1
    _report(cfg, rm, q, out)
    if ee is not None:
        verdict = "reached" if res.converged else "NOT reached (a joint limit or out of reach); the closest found"
        print(
            f"\nIK {ee} -> {_fmt(target[:3])} m" + (f", rpy {_fmt(target[3:])} deg" if R_t is not None else ""),
            file=out,
        )
        print(
            f"  {verdict} after {res.iterations} iterations: position error {res.position_error:.3e} m, "
            f"rotation error {res.rotation_error:.3e} rad",
            file=out,
        )
        print("  start configuration for the scenario's [initial] (deg, m for prismatic joints):", file=out)
        print("  q = [" + ", ".join(f"{v + 0.0:.10g}" for v in to_written(types, q)) + "]", file=out)
    return status


def _report(cfg, rm: RobotModel, q: np.ndarray, out) -> None:
    types = rm.types
    print(f"robot {cfg.robot}: {cfg.urdf.name}, frame C = {cfg.root_link}, base {cfg.base.get('type')}", file=out)
    print(f"\nplanned joints ({cfg.nq}): value, scaled range (deg or m)", file=out)
    for j, n in enumerate(cfg.joints):
        v, lo, hi = to_written([types[j]] * 3, [q[j], cfg.q_lo[j], cfg.q_hi[j]])
        print(f"  {j:3d} {n:<32} {types[j]:<16} {v:12.6f}  [{lo:.6g}, {hi:.6g}] {written_unit(types[j])}", file=out)
    if cfg.locked:
        print(f"\nlocked joints ({len(cfg.locked)}): held at (rad, or m for prismatic joints)", file=out)
        for n, v in cfg.locked.items():
            print(f"  {n:<36} {v:.6g}", file=out)
    print("\nrigid bodies (the links a locked joint holds are merged into the body above it)", file=out)
    for name, m, links in rm.bodies():
        more = f" +{len(links) - 4} more" if len(links) > 4 else ""
        print(f"  {name:<32} {m:10.4f} kg  {', '.join(links[:4])}{more}", file=out)
    mass = rm.total_mass()
    com = rm.com(q)
    print(f"total mass {mass:.6f} kg; centre of mass in C {_fmt(com)} m", file=out)
    rm.placements(q)
    print("\nlinks in C (m)", file=out)
    for f in rm.body_frames():
        print(f"  {f:<40} {_fmt(rm.pose(f)[0])}", file=out)
    print("\nend-effector and load frames in C: position (m), rpy (deg)", file=out)
    for kind, frames in (("ee", [e.frame for e in cfg.end_effectors]), ("load", [ld.frame for ld in cfg.loads])):
        for f in frames:
            p, R = rm.pose(f)
            print(f"  {kind:<4} {f:<36} {_fmt(p)}  {_rpy_deg(R)}", file=out)
    zmp = static_zmp(cfg, com)
    margin = csp_margin(cfg, zmp)
    where = "inside" if margin > 0 else "OUTSIDE"
    print(
        f"\nstatic ZMP {_fmt(zmp)} m (at rest, gravity -9.81 m/s^2 along z of C, no loads): {where} the CSP, "
        f"{abs(margin) * 1e3:.2f} mm from its nearest edge",
        file=out,
    )
