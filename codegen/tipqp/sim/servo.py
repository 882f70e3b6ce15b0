"""The forces the simulation applies each MuJoCo step: joint torques, base traction, loads.

Computed torque: the desired accelerations (reference + PD) go through MuJoCo's own inverse
dynamics (the simulated robot's true model, so the servos follow the planner's command even when
the planner's model is wrong: the robustness runs measure the planner, not the servos). The
trunk's horizontal motion and yaw are driven by the traction the wheels would give: a horizontal
force at the floor point under C plus a yaw torque (omni wheels push horizontally at floor level,
so this changes neither the normal forces nor the centre of pressure). Its vertical motion, roll
and pitch are left to the contacts.

The servo coordinates are s = [planned joints (sm.joint_names); x, y, yaw of C in the world].
This runs every 0.2 ms step, so it works on cached views of MuJoCo's arrays.
"""

from __future__ import annotations

import math

import numpy as np

OMEGA = 100.0  # rad/s: bandwidth of the PD part (critically damped)
ZETA = 1.0


class Servo:
    """The servo coordinates in MuJoCo's order: s = [qpos[7:] (every non-base joint is a 1-dof
    hinge or slide, so qpos[7:] and qvel[6:] correspond one to one); x, y, yaw of C].
    `order[i]` is the planned joint (index into sm.joint_names) at qpos[7 + i]."""

    def __init__(self, mj, m, d, sm, load_dir):
        self.mj, self.m, self.d, self.sm = mj, m, d, sm
        jid = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, n) for n in sm.joint_names]
        qadr = np.array([m.jnt_qposadr[j] for j in jid], dtype=int)
        dadr = np.array([m.jnt_dofadr[j] for j in jid], dtype=int)
        self.nj = nj = len(jid)
        if m.nq != 7 + nj or m.nv != 6 + nj or sorted(qadr - 7) != list(range(nj)) or np.any(qadr - 7 != dadr - 6):
            raise RuntimeError("the MJCF builder wrote other joints than one free joint and 1-dof joints")
        self.order = np.argsort(qadr)
        self.trunk = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, sm.trunk)
        self.sites = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, s) for s in sm.load_sites]
        self.site_body = [int(m.site_bodyid[s]) for s in self.sites]
        self.load_dir = np.asarray(load_dir, dtype=float)
        self.kp, self.kd = OMEGA**2, 2.0 * ZETA * OMEGA
        self.qacc = np.zeros(m.nv)
        self.tau = np.zeros(m.nv)
        self.f_ext = np.zeros(m.nv)
        self.zero3 = np.zeros(3)
        self.floor, self.traction, self.yaw_torque = np.zeros(3), np.zeros(3), np.zeros(3)
        self.s, self.sd = np.zeros(nj + 3), np.zeros(nj + 3)
        # views into mjData (its buffers do not move between steps)
        self.qpos, self.qvel = d.qpos, d.qvel
        self.R = d.xmat[self.trunk].reshape(3, 3)
        self.c = d.xpos[self.trunk]
        self.bias, self.applied = d.qfrc_bias, d.qfrc_applied
        self.site_xpos = [d.site_xpos[s] for s in self.sites]

    def to_servo(self, planned: np.ndarray) -> np.ndarray:
        """Columns in sm.joint_names order -> MuJoCo order (last axis)."""
        return np.asarray(planned)[..., self.order]

    def from_servo(self, s: np.ndarray) -> np.ndarray:
        out = np.empty(self.nj)
        out[self.order] = s[: self.nj]
        return out

    def state(self):
        """Servo coordinates s and their rates (world x', y', yaw'), current state."""
        qp, qv, s, sd, nj = self.qpos, self.qvel, self.s, self.sd, self.nj
        s[:nj] = qp[7:]
        sd[:nj] = qv[6:]
        w, x, y, z = qp[3], qp[4], qp[5], qp[6]
        s[nj], s[nj + 1], s[nj + 2] = qp[0], qp[1], math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        sd[nj], sd[nj + 1], sd[nj + 2] = qv[0], qv[1], self.R[2] @ qv[3:6]
        return s, sd

    def apply(self, ref, loads) -> None:
        """Call between mj_step1 and mj_step2. ref: (x, v, a) of the servo coordinates;
        loads (N) per load frame, along gravity."""
        mj, m, d, nj = self.mj, self.m, self.d, self.nj
        x_ref, v_ref, a_ref = ref
        s, sd = self.state()
        err = x_ref - s
        err[nj + 2] = (err[nj + 2] + math.pi) % (2.0 * math.pi) - math.pi
        acc = a_ref + self.kd * (v_ref - sd) + self.kp * err
        qacc = self.qacc
        qacc[6:] = acc[:nj]
        qacc[0], qacc[1] = acc[nj], acc[nj + 1]
        qacc[3:6] = self.R[2] * acc[nj + 2]  # R^T (0, 0, yaw'') in the trunk's frame; z'' = 0
        # generalized forces needed for these accelerations, contacts and loads aside
        need = self.tau
        mj.mj_mulM(m, d, need, qacc)
        need += self.bias
        qfrc = self.applied
        if self.sites:
            f_ext = self.f_ext
            f_ext[:] = 0.0
            for p, b, f in zip(self.site_xpos, self.site_body, loads):
                mj.mj_applyFT(m, d, f * self.load_dir, self.zero3, p, b, f_ext)
            need -= f_ext
            qfrc[:] = f_ext
            qfrc[6:] = need[6:] + f_ext[6:]
        else:
            qfrc[:6] = 0.0
            qfrc[6:] = need[6:]
        # the trunk's share: a wrench at C (world force, body-frame torque); the traction gives its
        # horizontal force at the floor point under C and the yaw moment about that point (C lies
        # straight above it, so that moment is the vertical part of the moment about C)
        self.floor[0], self.floor[1] = self.c[0], self.c[1]
        self.traction[0], self.traction[1] = need[0], need[1]
        self.yaw_torque[2] = self.R[2] @ need[3:6]
        mj.mj_applyFT(m, d, self.traction, self.yaw_torque, self.floor, self.trunk, qfrc)
