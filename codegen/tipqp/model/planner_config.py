"""The planner configuration (planner.toml): what the URDF does not say about the robot."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import TipqpError
from . import base_kinematics as bk
from . import exact
from . import support_geometry as sg
from .fields import Table, check_number, load_toml
from .joint_locking import read_lock_spec, resolve_locked
from .mass_matrix import check_planned_mass_matrix
from .names import check_robot_name, check_suffix, check_suffixes
from .polygon import check_csp
from .urdf_inertials import check_urdf_inertials
from .urdf_limits import read_urdf_joints, read_urdf_root
from .urdf_tree import read_urdf_tree
from .validate_base import check_wheel_joints


@dataclass(frozen=True)
class EndEffector:
    frame: str
    suffix: str
    dim: int  # 6 = pose task, 3 = position task, 0 = no task (frame only reported by fk)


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
    wheel_joints: list[str]  # the base rates: wheel joints, or (planar base) virtual (vx, vy, wz) rates
    P: np.ndarray  # 6 x nwheel, V_C = P qdot_w
    q_lo: np.ndarray  # range limits after the l/h scaling of eq. 31 (rad; -inf: none)
    q_hi: np.ndarray
    qd_max: np.ndarray  # URDF velocity limits
    qdd_max: np.ndarray
    beta: float
    gamma: float
    W: np.ndarray
    dt: float
    normal: np.ndarray
    csp: np.ndarray  # ns x 3, counter-clockwise about `normal`
    end_effectors: list[EndEffector]
    loads: list[LoadPoint]
    solver: dict = field(default_factory=dict)
    base: dict = field(default_factory=dict)
    locked: dict = field(default_factory=dict)  # URDF joint -> value held (reduced model)
    virtual_joints: list = field(default_factory=list)  # planner rates with no URDF joint (planar base)
    # per planned joint: its URDF type, or virtual_linear / virtual_angular for a planar base's
    # (vx, vy) / wz; says metres or radians (scenario/joint_units.py)
    joint_types: list = field(default_factory=list)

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
    def brake(self) -> np.ndarray:
        """The braking fallback's largest rate change per step, gamma qdd_max dt (nq): inside
        the acceleration rows of eq. 33, so a braking step is one the QP could have chosen."""
        return self.gamma * np.asarray(self.qdd_max, dtype=np.float64) * self.dt

    @property
    def frames(self) -> list[str]:
        """Frames the exporter must provide, end-effectors first."""
        return [e.frame for e in self.end_effectors] + [l.frame for l in self.loads]


def scaled_range(lo: float, hi: float, l: float, h: float) -> tuple[float, float]:
    """Eq. 31's l*q_lo, h*q_hi, written so that a limit of the 'wrong' sign also shrinks the range."""
    return lo + (1.0 - l) * abs(lo) if math.isfinite(lo) else lo, hi - (1.0 - h) * abs(hi) if math.isfinite(hi) else hi


