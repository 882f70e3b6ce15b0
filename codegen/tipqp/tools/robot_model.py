"""The configured robot in Pinocchio (double precision), indexed like the planner, for `tipqp inspect`.

Frame C is the free flyer at the identity (left invariance), so every position is in C. The
planner's q holds one number per planned joint (rad, or m for a prismatic joint); a planar
base's three rates and the wheels' angles move nothing in C that matters here, and they are
carried along unchanged.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..model.reduced_model import build_reduced_model


class RobotModel:
    def __init__(self, cfg):
        self.cfg = cfg
        self.model = build_reduced_model(cfg)
        self.data = self.model.createData()
        self.types = list(cfg.joint_types)
        self.cols = [j for j, n in enumerate(cfg.joints) if n not in cfg.virtual_joints]
        self.idx_v = [int(self.model.joints[self.model.getJointId(cfg.joints[j])].idx_v) for j in self.cols]

    def q_pin(self, q) -> np.ndarray:
        dq = np.zeros(self.model.nv)
        dq[self.idx_v] = np.asarray(q, float)[self.cols]
        return pin.integrate(self.model, pin.neutral(self.model), dq)

    def frame_id(self, name: str) -> int:
        # a URDF link is a BODY frame; a joint of the same name must not win (as in the exporter)
        if self.model.existFrame(name, pin.FrameType.BODY):
            return self.model.getFrameId(name, pin.FrameType.BODY)
        return self.model.getFrameId(name)

    def has_frame(self, name: str) -> bool:
        return bool(self.model.existFrame(name))

    def body_frames(self) -> list[str]:
        return [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]

    def placements(self, q) -> None:
        pin.framesForwardKinematics(self.model, self.data, self.q_pin(q))

    def pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(p, R) of a frame in C after placements()."""
        M = self.data.oMf[self.frame_id(name)]
        return np.array(M.translation), np.array(M.rotation)

    def com(self, q) -> np.ndarray:
        return np.array(pin.centerOfMass(self.model, self.data, self.q_pin(q)))

    def total_mass(self) -> float:
        return float(pin.computeTotalMass(self.model))

    def bodies(self) -> list[tuple[str, float, list[str]]]:
        """(joint, mass, links) per rigid body of the reduced model: locked links are merged
        into the body of the joint above them; the free flyer's body is frame C's."""
        out = []
        for i in range(1, self.model.njoints):
            links = [f.name for f in self.model.frames if f.type == pin.FrameType.BODY and f.parentJoint == i]
            out.append((self.model.names[i], float(self.model.inertias[i].mass), links))
        return out

    def jacobian(self, q, name: str) -> np.ndarray:
        """The frame's 6 x nq Jacobian (LOCAL_WORLD_ALIGNED: linear, angular in C) over planner rates."""
        qp = self.q_pin(q)
        pin.computeJointJacobians(self.model, self.data, qp)
        pin.updateFramePlacements(self.model, self.data)
        J = np.array(pin.getFrameJacobian(self.model, self.data, self.frame_id(name), pin.LOCAL_WORLD_ALIGNED))
        out = np.zeros((6, self.cfg.nq))
        out[:, self.cols] = J[:, self.idx_v]
        return out


def static_zmp(cfg, com: np.ndarray, g=(0.0, 0.0, -9.81)) -> np.ndarray:
    """At rest without loads the ZMP is the centre of mass moved along gravity onto the support
    plane (through the CSP's first vertex, normal cfg.normal)."""
    g = np.asarray(g, float)
    n, p0 = np.asarray(cfg.normal, float), np.asarray(cfg.csp[0], float)
    return com + ((p0 - com) @ n) / (g @ n) * g


def csp_margin(cfg, point: np.ndarray) -> float:
    """Signed distance (m) from the point to the nearest CSP edge, positive inside."""
    n = np.asarray(cfg.normal, float)
    d = []
    for i in range(cfg.ns):
        a, b = cfg.csp[i], cfg.csp[(i + 1) % cfg.ns]
        e = (b - a) / np.linalg.norm(b - a)
        inward = np.cross(n, e)
        d.append(float((point - a) @ inward))
    return min(d)
