"""The constant map P from wheel rates to the trunk's body twist, V_C = P qdot_w (paper sec. 2.2)."""

from __future__ import annotations

import numpy as np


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
    P = np.zeros((6, len(angles)))
    P[0], P[1], P[5] = planar[0], planar[1], planar[2]
    return P
