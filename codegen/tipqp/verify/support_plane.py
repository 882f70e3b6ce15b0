"""Check: the generated static ZMP lies where the robot's wheels touch the ground (issue 15, item 1).

The other static check compares the ZMP with the centre of mass on the config's own support
plane, so a config whose plane is not the one the wheels stand on (frame C silently the URDF
root, a CSP at the wrong height) passed it. This one finds the plane from the URDF through
Pinocchio alone: each wheel joint's placement and spin axis in the free flyer's frame, the
radius from the wheel link's collision cylinder or sphere (Pinocchio's geometry model of the
URDF without its meshes; the config's radius only when the URDF has no such shape), the contact the lowest point of the wheel circle
with the robot standing on level ground (gravity along -z of C). The standing robot's ZMP (zero
rates, no load) must be its centre of mass projected along gravity onto that plane, and the
contacts must lie on one level plane.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .checks import CheckResult
from .numeric_model import NumericModel
from .samples import random_states

NAME = "static ZMP on the wheel-contact plane measured in the URDF = centre of mass projected (m)"


def _wheel_radii(num: NumericModel, wheels: list[str]) -> dict[str, float]:
    """joint -> radius of the largest collision cylinder or sphere on its child link (Pinocchio's parser)."""
    try:
        geom = _collision_model(num)
    except Exception:  # a URDF Pinocchio's geometry parser refuses: no shapes measured, the typed radius is used
        return {}
    out: dict[str, float] = {}
    for w in wheels:
        jid = num.model.getJointId(w)
        for go in geom.geometryObjects:
            shape = go.geometry
            radius = getattr(shape, "radius", None)
            kind = type(shape).__name__
            if go.parentJoint == jid and radius is not None and kind in ("Cylinder", "Sphere"):
                out[w] = max(out.get(w, 0.0), float(radius))
    return out


def _collision_model(num: NumericModel):
    """Pinocchio's collision model of the URDF with its mesh shapes left out: a published URDF names
    meshes by package:// paths that need not be installed, and only cylinders and spheres are read."""
    import tempfile
    import xml.etree.ElementTree as ET

    tree = ET.parse(num.cfg.urdf)
    for link in tree.getroot().findall("link"):
        for col in link.findall("collision"):
            if col.find("geometry/mesh") is not None:
                link.remove(col)
    with tempfile.TemporaryDirectory() as d:
        copy = f"{d}/collision.urdf"
        tree.write(copy)
        return pin.buildGeomFromUrdf(num.model, copy, pin.GeometryType.COLLISION)


def support_plane_check(sym, n: int = 200, seed: int = 7, tol: float = 1e-9) -> CheckResult:
    cfg = sym.cfg
    wheels = [w for w in cfg.wheel_joints if w not in cfg.virtual_joints]
    if not wheels:
        return CheckResult(NAME, 0, 0.0, tol, f"skipped: a {cfg.base.get('type')} base has no wheels", skipped=True)
    num = NumericModel(cfg, sym.info)
    radii = _wheel_radii(num, wheels)
    typed = [w for w in wheels if w not in radii]
    mon = sym.functions["monitor"]
    zeros = np.zeros(cfg.nq)
    g = np.array([0.0, 0.0, -9.81])
    down = g / np.linalg.norm(g)
    worst, spread_worst, height = 0.0, 0.0, 0.0
    for q, *_ in random_states(cfg, n, seed):
        qp = num.q_pin(q)
        pin.computeJointJacobians(num.model, num.data, qp)
        contacts = []
        for w in wheels:
            jid = num.model.getJointId(w)
            centre = np.array(num.data.oMi[jid].translation)
            J = pin.getJointJacobian(num.model, num.data, jid, pin.LOCAL_WORLD_ALIGNED)
            axis = np.array(J[3:, num.model.joints[jid].idx_v])
            axis /= np.linalg.norm(axis)
            rim = down - (down @ axis) * axis  # the wheel circle's lowest direction
            r = radii.get(w, cfg.base["wheel_radius"])
            contacts.append(centre + r * rim / np.linalg.norm(rim))
        z = np.array([c[2] for c in contacts])
        height = float(np.mean(z))
        spread_worst = max(spread_worst, float(np.max(z) - np.min(z)))
        zmp = np.array(mon(q, zeros, zeros, g, np.zeros(len(cfg.loads)), cfg.csp.reshape(-1))[2]).ravel()
        c = num.com(q)
        expected = np.array([c[0], c[1], height])
        worst = max(worst, float(np.max(np.abs(zmp - expected))))
    detail = f"contact plane z = {height:.6g} m in C, config's CSP plane z = {cfg.csp[0, 2]:.6g} m"
    if spread_worst > tol:
        detail += f"; CONTACTS NOT LEVEL: heights spread {spread_worst:.3g} m"
    if typed:
        detail += f"; radius typed in the config for {', '.join(typed)} (no collision cylinder or sphere)"
    return CheckResult(NAME, n, max(worst, spread_worst), tol, detail)
