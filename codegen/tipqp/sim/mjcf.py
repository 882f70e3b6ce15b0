"""The MuJoCo model (MJCF text) of a planner configuration, built from its URDF for any base type.

The URDF is read by Pinocchio (the same parse tipqp's generator sees, fixed links merged into
their parent body, locked joints removed as in the exporter) and each joint body is written out
as a MuJoCo body with the same placement, axis and inertia. Only small spheres at the support
points (support.py: the wheel contacts, or the CSP's vertices) touch the floor: the wheels are
bodies (mass, spin inertia) that roll nowhere, so the normal forces and the centre of pressure do
not depend on how traction is shared among them.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from ..errors import TipqpError

CONTACT_RADIUS = 0.001  # m: a point contact in effect; rolling it over a tilt moves it by r * tilt
LEVEL_TOL = 1e-9
# kg m^2: added to a body's principal moments when one is zero (a point mass, a rod), since MuJoCo
# takes only positive ones: 0.1 kg spread over a 5 um ball; at 10 rad/s^2 a torque of 1e-11 N m
MIN_INERTIA = 1e-12
# below -this * max(1, trace) a principal moment is negative, not rounding (tipqp's URDF rules
# refuse such an inertia; a body Pinocchio merged from valid ones has none)
NEGATIVE_INERTIA_TOL = 1e-12


@dataclass(frozen=True)
class ContactModel:
    """MuJoCo's soft contact: time constant and damping ratio (solref), impedance (solimp's d at
    no and at 1 mm penetration), friction or none."""

    time_constant: float = 0.002
    damping_ratio: float = 1.0
    friction: float = 0.0  # 0: frictionless (condim 1); > 0: Coulomb friction (wheels braked)
    timestep: float = 0.0002
    # MuJoCo's default: at the 1-4 um penetrations d is 0.9, the share of a jump of the forces on the
    # robot a single contact takes up at once (the rest sinks in, then comes back with the time
    # constant); docs/simulation.md, "Acceleration jumps"
    impedance: tuple = (0.9, 0.95)


@dataclass(frozen=True)
class ModelError:
    """Ways the simulated robot differs from the planner's model (robustness runs)."""

    load_scale: float = 1.0  # the loads at the load frames, times this
    trunk_com_shift: tuple = (0.0, 0.0, 0.0)  # m, in C: the trunk's mass centre moved


@dataclass
class SimModel:
    xml: str
    joint_names: list[str]  # the planner joints that are MuJoCo hinges/slides, planner order
    planner_index: list[int]  # their index in the planner's q
    load_sites: list[str]
    contact_geoms: list[str]  # one per support point, in the order given
    support_height: float  # z of the support plane in C (the floor is at world z = 0)
    trunk: str = "trunk"


def _fmt(v) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(v))


def _quat(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def check_level(cfg, g_C, csp, where) -> float:
    """The simulation's floor is a horizontal plane under gravity: refuse a ramp (M12) rather
    than simulate a different robot. Returns the height of the support plane in C."""
    n = np.asarray(cfg.normal, dtype=float)
    if np.max(np.abs(n - [0.0, 0.0, 1.0])) > LEVEL_TOL:
        raise TipqpError(cfg.file, "support.normal", "[0, 0, 1] for `tipqp simulate` (level floor)", n.tolist())
    g = np.asarray(g_C, dtype=float)
    if np.max(np.abs(g[:2])) > LEVEL_TOL * max(1.0, abs(g[2])):
        raise TipqpError(
            where, "initial.gravity", "gravity along -z of C for `tipqp simulate` (level floor)", g.tolist()
        )
    z = np.asarray(csp, dtype=float)[:, 2]
    if np.ptp(z) > LEVEL_TOL:
        raise TipqpError(where, "support.csp", "vertices on one horizontal plane for `tipqp simulate`", z.tolist())
    return float(z[0])


def _pin_model(cfg):
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(cfg.urdf), pin.JointModelFreeFlyer())
    if cfg.locked:
        q_ref = pin.neutral(model)
        ids = []
        for name, value in cfg.locked.items():
            jid = model.getJointId(name)
            j = model.joints[jid]
            if j.nq == 2:  # continuous joint: (cos, sin)
                q_ref[j.idx_q : j.idx_q + 2] = [np.cos(value), np.sin(value)]
            else:
                q_ref[j.idx_q] = value
            ids.append(jid)
        model = pin.buildReducedModel(model, ids, q_ref)
    return model


