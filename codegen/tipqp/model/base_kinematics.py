"""The constant map P from wheel rates to the trunk's body twist, V_C = P qdot_w (paper sec. 2.2).

Every base is planar: the trunk frame C moves in its own xy plane with the body twist
V_C = (vx, vy, 0, 0, 0, wz) (linear first). A wheel i has its spin axis a_i in that plane,
its ground contact point c_i (in C) and radius r; spinning at qdot_i it moves the material
point at the contact with v_c = v + wz e_z x c_i + r qdot_i t_i, t_i = e_z x a_i. Free
rollers whose axis makes the angle alpha with a_i leave the direction normal to the roller
axis free; the roller axis direction s_i = cos(alpha) a_i + sin(alpha) t_i must not slip:

    s_i . (v + wz e_z x c_i) + r sin(alpha) qdot_i = 0.

alpha = 90 deg is an omni wheel (rollers along t_i), 45 deg a mecanum wheel. A conventional
wheel (differential drive) has no rollers: both the rolling row (along t_i) and the lateral
row (along a_i, a constraint on the base alone) hold. P is the exact inverse of these rows
on the twists the wheels can produce, never typed in.
"""

from __future__ import annotations

import numpy as np

E_Z = np.array([0.0, 0.0, 1.0])


def _planar_to_twist(planar: np.ndarray) -> np.ndarray:
    """(3 x n) rows vx, vy, wz -> (6 x n) body twist rows, linear first."""
    P = np.zeros((6, planar.shape[1]))
    P[0], P[1], P[5] = planar[0], planar[1], planar[2]
    return P


def omni_wheel_P(angles_rad, wheel_radius: float, contact_radius: float) -> np.ndarray:
    """P (6 x n) for omni wheels whose spin axes point radially at the given angles.

    A wheel spinning at qdot about its radial axis a = (cos, sin, 0), touching the ground at
    contact_radius * a, moves its contact point along t = (-sin, cos, 0) at r*qdot; rolling
    without slip along t gives r qdot_i = -(t_i . v + d w_z). The rollers leave the radial
    direction free, so the n x 3 map is inverted (least squares for n > 3).
    """
    angles = np.asarray(angles_rad, dtype=float)
    t = np.stack([-np.sin(angles), np.cos(angles)], axis=1)
    wheel_from_base = -np.hstack([t, np.full((len(angles), 1), contact_radius)]) / wheel_radius
    planar = np.linalg.pinv(wheel_from_base)  # rows vx, vy, wz
    return _planar_to_twist(planar)


def roller_wheel_rows(axes: np.ndarray, contacts: np.ndarray, radius: float, roller_angles_rad) -> np.ndarray:
    """(n x 3) map [vx, vy, wz] -> qdot_w of wheels with free rollers (the no-slip row above)."""
    rows = []
    for a, c, alpha in zip(axes, contacts, np.asarray(roller_angles_rad, dtype=float)):
        t = np.cross(E_Z, a)
        s = np.cos(alpha) * a + np.sin(alpha) * t
        # s . (v + wz e_z x c) as a row over (vx, vy, wz)
        row = np.array([s[0], s[1], s @ np.cross(E_Z, c)])
        rows.append(-row / (radius * np.sin(alpha)))
    return np.array(rows)


def roller_wheel_P(axes, contacts, radius: float, roller_angles_rad) -> np.ndarray:
    """P (6 x n) of a holonomic base on omni/mecanum wheels (any layout, n >= 3)."""
    return _planar_to_twist(np.linalg.pinv(roller_wheel_rows(np.asarray(axes, float), np.asarray(contacts, float),
                                                             radius, roller_angles_rad)))


def mecanum_P(centres_xy, radius: float, roller_angles_rad) -> np.ndarray:
    """Mecanum wheels with spin axes along +y of C and contacts right below the given centres."""
    centres = np.asarray(centres_xy, dtype=float)
    axes = np.tile([0.0, 1.0, 0.0], (len(centres), 1))
    contacts = np.hstack([centres, np.full((len(centres), 1), -radius)])
    return roller_wheel_P(axes, contacts, radius, roller_angles_rad)


