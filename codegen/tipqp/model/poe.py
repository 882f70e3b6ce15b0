"""Small numpy library for the product-of-exponentials (POE) formula.

Conventions (docs/model.md, decision M1): a twist is ``xi = [v; w]`` with the linear part
first, and for a revolute joint with unit axis ``w`` through a point ``p``,
``v = -w x p``. Homogeneous transforms are 4x4 numpy arrays ``g = [[R, p], [0, 1]]``.

``Ad(g)`` maps twists expressed in the moving frame to the fixed frame
(``Ad(g) = [[R, hat(p) R], [0, R]]``); ``ad(xi)`` is the matrix of the Lie bracket,
``ad(xi1) @ xi2 = [xi1, xi2]``. Both are linear-first, like Pinocchio's ``SE3.action``
and ``Motion.action``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from . import exact

# Results feed the committed OMMS URDF (scenarios/omms/make_urdf.py), so products, norms and
# sines use model/exact.py's fixed-order arithmetic, never a CPU-chosen BLAS or SIMD kernel.
_mm = exact.matmul_float

__all__ = [
    "hat",
    "vee",
    "twist_hat",
    "twist_vee",
    "transform",
    "inverse",
    "exp_twist",
    "Ad",
    "ad",
    "revolute_twist",
    "axis_point",
    "closest_point_on_axis",
    "axes_closest_points",
    "rot_x",
    "rot_y",
    "rot_z",
    "rpy_to_matrix",
    "fk_poe",
    "fk_poe_chain",
]


def hat(w: Sequence[float]) -> np.ndarray:
    """Skew-symmetric 3x3 matrix with ``hat(w) @ x == cross(w, x)``."""
    w = np.asarray(w, dtype=float).reshape(3)
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def vee(W: np.ndarray) -> np.ndarray:
    """Inverse of :func:`hat` (reads the three independent entries)."""
    W = np.asarray(W, dtype=float)
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def twist_hat(xi: Sequence[float]) -> np.ndarray:
    """4x4 matrix of the twist ``xi = [v; w]``: ``[[hat(w), v], [0, 0]]``."""
    xi = np.asarray(xi, dtype=float).reshape(6)
    M = np.zeros((4, 4))
    M[:3, :3] = hat(xi[3:])
    M[:3, 3] = xi[:3]
    return M


def twist_vee(M: np.ndarray) -> np.ndarray:
    """Inverse of :func:`twist_hat`: ``[v; w]``."""
    M = np.asarray(M, dtype=float)
    return np.concatenate([M[:3, 3], vee(M[:3, :3])])


def transform(R: np.ndarray | None = None, p: Sequence[float] | None = None) -> np.ndarray:
    """Homogeneous transform from a rotation (default identity) and a translation (default 0)."""
    g = np.eye(4)
    if R is not None:
        g[:3, :3] = np.asarray(R, dtype=float)
    if p is not None:
        g[:3, 3] = np.asarray(p, dtype=float).reshape(3)
    return g


def inverse(g: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform, ``[[R^T, -R^T p], [0, 1]]``."""
    g = np.asarray(g, dtype=float)
    R = g[:3, :3]
    p = g[:3, 3]
    return transform(R.T, -_mm(R.T, p))


def exp_twist(xi: Sequence[float], theta: float) -> np.ndarray:
    """``exp(twist_hat(xi) * theta)`` in closed form (Murray, Li & Sastry, Prop. 2.8).

    ``w`` need not be unit: the twist is rescaled to a unit rotation axis and ``theta``
    to match. ``w == 0`` gives a pure translation ``v * theta``.
    """
    xi = np.asarray(xi, dtype=float).reshape(6)
    v = xi[:3]
    w = xi[3:]
    nw = exact.norm3(w)
    if nw == 0.0:
        return transform(None, v * theta)
    w = w / nw
    v = v / nw
    th = theta * nw
    W = hat(w)
    s_th, c_th = exact.sin_cos(th)
    R = np.eye(3) + s_th * W + (1.0 - c_th) * _mm(W, W)
    p = _mm(np.eye(3) - R, np.cross(w, v)) + w * exact.dot(w, v) * th
    return transform(R, p)


def Ad(g: np.ndarray) -> np.ndarray:
    """6x6 adjoint of ``g`` acting on linear-first twists: ``[[R, hat(p) R], [0, R]]``."""
    g = np.asarray(g, dtype=float)
    R = g[:3, :3]
    p = g[:3, 3]
    A = np.zeros((6, 6))
    A[:3, :3] = R
    A[:3, 3:] = _mm(hat(p), R)
    A[3:, 3:] = R
    return A


