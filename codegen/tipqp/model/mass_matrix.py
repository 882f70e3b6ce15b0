"""The planned joints' joint-space mass matrix is positive definite (checked at the reference pose).

Since a URDF may carry massless links and point masses (model/urdf_inertials.py), "every movable
joint moves some mass" no longer implies it: a revolute joint that turns only point masses on its
axis has no inertia, and two joints that move the same point masses the same way (iCub's neck_roll
and neck_yaw, measured: the Jacobi-scaled mass matrix has the eigenvalue 4.4e-15) give a singular
matrix. Computed here from the URDF with the links' placements (model/urdf_tree.py) at the
reference pose: locked joints at their values, the planned ones at 0. M = sum over links of
m Jv'Jv + Jw' I Jw, Jv and Jw the link's mass-centre Jacobian columns of the planned joints above it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import TipqpError
from .urdf_inertials import SCALE_LENGTH
from .urdf_tree import UrdfTree

DIAG_RTOL = 1e-9  # a revolute joint's inertia below 1e-9 x m (1 mm)^2 of what it moves is none
EIG_MIN = 1e-9  # smallest eigenvalue of the Jacobi-scaled mass matrix (1 on its diagonal)


def check_planned_mass_matrix(
    config: Path, root_el: ET.Element, tree: UrdfTree, planned: list[str], values: dict[str, float]
) -> None:
    """Refuse planned joints whose joint-space mass matrix is singular; names the joint(s)."""
    joints = [n for n in planned if n in tree.joints]
    if not joints:
        return
    M, moved = _mass_matrix(root_el, tree, joints, values)
    for k, n in enumerate(joints):
        prismatic = tree.joints[n].type == "prismatic"
        floor = 0.0 if prismatic else DIAG_RTOL * moved[k] * SCALE_LENGTH**2
        if not M[k, k] > floor:
            raise TipqpError(
                config,
                "joints.names",
                "planned joints whose mass matrix is positive definite (each moves mass or inertia along its motion)",
                f"{n} moves {moved[k]:.6g} kg but {M[k, k]:.3g} {'kg' if prismatic else 'kg m^2'} along its motion "
                "(point masses on its axis) at the reference pose",
            )
    d = np.sqrt(np.diag(M))
    eig, vec = np.linalg.eigh(M / np.outer(d, d))
    if eig[0] < EIG_MIN:
        v = vec[:, 0]
        pair = [joints[i] for i in np.argsort(-np.abs(v))[:2]]
        raise TipqpError(
            config,
            "joints.names",
            "planned joints whose mass matrix is positive definite (lock one of two that move the same masses alike)",
            f"{pair[0]} and {pair[1]} move the same masses the same way at the reference pose "
            f"(the Jacobi-scaled mass matrix's smallest eigenvalue {eig[0]:.3g})",
        )


def _mass_matrix(root_el: ET.Element, tree: UrdfTree, joints: list[str], values: dict[str, float]):
    axes = []
    for n in joints:
        R, p = (np.array(x) for x in tree.placement(tree.joints[n].child, values))
        a = np.array(tree.joints[n].axis, dtype=float)
        a /= np.abs(a).max()  # an axis written as 1e200 0 0 would overflow the norm
        axes.append((R @ (a / np.linalg.norm(a)), p, tree.joints[n].type == "prismatic"))
    below = [set(tree.subtree_links(n)) for n in joints]
    M = np.zeros((len(joints), len(joints)))
    moved = np.zeros(len(joints))
    for link in root_el.findall("link"):
        name = link.get("name") or ""
        body = _body(link)
        if body is None:
            continue
        m, c, I = body
        R, p = (np.array(x) for x in tree.placement(name, values))
        com, Iw = p + R @ c, R @ I @ R.T
        Jv, Jw = np.zeros((3, len(joints))), np.zeros((3, len(joints)))
        for k, (a, o, prismatic) in enumerate(axes):
            if name in below[k]:
                moved[k] += m
                if prismatic:
                    Jv[:, k] = a
                else:
                    Jv[:, k], Jw[:, k] = np.cross(a, com - o), a
        M += m * Jv.T @ Jv + Jw.T @ Iw @ Jw
    return M, moved


def _body(link: ET.Element):
    """(mass, mass centre and inertia in the link frame) of a link check_urdf_inertials accepted."""
    el = link.find("inertial")
    if el is None:
        return None
    m = float(el.find("mass").get("value"))  # type: ignore[union-attr, arg-type]
    t = el.find("inertia")
    v = {k: float(t.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}  # type: ignore[union-attr, arg-type]
    I = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    origin = el.find("origin")
    xyz = [float(s) for s in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
    r, pt, y = [float(s) for s in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
    Ro = _rz(y) @ _ry(pt) @ _rx(r)
    return m, Ro @ np.array(xyz), Ro @ I @ Ro.T


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