def load_planner_config(path: Path) -> PlannerConfig:
    path = _resolve(Path(path), None, "a planner.toml")
    top = Table(load_toml(path), path)

    robot = top.table("robot")
    name = check_robot_name(robot.string("name"), path)
    urdf = _resolve(path.parent / robot.string("urdf"), (path, "robot.urdf"), "a URDF file")
    root_link = robot.string("root_link")
    robot.finish()
    urdf_joints, urdf_links = read_urdf_joints(urdf)
    urdf_xml = read_urdf_root(urdf)
    check_urdf_inertials(urdf, urdf_xml)
    if root_link not in urdf_links:
        raise TipqpError(path, "robot.root_link", f"a link of {urdf.name}", root_link)
    tree = read_urdf_tree(urdf, urdf_xml)
    sg.check_root_link(path, tree, root_link)

    base = top.table("base")
    btype = base.string("type", choices=list(BASE_TYPES))
    virtual = base.strings("rate_names", ["base_vx", "base_vy", "base_wz"]) if btype == "planar" else []
    if len(virtual) != (3 if btype == "planar" else 0):
        raise TipqpError(path, "base.rate_names", "3 names (vx, vy, wz)", virtual)
    clash = [v for v in virtual if v in urdf_joints]
    if clash:
        raise TipqpError(path, "base.rate_names", "names that are not URDF joints", clash[0])

    jt = top.table("joints")
    names = jt.strings("names")
    suffixes = jt.strings("suffixes")
    nq = len(names)
    if len(suffixes) != nq:
        raise TipqpError(path, "joints.suffixes", f"{nq} suffixes (one per joint)", f"{len(suffixes)}")
    check_suffixes(suffixes, path, "joints.suffixes")
    if len(set(names)) != nq:
        raise TipqpError(path, "joints.names", "distinct joint names", names)
    lock_spec = read_lock_spec(jt, path)
    for i, n in enumerate(names):
        if n in virtual:
            continue
        if n in lock_spec.entries:
            raise TipqpError(path, f"joints.names[{i}]", "a joint that is not also in joints.locked", n)
        j = urdf_joints.get(n)
        if j is None:
            raise TipqpError(path, f"joints.names[{i}]", f"a joint of {urdf.name}", n)
        if j.type not in ("revolute", "continuous", "prismatic"):
            raise TipqpError(
                path, f"joints.names[{i}]", "a 1-DoF joint (revolute, continuous, prismatic)", f"{n} of type {j.type}"
            )
    locked = resolve_locked(lock_spec, urdf_joints, names, virtual, urdf, path)
    check_planned_mass_matrix(path, urdf_xml, tree, names, locked)  # point masses: moving mass is not enough
    qdd = np.array(jt.vector("acceleration_limits", nq, lo=0.0, lo_open=True))
    l = jt.number("range_scale_low", lo=0.0, hi=1.0, lo_open=True)
    h = jt.number("range_scale_high", lo=0.0, hi=1.0, lo_open=True)
    beta = jt.number("velocity_scale", lo=0.0, hi=1.0, lo_open=True)
    gamma = jt.number("acceleration_scale", lo=0.0, hi=1.0, lo_open=True)
    jt.finish()
    q_lo, q_hi, qd_max = [], [], []
    for n in names:
        if n in virtual:
            continue  # filled in from base.velocity_limits below
        j = urdf_joints[n]
        if not j.lower <= j.upper:
            raise TipqpError(urdf, f"joint {n} <limit>", "lower <= upper", f"lower {j.lower} > upper {j.upper}")
        if not (j.velocity > 0 and math.isfinite(j.velocity)):
            raise TipqpError(urdf, f"joint {n} <limit velocity>", "a positive finite velocity limit", j.velocity)
        lo, hi = scaled_range(j.lower, j.upper, l, h)
        q_lo.append(lo), q_hi.append(hi), qd_max.append(j.velocity)

    wheels, P, base_info = _parse_base(base, btype, virtual, names, path)
    check_wheel_joints(path, urdf, urdf_joints, wheels)
    # the wheels measured in C from the URDF; the typed geometry must agree (model/support_geometry.py)
    contacts = None
    if btype in ("omni", "mecanum", "differential"):
        measured = sg.measure_wheels(path, tree, wheels, locked)
        sg.check_base_geometry(path, tree, base_info, measured)
        contacts = sg.wheel_contacts(base_info, measured)
        base_info["wheel_contacts"] = contacts.tolist()  # for a scenario's CSP (sg.check_scenario_csp)
    if virtual:
        # The planar base's rates are the trunk twist itself: no range, the stated speed limits.
        vmax = base_info["velocity_limits"]
        q_lo[:0], q_hi[:0], qd_max[:0] = [-math.inf] * 3, [math.inf] * 3, list(vmax)

    cost = top.table("cost")
    W = np.array(cost.vector("W", nq, lo=0.0, lo_open=True))
    cost.finish()

    sup = top.table("support")
    normal_raw = sup.vector("normal", 3)
    # exact.norm3, not np.linalg.norm: the unit normal reaches generated code (docs/architecture.md)
    if exact.norm3(normal_raw) < 1e-9:
        raise TipqpError(path, "support.normal", "a non-zero vector", list(normal_raw))
    normal = np.array([c / exact.norm3(normal_raw) for c in normal_raw])
    csp_raw = sup.raw("csp")
    if csp_raw == "wheels":
        csp = _csp_from_contacts(sup, contacts, normal, path)
    else:
        csp = check_csp(csp_raw, normal, path, "support.csp")
        if contacts is not None and sg.normal_is_wheel_plane(normal):
            # a tilted support.normal is a deliberate ramp model (docs/model.md M12); a level one is
            # the plane the wheels touch, and a CSP beside it would misplace the ZMP
            sg.check_on_plane(path, "support.csp", csp.tolist(), contacts, normal, "CSP vertices")
    sup.finish()
    sg.check_no_planned_support(
        path,
        tree,
        names,
        set(wheels),
        locked,
        csp[0],
        normal,
        {n: (j.lower, j.upper) for n, j in urdf_joints.items()},
    )

    ctl = top.table("control")
    dt = ctl.number("sample_time", lo=0.0, lo_open=True)
    ctl.finish()

    ees = []
    for t in top.tables("end_effector"):
        frame = t.string("frame")
        if frame not in urdf_links:
            raise TipqpError(path, f"{t.prefix}.frame", f"a link of {urdf.name}", frame)
        task = t.string("task", choices=list(TASK_DIMS))
        ees.append(EndEffector(frame, check_suffix(t.string("suffix"), path, f"{t.prefix}.suffix"), TASK_DIMS[task]))
        t.finish()
    _check_end_effectors(ees, path)
    loads = []
    for t in top.tables("load") if top.has("load") else []:
        frame = t.string("frame")
        if frame not in urdf_links:
            raise TipqpError(path, f"{t.prefix}.frame", f"a link of {urdf.name}", frame)
        loads.append(LoadPoint(frame, check_suffix(t.string("suffix"), path, f"{t.prefix}.suffix")))
        t.finish()
    check_suffixes([ld.suffix for ld in loads], path, "load", ".suffix")

    solver = {"backend": DEFAULT_BACKEND}
    if top.has("solver"):
        st = top.table("solver")
        solver = {
            "backend": st.string("backend", DEFAULT_BACKEND, choices=BACKENDS),
            "eps_abs": st.number("eps_abs", 1e-10, lo=0.0, lo_open=True),
            "eps_rel": st.number("eps_rel", 1e-10, lo=0.0),
            "max_iter": st.integer("max_iter", 4000, lo=1, hi=MAX_ITER_MAX),
        }
        st.finish()
    top.finish()
    return PlannerConfig(
        file=path,
        robot=name,
        urdf=urdf,
        root_link=root_link,
        joints=names,
        suffixes=suffixes,
        wheel_joints=wheels,
        P=P,
        q_lo=np.array(q_lo),
        q_hi=np.array(q_hi),
        qd_max=np.array(qd_max),
        qdd_max=qdd,
        beta=beta,
        gamma=gamma,
        W=W,
        dt=dt,
        normal=normal,
        csp=csp,
        end_effectors=ees,
        loads=loads,
        solver=solver,
        base=base_info,
        locked=locked,
        virtual_joints=list(virtual),
        joint_types=[
            urdf_joints[n].type if n not in virtual else ("virtual_angular" if n == virtual[2] else "virtual_linear")
            for n in names
        ],
    )