def _joint_axes(model):
    """Each joint's motion subspace in its own frame (LOCAL), linear first."""
    import pinocchio as pin

    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    axes = {}
    for j in range(2, model.njoints):
        J = pin.getJointJacobian(model, data, j, pin.LOCAL)
        S = J[:, model.joints[j].idx_v]
        axes[j] = S
    return axes


def build_mjcf(
    cfg,
    points: np.ndarray,
    contact: ContactModel = ContactModel(),
    error: ModelError = ModelError(),
    base_pose=(0.0, 0.0, 0.0),
) -> SimModel:
    """MJCF text: floor plane at z = 0, trunk (frame C) on a free joint starting at base_pose
    with its support plane on the floor, every other planned joint a hinge or slide; a contact
    sphere touching the floor at each of points (in C, on one horizontal plane)."""
    model = _pin_model(cfg)
    axes = _joint_axes(model)
    z_support = float(points[0][2])
    virtual = set(cfg.virtual_joints)
    planned = {n: i for i, n in enumerate(cfg.joints) if n not in virtual}
    children: dict[int, list[int]] = {}
    for j in range(2, model.njoints):
        children.setdefault(model.parents[j], []).append(j)

    sites: dict[int, list[str]] = {}
    for fr in model.frames:
        if fr.name in [lp.frame for lp in cfg.loads]:
            sites.setdefault(fr.parentJoint, []).append(
                f'<site name={quoteattr("load:" + fr.name)} pos="{_fmt(fr.placement.translation)}" size="0.005"/>'
            )
    root_frame = model.frames[model.getFrameId(cfg.root_link)]
    if root_frame.parentJoint != 1 or np.max(np.abs(root_frame.placement.homogeneous - np.eye(4))) > 1e-12:
        raise TipqpError(
            cfg.file, "robot.root_link", "the URDF's root link (frame C on the floating base)", cfg.root_link
        )

    names_seen = []

    def inertial(j, shift=(0.0, 0.0, 0.0)) -> str:
        I = model.inertias[j]
        m = float(I.mass)
        c = np.asarray(I.lever) + np.asarray(shift)
        Ic = np.asarray(I.inertia)
        if m <= 0.0:
            # MuJoCo refuses a moving body without mass; a massless link between joints is legal
            # in tipqp's URDF rule (its children carry the mass), so give it a negligible one.
            m, Ic = 1e-9, np.eye(3) * MIN_INERTIA
        lowest = float(np.linalg.eigvalsh(0.5 * (Ic + Ic.T)).min())
        if lowest < -NEGATIVE_INERTIA_TOL * max(1.0, float(np.trace(Ic))):
            raise TipqpError(
                cfg.urdf,
                f"inertia of the links moved by joint {model.names[j]}",
                "principal moments >= 0 (kg m^2)",
                np.linalg.eigvalsh(0.5 * (Ic + Ic.T)).tolist(),
            )
        if lowest < MIN_INERTIA:
            # MuJoCo needs every principal moment positive; a point mass (zero inertia about its
            # centre, legal in tipqp's URDF rules) or a thin rod gets MIN_INERTIA added to each
            Ic = Ic + np.eye(3) * (MIN_INERTIA - min(lowest, 0.0))
        full = [Ic[0, 0], Ic[1, 1], Ic[2, 2], Ic[0, 1], Ic[0, 2], Ic[1, 2]]
        return f'<inertial pos="{_fmt(c)}" mass="{m!r}" fullinertia="{_fmt(full)}"/>'

    def body(j, indent) -> list[str]:
        name = model.names[j]
        pl = model.jointPlacements[j]
        S = axes[j]
        if np.linalg.norm(S[3:]) > 1e-12 and np.linalg.norm(S[:3]) < 1e-12:
            kind, axis = "hinge", S[3:]
        elif np.linalg.norm(S[3:]) < 1e-12 and np.linalg.norm(S[:3]) > 1e-12:
            kind, axis = "slide", S[:3]
        else:
            raise TipqpError(
                cfg.urdf,
                f"joint {name}",
                "revolute, continuous or prismatic joints (axis through the joint frame)",
                f"motion subspace {S.tolist()}",
            )
        if name not in planned:
            raise TipqpError(
                cfg.file, "joints.names", "every movable URDF joint planned or locked", f"{name} is neither"
            )
        names_seen.append(name)
        pad = " " * indent
        out = [
            f'{pad}<body name={quoteattr(model.names[j])} pos="{_fmt(pl.translation)}" quat="{_fmt(_quat(pl.rotation))}">',
            f"{pad}  {inertial(j)}",
            f'{pad}  <joint name={quoteattr(name)} type="{kind}" axis="{_fmt(axis)}" limited="false" damping="0" armature="0"/>',
        ]
        out += [f"{pad}  {s}" for s in sites.get(j, [])]
        for c in children.get(j, []):
            out += body(c, indent + 2)
        out.append(f"{pad}</body>")
        return out

    geoms = []
    contact_names = []
    condim = 1 if contact.friction == 0.0 else 3
    fric = max(contact.friction, 0.0)
    for i, v in enumerate(np.asarray(points, dtype=float)):
        gname = f"contact_{i + 1}"
        contact_names.append(gname)
        centre = v + np.array([0.0, 0.0, CONTACT_RADIUS])
        geoms.append(
            f'<geom name="{gname}" type="sphere" size="{CONTACT_RADIUS!r}" pos="{_fmt(centre)}" '
            f'contype="1" conaffinity="0" condim="{condim}" friction="{fric!r} 0 0" mass="0"/>'
        )
        # a touch sensor sums the normal forces of the contacts inside its site: this sphere's
        geoms.append(f'<site name="{gname}" type="sphere" size="{2 * CONTACT_RADIUS!r}" pos="{_fmt(centre)}"/>')
    x0, y0, yaw0 = base_pose
    trunk_pos = np.array([x0, y0, -z_support])
    trunk_quat = np.array([np.cos(yaw0 / 2), 0.0, 0.0, np.sin(yaw0 / 2)])
    d0, d1 = (float(x) for x in contact.impedance)
    solimp = f"{d0!r} {d1!r} 0.001 0.5 2"  # d from d0 at no penetration to d1 at 1 mm
    lines = [
        f"<mujoco model={quoteattr('tipqp_' + cfg.robot)}>",
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="false"/>',
        f'  <option timestep="{contact.timestep!r}" gravity="0 0 -9.81" integrator="Euler" cone="pyramidal">',
        '    <flag energy="disable"/>',
        "  </option>",
        f'  <default><geom solref="{contact.time_constant!r} {contact.damping_ratio!r}" solimp="{solimp}"/></default>',
        "  <worldbody>",
        '    <geom name="floor" type="plane" size="0 0 1" contype="0" conaffinity="1" condim="%d" friction="%r 0 0"/>'
        % (condim, fric),
        f'    <body name="trunk" pos="{_fmt(trunk_pos)}" quat="{_fmt(trunk_quat)}">',
        '      <freejoint name="base"/>',
        f"      {inertial(1, error.trunk_com_shift)}",
    ]
    lines += [f"      {g}" for g in geoms]
    lines += [f"      {s}" for s in sites.get(1, [])]
    for c in children.get(1, []):
        lines += body(c, 6)
    lines += ["    </body>", "  </worldbody>", "  <sensor>"]
    lines += [f'    <touch name="{g}" site="{g}"/>' for g in contact_names]
    lines += ["  </sensor>", "</mujoco>"]
    missing = [n for n in planned if n not in names_seen and n not in cfg.locked]
    if missing:
        raise TipqpError(cfg.file, "joints.names", "joints the URDF has (movable)", missing)
    order = [n for n in cfg.joints if n in names_seen]
    return SimModel(
        xml="\n".join(lines) + "\n",
        joint_names=order,
        planner_index=[planned[n] for n in order],
        load_sites=["load:" + lp.frame for lp in cfg.loads],
        contact_geoms=contact_names,
        support_height=z_support,
    )
