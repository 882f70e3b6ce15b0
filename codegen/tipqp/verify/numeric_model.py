"""Pinocchio's double-precision model of the same robot, indexed like the planner.

The same model the exporter instantiates on SX: the URDF with a free flyer, reduced by the
config's locked joints (Pinocchio's buildReducedModel, here through its Python binding), so
the numeric and the symbolic side agree on bodies, joint order and velocity layout. A planar
base's rates (vx, vy, wz) are no URDF joints: they enter only through P, v_full = S qd.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..model.reduced_model import build_reduced_model


def planner_joint_columns(cfg) -> list[int]:
    """Planner rates that are URDF joints (a planar base's three virtual rates are not)."""
    return [j for j, n in enumerate(cfg.joints) if n not in cfg.virtual_joints]


class NumericModel:
    def __init__(self, cfg, info=None):
        """info (the exporter's model_info) is not needed: the model is rebuilt here by name,
        independently of the exporter's indexing, and the checks compare the two."""
        self.cfg = cfg
        self.model = build_reduced_model(cfg)
        self.data = self.model.createData()
        self.cols = planner_joint_columns(cfg)
        self.idx = [int(self.model.joints[self.model.getJointId(cfg.joints[j])].idx_v) for j in self.cols]
        nw = len(cfg.wheel_joints)
        # v_full = S qd: the trunk twist V_C = P qd_base on top of the joint rates.
        self.S = np.zeros((self.model.nv, cfg.nq))
        self.S[:6, :nw] = cfg.P
        for j, k in zip(self.cols, self.idx):
            self.S[k, j] = 1.0
        self.frame_ids = {f: self._frame_id(f) for f in cfg.frames}

    def _frame_id(self, name):
        # URDF link names are BODY frames; a joint of the same name must not win (as in the exporter).
        if self.model.existFrame(name, pin.FrameType.BODY):
            return self.model.getFrameId(name, pin.FrameType.BODY)
        return self.model.getFrameId(name)

    def q_pin(self, q):
        dq = np.zeros(self.model.nv)
        dq[self.idx] = np.asarray(q, float)[self.cols]
        return pin.integrate(self.model, pin.neutral(self.model), dq)

    def load_points(self, q, g_C, load):
        """(p_C, f_C) of each load point: pulled along gravity with the given magnitude."""
        pin.framesForwardKinematics(self.model, self.data, self.q_pin(q))
        ghat = g_C / np.linalg.norm(g_C)
        return [
            (np.array(self.data.oMf[self.frame_ids[lp.frame]].translation), load[k] * ghat)
            for k, lp in enumerate(self.cfg.loads)
        ]

    def support_wrench(self, q, qd_prev, qd, g_C, load):
        """F^S from Pinocchio's floating-base RNEA (first six rows) minus the load wrenches,
        at (q, qd_prev) with the finite-difference acceleration (qd - qd_prev)/dt."""
        return self.support_wrench_continuous(q, qd_prev, (qd - qd_prev) / self.cfg.dt, g_C, load)

    def support_wrench_continuous(self, q, qd, qdd, g_C, load):
        """F^S(q, qd, qdd) with a given acceleration: the continuous-time support wrench."""
        self.model.gravity.linear = np.asarray(g_C, float)
        tau = pin.rnea(self.model, self.data, self.q_pin(q), self.S @ qd, self.S @ qdd)
        F = np.array(tau[:6])
        for p, f in self.load_points(q, g_C, load):
            F -= np.concatenate([f, np.cross(p, f)])
        return F

    def kinematics(self, q, qd_prev, qd):
        qdd = (qd - qd_prev) / self.cfg.dt
        pin.forwardKinematics(self.model, self.data, self.q_pin(q), self.S @ qd_prev, self.S @ qdd)

    def com(self, q):
        return np.array(pin.centerOfMass(self.model, self.data, self.q_pin(q)))

    def frame_pose(self, q, name):
        pin.framesForwardKinematics(self.model, self.data, self.q_pin(q))
        M = self.data.oMf[self.frame_ids[name]]
        return np.array(M.translation), np.array(M.rotation)

    def frame_jacobian(self, q, name):
        qp = self.q_pin(q)
        pin.computeJointJacobians(self.model, self.data, qp)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.getFrameJacobian(self.model, self.data, self.frame_ids[name], pin.LOCAL_WORLD_ALIGNED)
        return np.array(J) @ self.S

    def mass_matrix(self, q):
        M = pin.crba(self.model, self.data, self.q_pin(q))
        return np.triu(M) + np.triu(M, 1).T
