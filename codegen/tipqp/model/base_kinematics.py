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

import math
from fractions import Fraction

import numpy as np

from . import exact

E_Z = np.array([0.0, 0.0, 1.0])

# Every number below reaches generated code, so it is computed exactly (model/exact.py) and
# rounded once: no BLAS kernel, SIMD path or libm variant can change a bit of P.


def _planar_to_twist(planar) -> np.ndarray:
    """(3 x n) rows vx, vy, wz -> (6 x n) body twist rows, linear first."""
    planar = np.asarray(planar, dtype=float).reshape(3, -1)
    P = np.zeros((6, planar.shape[1]))
    P[0], P[1], P[5] = planar[0], planar[1], planar[2]
    return P


def _exact_pinv_to_twist(rows: exact.Matrix) -> np.ndarray:
    return _planar_to_twist(exact.to_floats(exact.least_squares(rows)))


def omni_wheel_P(angles_deg, wheel_radius: float, contact_radius: float) -> np.ndarray:
    """P (6 x n) for omni wheels whose spin axes point radially at the given angles (degrees).

    A wheel spinning at qdot about its radial axis a = (cos, sin, 0), touching the ground at
    contact_radius * a, moves its contact point along t = (-sin, cos, 0) at r*qdot; rolling
    without slip along t gives r qdot_i = -(t_i . v + d w_z). The rollers leave the radial
    direction free, so the n x 3 map is inverted (least squares for n > 3).
    """
    r, d = Fraction(wheel_radius), Fraction(contact_radius)
    rows = []
    for ang in angles_deg:
        s, c = exact.sin_cos_deg(ang)
        rows.append([Fraction(s) / r, -Fraction(c) / r, -d / r])  # -(t_x, t_y, d) / r
    return _exact_pinv_to_twist(rows)


def _roller_rows_exact(axes, contacts, radius: float, roller_angles_deg) -> exact.Matrix:
    rows = []
    r = Fraction(radius)
    for a, c, alpha in zip(axes, contacts, roller_angles_deg):
        ax, ay = Fraction(float(a[0])), Fraction(float(a[1]))
        cx, cy = Fraction(float(c[0])), Fraction(float(c[1]))
        sa, ca_ = (Fraction(v) for v in exact.sin_cos_deg(alpha))
        tx, ty = -ay, ax  # t = e_z x a
        sx, sy = ca_ * ax + sa * tx, ca_ * ay + sa * ty  # roller axis s = cos(alpha) a + sin(alpha) t
        # s . (v + wz e_z x c) as a row over (vx, vy, wz); e_z x c = (-c_y, c_x, 0)
        k = -1 / (r * sa)
        rows.append([k * sx, k * sy, k * (sy * cx - sx * cy)])
    return rows


def roller_wheel_rows(axes, contacts, radius: float, roller_angles_deg) -> np.ndarray:
    """(n x 3) map [vx, vy, wz] -> qdot_w of wheels with free rollers (the no-slip row above)."""
    return np.array(exact.to_floats(_roller_rows_exact(axes, contacts, radius, roller_angles_deg)))


def roller_wheel_P(axes, contacts, radius: float, roller_angles_deg) -> np.ndarray:
    """P (6 x n) of a holonomic base on omni/mecanum wheels (any layout, n >= 3; angles in degrees)."""
    return _exact_pinv_to_twist(_roller_rows_exact(axes, contacts, radius, roller_angles_deg))


def mecanum_P(centres_xy, radius: float, roller_angles_deg) -> np.ndarray:
    """Mecanum wheels with spin axes along +y of C and contacts right below the given centres."""
    centres = [[float(v) for v in c] for c in centres_xy]
    axes = [[0.0, 1.0, 0.0]] * len(centres)
    contacts = [[c[0], c[1], -float(radius)] for c in centres]
    return roller_wheel_P(axes, contacts, radius, roller_angles_deg)