def differential_P(track_width: float, radius: float, axle_x: float = 0.0) -> np.ndarray:
    """P (6 x 2) of two conventional wheels [left, right] on a common axle along y at x = axle_x.

    Spin axes +y for both, so a positive rate drives the base forward (+x). Both wheels' lateral rows
    s = a_i give vy + wz x_i = 0: the base cannot slide sideways (nonholonomic); the rolling
    rows then fix (vx, wz) from the two rates.
    """
    a = np.array([0.0, 1.0, 0.0])
    t = np.cross(E_Z, a)
    rows = []
    for y in (track_width / 2.0, -track_width / 2.0):
        c = np.array([axle_x, y, -radius])
        # rolling: t.(v + wz e_z x c) + r qdot = 0 ; lateral: a.(v + wz e_z x c) = 0
        rows.append([t[0], t[1], t @ np.cross(E_Z, c)])
        rows.append([a[0], a[1], a @ np.cross(E_Z, c)])
    G = np.array(rows)                     # 4 x 3, rows (roll L, lat L, roll R, lat R)
    B = np.zeros((4, 2))
    B[0, 0] = -radius
    B[2, 1] = -radius                      # G [vx vy wz] = B qdot_w
    planar = np.linalg.lstsq(G, B, rcond=None)[0]
    return _planar_to_twist(planar)


def planar_twist_P() -> np.ndarray:
    """A holonomic base commanded by (vx, vy, wz) directly: the first three rates are V_C."""
    return _planar_to_twist(np.eye(3))


def fixed_P() -> np.ndarray:
    """A fixed base: no base rates, V_C = 0."""
    return np.zeros((6, 0))


def wheel_contact_points(base: dict) -> np.ndarray | None:
    """Ground contact points (n x 3, in C) of a wheeled base, or None for a planar/fixed base."""
    kind = base["type"]
    r = base.get("wheel_radius")
    if kind == "omni":
        ang = np.radians(base["wheel_angles_deg"])
        d = base["contact_radius"]
        return np.stack([d * np.cos(ang), d * np.sin(ang), np.full(len(ang), -r)], axis=1)
    if kind == "mecanum":
        c = np.asarray(base["wheel_positions"], dtype=float)
        return np.hstack([c, np.full((len(c), 1), -r)])
    if kind == "differential":
        w, x = base["track_width"], base.get("axle_x", 0.0)
        return np.array([[x, w / 2.0, -r], [x, -w / 2.0, -r]])
    return None


def shrink_polygon(points, normal, margin: float, file, name: str) -> np.ndarray:
    """Convex hull of points on the support plane, each edge moved inwards by margin (m).

    The vertices come back counter-clockwise about normal (the CSP convention, docs/model.md
    M9), at the intersections of consecutive shifted edge lines.
    """
    from ..errors import TipqpError

    pts = np.asarray(points, dtype=float)
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    # In-plane basis (u, w) with u x w = n, so counter-clockwise in 2-D is counter-clockwise about n.
    u = np.cross(n, [1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.cross(n, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    origin = pts[0]
    xy = np.stack([(pts - origin) @ u, (pts - origin) @ w], axis=1)
    hull = _hull_ccw(xy)
    if len(hull) < 3:
        raise TipqpError(file, name, "contact points spanning an area (add support.extra_contacts, e.g. casters)", f"{len(hull)} hull vertices")
    k = len(hull)
    lines = []
    for i in range(k):
        a, b = hull[i], hull[(i + 1) % k]
        d = (b - a) / np.linalg.norm(b - a)
        inward = np.array([-d[1], d[0]])      # left of a counter-clockwise edge
        lines.append((a + margin * inward, d))
    out = []
    for i in range(k):
        (p1, d1), (p2, d2) = lines[i - 1], lines[i]
        # p1 + s d1 = p2 + t d2
        s_t = np.linalg.solve(np.array([d1, -d2]).T, p2 - p1)
        out.append(p1 + s_t[0] * d1)
    out = np.array(out)
    # A margin too large for the polygon turns edges inside out.
    for i in range(k):
        e_old = hull[(i + 1) % k] - hull[i]
        e_new = out[(i + 1) % k] - out[i]
        if e_old @ e_new <= 0:
            raise TipqpError(file, name, "a margin smaller than the support polygon's inradius", margin)
    return origin + np.outer(out[:, 0], u) + np.outer(out[:, 1], w)


def _hull_ccw(xy: np.ndarray) -> np.ndarray:
    """Andrew's monotone chain: strictly convex hull, counter-clockwise."""
    pts = sorted(map(tuple, np.round(xy, 15)))
    pts = list(dict.fromkeys(pts))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-12:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-12:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])