BASE_TYPES = ("omni", "mecanum", "differential", "planar", "fixed")
# The QP solver of the compiled and the reference planner (issue 16); eps_abs, eps_rel and max_iter
# are OSQP's settings, DAQP's tolerances are fixed in tipqp.interface (docs/model.md).
BACKENDS = ("osqp", "daqp")
# DAQP by measurement (docs/benchmarks.md "Which backend"): ~5x cheaper per step, exact rows, and a
# failing step's re-solves cost tens of iterations instead of thousands.
DEFAULT_BACKEND = "daqp"
# OSQP's max_iter is an OSQPInt, a 32-bit int in the generated code (no OSQP_USE_LONG), and a
# control step that needs more than a million iterations has long missed its deadline.
MAX_ITER_MAX = 1_000_000
TASK_DIMS = {"pose": 6, "position": 3, "none": 0}


def _resolve(p: Path, where, what: str) -> Path:
    """Path.resolve, with a symlink loop or an unusable name as the user's mistake (one line)."""
    try:
        return p.resolve()
    except (OSError, RuntimeError, ValueError) as exc:
        file, field = where if where else (p, None)
        raise TipqpError(file, field, what, f"{p}: {exc}") from None


def _check_end_effectors(ees: list[EndEffector], path: Path) -> None:
    # No end-effector means no task and no fk output: the generated C would hold empty arrays,
    # which C99 refuses. A frame without a task is `task = "none"`.
    if not ees:
        raise TipqpError(
            path,
            "end_effector",
            'at least one [[end_effector]] (task = "none" for a frame without a task)',
            "an empty array",
        )
    check_suffixes([e.suffix for e in ees], path, "end_effector", ".suffix")