def differential_P(track_width: float, radius: float, axle_x: float = 0.0) -> np.ndarray:
    """P (6 x 2) of two conventional wheels [left, right] on a common axle along y at x = axle_x.

    Spin axes +y for both, so a positive rate drives the base forward (+x). Both wheels' lateral rows
    s = a_i give vy + wz x_i = 0: the base cannot slide sideways (nonholonomic); the rolling
    rows then fix (vx, wz) from the two rates.
    """
    x, r = Fraction(axle_x), Fraction(radius)
    rows, B = [], []
    for k, y in enumerate((Fraction(track_width) / 2, -Fraction(track_width) / 2)):
        # contact c = (x, y, -r); t = e_z x a = (-1, 0, 0); e_z x c = (-y, x, 0)
        rows.append([Fraction(-1), Fraction(0), y])  # rolling: t.(v + wz e_z x c) + r qdot = 0
        rows.append([Fraction(0), Fraction(1), x])  # lateral: a.(v + wz e_z x c) = 0
        B.append([-r if k == 0 else Fraction(0), Fraction(0) if k == 0 else -r])
        B.append([Fraction(0), Fraction(0)])
    # G [vx vy wz] = B qdot_w: 4 x 3 with full column rank, consistent for every qdot_w
    return _planar_to_twist(exact.to_floats(exact.least_squares(rows, B)))


def planar_twist_P() -> np.ndarray:
    """A holonomic base commanded by (vx, vy, wz) directly: the first three rates are V_C."""
    return _planar_to_twist(np.eye(3))


def fixed_P() -> np.ndarray:
    """A fixed base: no base rates, V_C = 0."""
    return np.zeros((6, 0))


def shrink_polygon(points, normal, margin: float, file, name: str) -> np.ndarray:
    """Convex hull of points on the support plane, each edge moved inwards by margin (m).

    The vertices come back counter-clockwise about normal (the CSP convention, docs/model.md
    M9), at the intersections of consecutive shifted edge lines. The vertices reach generated
    code (OSQP's nominal data), so the arithmetic is Python floats in a fixed order.
    """
    from ..errors import TipqpError

    pts = [[float(v) for v in p] for p in points]
    nlen = exact.norm3(normal)
    n = [float(c) / nlen for c in normal]
    # In-plane basis (u, w) with u x w = n, so counter-clockwise in 2-D is counter-clockwise about n.
    u = exact.cross3(n, [1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else exact.cross3(n, [0.0, 1.0, 0.0])
    ulen = exact.norm3(u)
    u = [c / ulen for c in u]
    w = exact.cross3(n, u)
    origin = pts[0]
    rel = [[p[k] - origin[k] for k in range(3)] for p in pts]
    xy = [(exact.dot(r, u), exact.dot(r, w)) for r in rel]
    hull = _hull_ccw(xy)
    if len(hull) < 3:
        raise TipqpError(
            file,
            name,
            "contact points spanning an area (add support.extra_contacts, e.g. casters)",
            f"{len(hull)} hull vertices",
        )
    k = len(hull)
    lines = []
    for i in range(k):
        a, b = hull[i], hull[(i + 1) % k]
        ex, ey = b[0] - a[0], b[1] - a[1]
        length = math.sqrt(ex * ex + ey * ey)
        dx, dy = ex / length, ey / length
        # left of a counter-clockwise edge is inwards: (-dy, dx)
        lines.append(((a[0] - margin * dy, a[1] + margin * dx), (dx, dy)))
    out = []
    for i in range(k):
        (p1, d1), (p2, d2) = lines[i - 1], lines[i]
        # p1 + s d1 = p2 + t d2, solved by Cramer's rule for s
        det = d1[0] * (-d2[1]) - (-d2[0]) * d1[1]
        rx, ry = p2[0] - p1[0], p2[1] - p1[1]
        s_ = (rx * (-d2[1]) - (-d2[0]) * ry) / det
        out.append((p1[0] + s_ * d1[0], p1[1] + s_ * d1[1]))
    # A margin too large for the polygon turns edges inside out.
    for i in range(k):
        e_old = (hull[(i + 1) % k][0] - hull[i][0], hull[(i + 1) % k][1] - hull[i][1])
        e_new = (out[(i + 1) % k][0] - out[i][0], out[(i + 1) % k][1] - out[i][1])
        if e_old[0] * e_new[0] + e_old[1] * e_new[1] <= 0:
            raise TipqpError(file, name, "a margin smaller than the support polygon's inradius", margin)
    return np.array([[origin[c] + x * u[c] + y * w[c] for c in range(3)] for x, y in out])


def _hull_ccw(xy) -> list[tuple[float, float]]:
    """Andrew's monotone chain: strictly convex hull, counter-clockwise."""
    pts = sorted((round(x, 15), round(y, 15)) for x, y in xy)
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
    return lower[:-1] + upper[:-1]
