"""One MuJoCo simulation of a planner configuration: model, settling, stepping, the trace."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import TipqpError
from .contacts import centre_of_pressure
from .mjcf import ContactModel, ModelError, build_mjcf, check_level
from .servo import Servo
from .support import Support, support_for

TIPPED_RAD = 0.2  # trunk tilt beyond which the robot has fallen: the run stops there
SETTLE_TIME_CONSTANTS = 50  # the contacts settle under the start pose before t = 0
CONTROL_HOLD = 5


def import_mujoco():
    try:
        import mujoco
    except ImportError:
        raise TipqpError(
            None, "mujoco", "MuJoCo installed for `tipqp simulate` (pip install -e '.[sim]')", "no module named mujoco"
        ) from None
    return mujoco


@dataclass
class Trace:
    """Every MuJoCo step: time, per-contact normal forces (touch sensors), the trunk's qpos."""

    t: list = field(default_factory=list)
    forces: list = field(default_factory=list)
    trunk: list = field(default_factory=list)

    def arrays(self, points):
        """t, forces (n, nc), CoP in C (n, 2; NaN without contact) of the contacts at points,
        tilt (rad), pose (x, y, yaw)."""
        t, f, q = (np.array(x) for x in (self.t, self.forces, self.trunk))
        w, x, y, z = q[:, 3], q[:, 4], q[:, 5], q[:, 6]
        pose = np.stack([q[:, 0], q[:, 1], np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))], axis=1)
        tilt = np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0))
        return t, f, centre_of_pressure(f, points), tilt, pose


class Simulation:
    def __init__(
        self,
        cfg,
        csp,
        g_C,
        base0,
        scenario_file,
        contact: ContactModel,
        error: ModelError,
        support: Support | None = None,
    ):
        """csp: the scenario's polygon (the planner's); support: what the robot stands on
        (default support.support_for's)."""
        self.mj = import_mujoco()
        check_level(cfg, g_C, csp, scenario_file)
        ratio = cfg.dt / contact.timestep
        if abs(ratio - round(ratio)) > 1e-9:
            raise TipqpError(
                cfg.file, "control.sample_time", f"a multiple of the simulation timestep {contact.timestep:g} s", cfg.dt
            )
        self.substeps = int(round(ratio))  # MuJoCo steps per planner step
        # the servos run at 1 kHz (every 5th MuJoCo step, the torque held in between, as a
        # robot's joint torque loop would); the trace is recorded at the same instants
        self.hold = CONTROL_HOLD if self.substeps % CONTROL_HOLD == 0 else 1
        self.per_step = self.substeps // self.hold  # trace rows per planner step
        self.cfg, self.contact, self.error = cfg, contact, error
        self.csp = np.asarray(csp, dtype=float)
        self.support = support or support_for(cfg, self.csp)
        self.sm = build_mjcf(cfg, self.support.points, contact, error, base_pose=base0)
        self.m = self.mj.MjModel.from_xml_string(self.sm.xml)
        self.m.opt.gravity[:] = [0.0, 0.0, -float(np.linalg.norm(g_C))]
        self.d = self.mj.MjData(self.m)
        self.mj.mj_forward(self.m, self.d)
        g = np.asarray(g_C, dtype=float)
        self.servo = Servo(self.mj, self.m, self.d, self.sm, load_dir=g / np.linalg.norm(g))
        self.trace = Trace()
        self.tipped = False
        self._cos_tipped = float(np.cos(TIPPED_RAD))

    def settle(self, s0, load0, t_start: float = 0.0) -> None:
        """Hold the start pose s0 (servo coordinates, Servo's order) while the contacts take the weight, then
        set the clock to t_start."""
        nj = self.servo.nj
        self.d.qpos[7:] = s0[:nj]
        self.d.qvel[:] = 0.0
        self.mj.mj_forward(self.m, self.d)
        z = np.zeros_like(s0)
        hold = (np.asarray(s0, dtype=float), z, z)
        n = int(np.ceil(SETTLE_TIME_CONSTANTS * self.contact.time_constant / (self.contact.timestep * self.hold)))
        for _ in range(n):
            self._step(hold, load0, record=False)
        self.d.time = t_start

    def _step(self, ref, loads, record=True) -> None:
        """One servo period: the torques for the current state, then `hold` MuJoCo steps."""
        mj, m, d = self.mj, self.m, self.d
        mj.mj_step1(m, d)
        self.servo.apply(ref, loads)
        mj.mj_step2(m, d)
        if record:
            # contact forces of mj_step2 belong to the state before its integration
            tr = self.trace
            tr.t.append(d.time - m.opt.timestep)
            tr.forces.append(d.sensordata.copy())
            tr.trunk.append(d.qpos[:7].copy())
            if 1.0 - 2.0 * (d.qpos[4] ** 2 + d.qpos[5] ** 2) < self._cos_tipped or not np.isfinite(d.qpos[2]):
                self.tipped = True
        if self.hold > 1:
            mj.mj_step(m, d, self.hold - 1)

    def advance(self, t_end, ref, load_fn) -> None:
        """Step until t_end (or until the robot has tipped over). ref.sample(ts) -> (x, v, a) of
        the servo coordinates, load_fn(ts) -> loads (len(ts), nload): evaluated for all servo
        periods at once, since this loop runs 1000 times per simulated second."""
        h = self.m.opt.timestep * self.hold
        n = int(round((t_end - self.d.time) / h))
        if n <= 0:
            return
        ts = self.d.time + h * np.arange(n)
        X, V, _ = ref.sample(ts)
        # the acceleration held over a servo period: the mean of the reference's, so the rate is
        # the reference's again at the end of each period (an acceleration step inside a period,
        # as at each step midpoint of the replay, is not delayed to the next period)
        A = (ref.sample(ts + h)[1] - V) / h
        L = load_fn(ts)
        for i in range(n):
            self._step((X[i], V[i], A[i]), L[i])
            if self.tipped:
                break

    def planner_state(self, q_template):
        """The planner's q and qd from the simulation (virtual base rates: the trunk's body twist),
        and the base pose."""
        s, sd = (a.copy() for a in self.servo.state())
        nj = self.servo.nj
        pose, rate = s[nj:], sd[nj:]
        qp = np.array(q_template, dtype=float)
        qdp = np.zeros_like(qp)
        qp[self.sm.planner_index] = self.servo.from_servo(s)
        qdp[self.sm.planner_index] = self.servo.from_servo(sd)
        virtual = [self.cfg.joints.index(n) for n in self.cfg.virtual_joints]
        if virtual:
            c, sn = np.cos(pose[2]), np.sin(pose[2])
            body = np.array([c * rate[0] + sn * rate[1], -sn * rate[0] + c * rate[1], rate[2]])
            qdp[virtual] = body[: len(virtual)]
        return qp, qdp, pose
