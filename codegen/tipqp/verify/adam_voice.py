"""A third voice: adam-robotics (an independent rigid-body implementation that builds CasADi
expressions straight from the URDF) against tipqp's symbolic F^S, mass rows and kinematics.

adam's floating base uses the body-fixed velocity of the root link, as Pinocchio's free flyer
does, so with the base at the identity its first six rows are the support wrench in C.
adam is given the planner's URDF joints only (a planar base's rates are no joints; they enter
through P); joints the config locks at 0 are welded by being left out.

adam is a voice, not a gate: a robot it cannot read (its defects are in docs/verify.md) gives a
skipped row with the reason in one line, never a traceback, and its URDF parser's warnings
("Unknown tag ...") are swallowed.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import casadi as ca
import numpy as np

from ..model.urdf_limits import read_urdf_joints, read_urdf_root
from .checks import CheckResult, rel_err
from .numeric_model import planner_joint_columns
from .samples import random_states

ROW = "adam-robotics third voice"


def adam_available() -> str | None:
    """None when adam (with its CasADi backend) imports, else the reason it does not."""
    try:
        from adam.casadi import KinDynComputations  # noqa: F401
        from adam.core.constants import Representations  # noqa: F401
    except Exception as exc:  # an optional test dependency: report why, never crash verify
        return f"adam-robotics not importable ({type(exc).__name__}: {exc}); pip install 'adam-robotics[casadi]==0.5.0'"
    return None


def adam_cannot_model(urdf: Path) -> str | None:
    """The reason adam-robotics 0.5.0 is known to fail on this URDF, or None.

    Any prismatic joint, planned or not, breaks its CRBA and RNEA: the motion subspace is built
    as vertcat(axis, zeros(3), zeros(3), zeros(3)), 12 x 1 instead of 6 x 1."""
    joints, _ = read_urdf_joints(urdf)
    prismatic = sorted(n for n, j in joints.items() if j.type == "prismatic")
    if prismatic:
        more = f" and {len(prismatic) - 1} more" if len(prismatic) > 1 else ""
        return (
            f"adam-robotics 0.5.0 builds a prismatic joint's motion subspace as 12x1 "
            f"(the URDF has {prismatic[0]}{more}; docs/verify.md)"
        )
    return None


def urdf_with_inertial_origins(urdf: Path, out_dir: Path) -> Path:
    """The URDF itself, or a copy in out_dir where every <inertial> without <origin> gets the
    one the URDF spec implies (identity); adam 0.5.0 dereferences the missing origin."""
    root = read_urdf_root(urdf)
    bare = [el for el in root.iter("inertial") if el.find("origin") is None]
    if not bare:
        return urdf
    for el in bare:
        el.insert(0, ET.Element("origin", xyz="0 0 0", rpy="0 0 0"))
    # meshes and includes are not read by adam; the copy keeps the file name for its messages
    out = Path(out_dir) / urdf.name
    ET.ElementTree(root).write(out, encoding="unicode", xml_declaration=True)
    return out


def _adam_functions(cfg, urdf: Path):
    from adam.casadi import KinDynComputations
    from adam.core.constants import Representations

    g = ca.SX.sym("g", 3)
    joints = [cfg.joints[j] for j in planner_joint_columns(cfg)]  # a planar base's rates are no URDF joints
    # urdf_parser_py prints a line per tag it does not know (gazebo, transmission, ...)
    with contextlib.redirect_stderr(io.StringIO()):
        kd = KinDynComputations(str(urdf), joints)
    kd.set_frame_velocity_representation(Representations.BODY_FIXED_REPRESENTATION)
    kd.g = ca.vertcat(g, ca.SX.zeros(3))  # gravity as an input: adam's algorithms take it symbolically
    H = ca.SX.eye(4)
    s, sd = ca.SX.sym("s", len(joints)), ca.SX.sym("sd", len(joints))
    vb = ca.SX.sym("vb", 6)
    M = kd.mass_matrix(H, s)
    h = kd.bias_force(H, s, vb, sd)
    poses = [kd.forward_kinematics(f, H, s) for f in cfg.frames]
    return (
        ca.Function("adam_M", [s], [M]),
        ca.Function("adam_h", [s, vb, sd, g], [h]),
        ca.Function("adam_fk", [s], [ca.horzcat(*poses)]),
    )


def adam_checks(sym, n=200, seed=9, tol=1e-9) -> list[CheckResult]:
    cfg = sym.cfg
    nonzero = sorted(n for n, v in cfg.locked.items() if v != 0.0)
    if nonzero:
        # adam has no reduced model: a movable joint left out of its joint list is welded at
        # its URDF zero (which is exact for joints locked at 0), never at another value.
        # Reported as a skipped row, not silently dropped.
        names = ", ".join(f"{n} = {cfg.locked[n]:g}" for n in nonzero)
        return [_skipped(f"adam-robotics cannot lock joints at a non-zero value ({names})", tol)]
    reason = adam_available()
    if reason:
        return [CheckResult(ROW, 0, np.inf, tol, reason)]
    known = adam_cannot_model(cfg.urdf)
    if known:
        return [_skipped(known, tol)]
    try:
        return _adam_rows(sym, n, seed, tol)
    except Exception as exc:  # a defect of the third voice on a valid URDF: reported, never a traceback
        msg = " ".join(str(exc).split())
        return [_skipped(f"adam-robotics failed on this robot: {type(exc).__name__}: {msg[:200]}", tol)]


def _skipped(reason: str, tol: float) -> CheckResult:
    return CheckResult(ROW, 0, float("nan"), tol, f"skipped: {reason}", skipped=True)


def _adam_rows(sym, n, seed, tol) -> list[CheckResult]:
    cfg = sym.cfg
    with tempfile.TemporaryDirectory(prefix="tipqp-adam-") as tmp:
        Mf, hf, fkf = _adam_functions(cfg, urdf_with_inertial_origins(cfg.urdf, Path(tmp)))
    mon = sym.functions["monitor"]
    fk = sym.rigid_body["frames"]
    nw = len(cfg.wheel_joints)
    real = planner_joint_columns(cfg)
    pin_sel = _pin_selection(sym)
    e_F = e_fk = 0.0
    for q, qd_prev, qd, g, load, _, _, csp in random_states(cfg, n, seed):
        vb = cfg.P @ qd_prev[:nw]
        qdd = (qd - qd_prev) / cfg.dt
        a_full = np.concatenate([cfg.P @ qdd[:nw], qdd[real]])
        M = np.array(Mf(q[real]))
        h = np.array(hf(q[real], vb, qd_prev[real], g)).ravel()
        Ha = np.array(fkf(q[real]))
        F_adam = M[:6] @ a_full + h[:6] - _load_wrench(cfg, Ha, g, load)
        F_sym = np.array(mon(q, qd_prev, qd, g, load, csp)[1]).ravel()
        e_F = max(e_F, rel_err(F_sym, F_adam))
        p, R = (np.array(x) for x in fk(pin_sel @ q))
        for i in range(len(cfg.frames)):
            e_fk = max(
                e_fk, rel_err(p[:, i], Ha[:3, 4 * i + 3]), rel_err(R[:, 3 * i : 3 * i + 3], Ha[:3, 4 * i : 4 * i + 3])
            )
    return [
        CheckResult("support wrench: CasADi vs adam-robotics (body-fixed floating base)", n, e_F, tol),
        CheckResult("planner frame placements: CasADi vs adam-robotics", n, e_fk, tol),
    ]


def _pin_selection(sym):
    from ..symbolic.quantities import RigidBody

    return np.array(RigidBody(sym.rigid_body, sym.info, sym.cfg).sel)


def _load_wrench(cfg, poses, g, load):
    F = np.zeros(6)
    ghat = g / np.linalg.norm(g)
    nee = len(cfg.end_effectors)
    for k in range(len(cfg.loads)):
        p = poses[:3, 4 * (nee + k) + 3]
        f = load[k] * ghat
        F += np.concatenate([f, np.cross(p, f)])
    return F