def _parse_base(base: Table, btype: str, virtual: list, names: list, path: Path):
    """(base rate names, P, geometry) of the [base] table; P is derived, never typed in."""
    if btype == "planar":
        vmax = base.vector("velocity_limits", 3, lo=0.0, lo_open=True)
        base.finish()
        if names[:3] != virtual:
            raise TipqpError(path, "joints.names", "the base rates first, in base.rate_names order", names[:3])
        return list(virtual), bk.planar_twist_P(), {"type": btype, "velocity_limits": vmax}
    if btype == "fixed":
        base.finish()
        return [], bk.fixed_P(), {"type": btype}
    wheels = base.strings("wheel_joints")
    for i, w in enumerate(wheels):
        if w not in names:
            raise TipqpError(path, f"base.wheel_joints[{i}]", "a joint listed in joints.names", w)
    if names[: len(wheels)] != wheels:
        raise TipqpError(
            path, "joints.names", "the wheel joints first, in base.wheel_joints order", names[: len(wheels)]
        )
    radius = base.number("wheel_radius", lo=0.0, lo_open=True)
    info = {"type": btype, "wheel_radius": radius}
    if btype == "omni":
        info["wheel_angles_deg"] = base.vector("wheel_angles_deg", len(wheels))
        info["contact_radius"] = base.number("contact_radius", lo=0.0, lo_open=True)
        P = _exact_P(
            bk.omni_wheel_P, path, "base.wheel_angles_deg", info["wheel_angles_deg"], radius, info["contact_radius"]
        )
        bad_field = "base.wheel_angles_deg"
    elif btype == "mecanum":
        pos = base.raw("wheel_positions")
        if (
            not isinstance(pos, list)
            or len(pos) != len(wheels)
            or not all(isinstance(p, list) and len(p) == 2 for p in pos)
        ):
            raise TipqpError(path, "base.wheel_positions", f"{len(wheels)} wheel centres [x, y] in C", pos)
        info["wheel_positions"] = [
            [check_number(c, path, f"base.wheel_positions[{i}]") for c in p] for i, p in enumerate(pos)
        ]
        info["roller_angles_deg"] = base.vector("roller_angles_deg", len(wheels), lo=-89.0, hi=89.0)
        if any(abs(a) < 1.0 for a in info["roller_angles_deg"]):
            raise TipqpError(
                path,
                "base.roller_angles_deg",
                "roller angles away from 0 (rollers parallel to the spin axis)",
                info["roller_angles_deg"],
            )
        P = _exact_P(
            bk.mecanum_P, path, "base.roller_angles_deg", info["wheel_positions"], radius, info["roller_angles_deg"]
        )
        bad_field = "base.roller_angles_deg"
    else:  # differential
        if len(wheels) != 2:
            raise TipqpError(path, "base.wheel_joints", "2 wheel joints [left, right]", wheels)
        info["track_width"] = base.number("track_width", lo=0.0, lo_open=True)
        info["axle_x"] = base.number("axle_x", 0.0)
        P = _exact_P(bk.differential_P, path, "base", info["track_width"], radius, info["axle_x"])
        bad_field = None
    base.finish()
    need = 2 if btype == "differential" else 3
    if np.linalg.matrix_rank(P, tol=1e-9) < need:
        raise TipqpError(
            path, bad_field or "base", "wheels that span planar motion (vx, vy, wz)", "a rank-deficient layout"
        )
    return wheels, P, info


def _exact_P(make, path: Path, field_name: str, *args) -> np.ndarray:
    """P from the base geometry; an exactly singular wheel layout is the user's mistake."""
    try:
        P = make(*args)
    except exact.SingularError:
        raise TipqpError(
            path, field_name, "wheels that span planar motion (vx, vy, wz)", "a rank-deficient layout"
        ) from None
    except OverflowError:
        P = None
    if P is None or not np.all(np.isfinite(P)):
        raise TipqpError(
            path,
            "base",
            "a wheel geometry whose rate map P is finite (radii and distances of a real base)",
            "entries beyond the double range",
        )
    return P


def _csp_from_contacts(sup: Table, contacts: np.ndarray | None, normal: np.ndarray, path: Path) -> np.ndarray:
    """support.csp = "wheels": the convex hull of the wheel contacts measured in the URDF (plus
    support.extra_contacts, e.g. casters, on their plane) shrunk inwards by support.csp_margin (m),
    counter-clockwise about the normal."""
    if contacts is None:
        raise TipqpError(path, "support.csp", "explicit vertices (the base has no wheels)", "wheels")
    if not sg.normal_is_wheel_plane(normal):
        raise TipqpError(
            path, "support.normal", 'the wheel-contact plane\'s normal [0, 0, 1] with csp = "wheels"', list(normal)
        )
    pts = contacts
    extra = sup.raw("extra_contacts", [])
    if extra:
        if not isinstance(extra, list) or not all(isinstance(p, list) and len(p) == 3 for p in extra):
            raise TipqpError(path, "support.extra_contacts", "a list of points [x, y, z] in C", extra)
        typed = [[check_number(c, path, f"support.extra_contacts[{i}]") for c in p] for i, p in enumerate(extra)]
        sg.check_on_plane(path, "support.extra_contacts", typed, contacts, normal, "extra contacts")
        pts = np.vstack([pts, typed])
    margin = sup.number("csp_margin", 0.0, lo=0.0)
    csp = bk.shrink_polygon(pts, normal, margin, path, "support.csp_margin")
    return check_csp(csp.tolist(), normal, path, "support.csp")
