"""The planner configuration (planner.toml): what the URDF does not say about the robot."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import TipqpError
from .base_kinematics import omni_wheel_P
from .fields import Table, load_toml
from .polygon import check_csp
from .urdf_limits import read_urdf_joints


@dataclass(frozen=True)
class EndEffector:
    frame: str
    suffix: str
    dim: int  # 6 = pose task, 3 = position task


@dataclass(frozen=True)
class LoadPoint:
    frame: str
    suffix: str


@dataclass(frozen=True)
class PlannerConfig:
    file: Path
    robot: str
    urdf: Path
    root_link: str
    joints: list[str]
    suffixes: list[str]
    wheel_joints: list[str]
    P: np.ndarray            # 6 x nwheel, V_C = P qdot_w
    q_lo: np.ndarray          # range limits after the l/h scaling of eq. 31 (rad; -inf: none)
    q_hi: np.ndarray
    qd_max: np.ndarray        # URDF velocity limits
    qdd_max: np.ndarray
    beta: float
    gamma: float
    W: np.ndarray
    dt: float
    normal: np.ndarray
    csp: np.ndarray           # ns x 3, counter-clockwise about `normal`
    end_effectors: list[EndEffector]
    loads: list[LoadPoint]
    solver: dict = field(default_factory=dict)
    base: dict = field(default_factory=dict)

    @property
    def nq(self) -> int:
        return len(self.joints)

    @property
    def ns(self) -> int:
        return len(self.csp)

    @property
    def ntask(self) -> int:
        return sum(e.dim for e in self.end_effectors)

    @property
    def frames(self) -> list[str]:
        """Frames the exporter must provide, end-effectors first."""
        return [e.frame for e in self.end_effectors] + [l.frame for l in self.loads]


def scaled_range(lo: float, hi: float, l: float, h: float) -> tuple[float, float]:
    """Eq. 31's l*q_lo, h*q_hi, written so that a limit of the 'wrong' sign also shrinks the range."""
    return lo + (1.0 - l) * abs(lo) if math.isfinite(lo) else lo, hi - (1.0 - h) * abs(hi) if math.isfinite(hi) else hi