def ad(xi: Sequence[float]) -> np.ndarray:
    """6x6 matrix of ``ad_xi`` (Lie bracket) for a linear-first twist: ``[[hat(w), hat(v)], [0, hat(w)]]``."""
    xi = np.asarray(xi, dtype=float).reshape(6)
    A = np.zeros((6, 6))
    A[:3, :3] = hat(xi[3:])
    A[:3, 3:] = hat(xi[:3])
    A[3:, 3:] = hat(xi[3:])
    return A


def revolute_twist(w: Sequence[float], p: Sequence[float]) -> np.ndarray:
    """Twist of a revolute joint with axis ``w`` through ``p``: ``[-w x p; w]``."""
    w = np.asarray(w, dtype=float).reshape(3)
    p = np.asarray(p, dtype=float).reshape(3)
    return np.concatenate([-np.cross(w, p), w])


def axis_point(xi: Sequence[float]) -> np.ndarray:
    """Point of a revolute twist's axis closest to the origin: ``w x v / |w|^2``."""
    xi = np.asarray(xi, dtype=float).reshape(6)
    v = xi[:3]
    w = xi[3:]
    return np.cross(w, v) / exact.dot(w, w)


def closest_point_on_axis(xi: Sequence[float], x: Sequence[float]) -> np.ndarray:
    """Point of the axis of the revolute twist ``xi`` that is closest to the point ``x``."""
    xi = np.asarray(xi, dtype=float).reshape(6)
    w = xi[3:] / exact.norm3(xi[3:])
    p0 = axis_point(xi)
    x = np.asarray(x, dtype=float).reshape(3)
    return p0 + w * exact.dot(w, x - p0)


def axes_closest_points(xi1: Sequence[float], xi2: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Mutually closest points of two revolute axes (raises ValueError if they are parallel)."""
    xi1 = np.asarray(xi1, dtype=float).reshape(6)
    xi2 = np.asarray(xi2, dtype=float).reshape(6)
    w1 = xi1[3:] / exact.norm3(xi1[3:])
    w2 = xi2[3:] / exact.norm3(xi2[3:])
    p1 = axis_point(xi1)
    p2 = axis_point(xi2)
    b = exact.dot(w1, w2)
    den = 1.0 - b * b
    if den < 1e-12:
        raise ValueError("axes are parallel: no unique pair of closest points")
    d = p2 - p1
    s = (exact.dot(w1, d) - b * exact.dot(w2, d)) / den
    t = (b * exact.dot(w1, d) - exact.dot(w2, d)) / den
    return p1 + s * w1, p2 + t * w2


def rot_x(a: float) -> np.ndarray:
    s, c = exact.sin_cos(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    s, c = exact.sin_cos(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    s, c = exact.sin_cos(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF convention: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
    return _mm(_mm(rot_z(yaw), rot_y(pitch)), rot_x(roll))


def fk_poe(
    g_base: np.ndarray, twists: Sequence[Sequence[float]], q: Sequence[float], g0: np.ndarray | None = None
) -> np.ndarray:
    """``g_base @ exp(xi_1 q_1) @ ... @ exp(xi_n q_n) @ g0`` (``g0`` defaults to identity).

    ``twists`` are expressed in the frame of ``g_base``; ``len(q)`` may be smaller than
    ``len(twists)`` (the first ``len(q)`` joints are used), which gives the pose of a body
    part-way along the chain.
    """
    g = np.array(g_base, dtype=float)
    for xi, qi in zip(twists, q):
        g = _mm(g, exp_twist(xi, float(qi)))
    if g0 is not None:
        g = _mm(g, g0)
    return g


def fk_poe_chain(
    g_base: np.ndarray, twists: Sequence[Sequence[float]], q: Sequence[float], g0s: Sequence[np.ndarray]
) -> list[np.ndarray]:
    """Poses of all bodies of a serial chain: item ``i`` is
    ``g_base exp(xi_1 q_1) ... exp(xi_{i+1} q_{i+1}) g0s[i]``."""
    if len(g0s) != len(twists) or len(q) != len(twists):
        raise ValueError("twists, q and g0s must have the same length")
    out = []
    g = np.array(g_base, dtype=float)
    for xi, qi, g0 in zip(twists, q, g0s):
        g = _mm(g, exp_twist(xi, float(qi)))
        out.append(_mm(g, g0))
    return out
