"""A small damped least-squares IK on the Pinocchio model: a start configuration for a scenario.

Only the planned joints that move the frame in C are varied (the wheels and a planar base's
rates do not); each step is clamped into the scaled joint ranges of eq. 31, so the answer is
a configuration the planner accepts as its initial state. The error is the position error (m)
and, for a pose target, the rotation error log3(R_target R^T) (rad), both in C. The damping is
Levenberg-Marquardt's: a step that does not lower the squared error is refused and the damping
raised, so a start at a singular pose (a straight arm) or at a limit does not run away.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .robot_model import RobotModel

TOL = 1e-10  # largest error component (m, rad) that counts as reached
ITERATIONS = 2000
DAMPING_MAX = 1e12  # the damping at which no step lowers the error any more: a local minimum


@dataclass
class IkResult:
    q: np.ndarray
    position_error: float  # m
    rotation_error: float  # rad (0 for a position target)
    iterations: int
    converged: bool


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return np.array(pin.rpy.rpyToMatrix(roll, pitch, yaw))


def _error(rm: RobotModel, frame: str, q, p_target, R_target) -> np.ndarray:
    rm.placements(q)
    p, R = rm.pose(frame)
    e = np.asarray(p_target, float) - p
    return np.concatenate([e, pin.log3(np.asarray(R_target) @ R.T)]) if R_target is not None else e


def chain_joints(rm: RobotModel, frame: str, q) -> list[int]:
    """Planned joints that move the frame in C (a joint's Jacobian column is zero in all six rows
    only when it does not); the wheels and a planar base's rates never do."""
    base = set(rm.cfg.wheel_joints) | set(rm.cfg.virtual_joints)
    J = rm.jacobian(q, frame)
    return [j for j, n in enumerate(rm.cfg.joints) if n not in base and np.any(J[:, j] != 0.0)]


def solve_ik(rm: RobotModel, frame: str, p_target, R_target, q0) -> IkResult:
    cfg = rm.cfg
    lo, hi = np.asarray(cfg.q_lo, float), np.asarray(cfg.q_hi, float)
    q = np.clip(np.asarray(q0, float), lo, hi)
    free = chain_joints(rm, frame, q)
    e = _error(rm, frame, q, p_target, R_target)
    mu, done = 1e-3, 0
    while free and done < ITERATIONS and np.max(np.abs(e)) >= TOL and mu <= DAMPING_MAX:
        done += 1
        J = rm.jacobian(q, frame)[: len(e)][:, free]
        while mu <= DAMPING_MAX:
            dq = np.linalg.solve(J.T @ J + mu * np.eye(len(free)), J.T @ e)
            q_new = q.copy()
            q_new[free] = np.clip(q[free] + dq, lo[free], hi[free])
            e_new = _error(rm, frame, q_new, p_target, R_target)
            if e_new @ e_new < e @ e:
                q, e, mu = q_new, e_new, max(mu / 3.0, 1e-12)
                break
            mu *= 4.0
    pos = float(np.linalg.norm(e[:3]))
    rot = float(np.linalg.norm(e[3:])) if R_target is not None else 0.0
    return IkResult(q, pos, rot, done, bool(np.max(np.abs(e)) < TOL))