def load_planner_config(path: Path) -> PlannerConfig:
    path = Path(path).resolve()
    top = Table(load_toml(path), path)

    robot = top.table("robot")
    name = robot.string("name")
    if not name.isidentifier() or not name.islower():
        raise TipqpError(path, "robot.name", "a lower-case C identifier (it prefixes every C symbol)", name)
    urdf = (path.parent / robot.string("urdf")).resolve()
    root_link = robot.string("root_link")
    robot.finish()
    urdf_joints, urdf_links = read_urdf_joints(urdf)
    if root_link not in urdf_links:
        raise TipqpError(path, "robot.root_link", f"a link of {urdf.name}", root_link)

    jt = top.table("joints")
    names = jt.strings("names")
    suffixes = jt.strings("suffixes")
    nq = len(names)
    if len(suffixes) != nq:
        raise TipqpError(path, "joints.suffixes", f"{nq} suffixes (one per joint)", f"{len(suffixes)}")
    if len(set(names)) != nq:
        raise TipqpError(path, "joints.names", "distinct joint names", names)
    for i, n in enumerate(names):
        j = urdf_joints.get(n)
        if j is None:
            raise TipqpError(path, f"joints.names[{i}]", f"a joint of {urdf.name}", n)
        if j.type not in ("revolute", "continuous", "prismatic"):
            raise TipqpError(path, f"joints.names[{i}]", "a 1-DoF joint (revolute, continuous, prismatic)", f"{n} of type {j.type}")
    actuated = [n for n, j in urdf_joints.items() if j.type not in ("fixed",)]
    missing = sorted(set(actuated) - set(names))
    if missing:
        raise TipqpError(path, "joints.names", f"every movable joint of {urdf.name} (locking joints is not supported yet)", f"{missing[0]} missing")
    qdd = np.array(jt.vector("acceleration_limits", nq, lo=0.0, lo_open=True))
    l = jt.number("range_scale_low", lo=0.0, hi=1.0, lo_open=True)
    h = jt.number("range_scale_high", lo=0.0, hi=1.0, lo_open=True)
    beta = jt.number("velocity_scale", lo=0.0, hi=1.0, lo_open=True)
    gamma = jt.number("acceleration_scale", lo=0.0, hi=1.0, lo_open=True)
    jt.finish()
    q_lo, q_hi, qd_max = [], [], []
    for i, n in enumerate(names):
        j = urdf_joints[n]
        if not j.lower <= j.upper:
            raise TipqpError(urdf, f"joint {n} <limit>", "lower <= upper", f"lower {j.lower} > upper {j.upper}")
        if not (j.velocity > 0 and math.isfinite(j.velocity)):
            raise TipqpError(urdf, f"joint {n} <limit velocity>", "a positive finite velocity limit", j.velocity)
        lo, hi = scaled_range(j.lower, j.upper, l, h)
        q_lo.append(lo), q_hi.append(hi), qd_max.append(j.velocity)

    base = top.table("base")
    btype = base.string("type", choices=["omni"])
    wheels = base.strings("wheel_joints")
    for i, w in enumerate(wheels):
        if w not in names:
            raise TipqpError(path, f"base.wheel_joints[{i}]", "a joint listed in joints.names", w)
    if names[: len(wheels)] != wheels:
        raise TipqpError(path, "joints.names", "the wheel joints first, in base.wheel_joints order", names[: len(wheels)])
    angles = base.vector("wheel_angles_deg", len(wheels))
    radius = base.number("wheel_radius", lo=0.0, lo_open=True)
    contact = base.number("contact_radius", lo=0.0, lo_open=True)
    base.finish()
    P = omni_wheel_P(np.radians(angles), radius, contact)
    if np.linalg.matrix_rank(P) < 3:
        raise TipqpError(path, "base.wheel_angles_deg", "wheel axes that span planar motion (vx, vy, wz)", angles)

    cost = top.table("cost")
    W = np.array(cost.vector("W", nq, lo=0.0, lo_open=True))
    cost.finish()

    sup = top.table("support")
    normal = np.array(sup.vector("normal", 3))
    if np.linalg.norm(normal) < 1e-9:
        raise TipqpError(path, "support.normal", "a non-zero vector", normal.tolist())
    normal = normal / np.linalg.norm(normal)
    csp = check_csp(sup.raw("csp"), normal, path, "support.csp")
    sup.finish()

    ctl = top.table("control")
    dt = ctl.number("sample_time", lo=0.0, lo_open=True)
    ctl.finish()

    ees = []
    for t in top.tables("end_effector"):
        frame = t.string("frame")
        if frame not in urdf_links:
            raise TipqpError(path, f"{t.prefix}.frame", f"a link of {urdf.name}", frame)
        task = t.string("task", choices=["pose", "position"])
        ees.append(EndEffector(frame, t.string("suffix"), 6 if task == "pose" else 3))
        t.finish()
    loads = []
    for t in top.tables("load") if top.has("load") else []:
        frame = t.string("frame")
        if frame not in urdf_links:
            raise TipqpError(path, f"{t.prefix}.frame", f"a link of {urdf.name}", frame)
        loads.append(LoadPoint(frame, t.string("suffix")))
        t.finish()

    solver = {}
    if top.has("solver"):
        st = top.table("solver")
        solver = {
            "eps_abs": st.number("eps_abs", 1e-10, lo=0.0, lo_open=True),
            "eps_rel": st.number("eps_rel", 1e-10, lo=0.0),
            "max_iter": st.integer("max_iter", 4000, lo=1),
        }
        st.finish()
    top.finish()
    return PlannerConfig(
        file=path, robot=name, urdf=urdf, root_link=root_link, joints=names, suffixes=suffixes,
        wheel_joints=wheels, P=P, q_lo=np.array(q_lo), q_hi=np.array(q_hi), qd_max=np.array(qd_max),
        qdd_max=qdd, beta=beta, gamma=gamma, W=W, dt=dt, normal=normal, csp=csp,
        end_effectors=ees, loads=loads, solver=solver,
        base={"type": btype, "wheel_angles_deg": angles, "wheel_radius": radius, "contact_radius": contact},
    )
