"""The paper's support wrench written out body by body (eqs. 7, 17-19) with numpy.

Only Pinocchio's per-body kinematics (placements, body twists and accelerations) and the
inertias are taken from it; the Newton-Euler wrenches, the moves to frame C and the sums are
the paper's formulas, so this is an independent voice against Pinocchio's RNEA.
"""

from __future__ import annotations

import numpy as np


def hat(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def ad(V):
    """ad_V for a linear-first twist V = [v; w]."""
    v, w = V[:3], V[3:]
    out = np.zeros((6, 6))
    out[:3, :3], out[:3, 3:], out[3:, 3:] = hat(w), hat(v), hat(w)
    return out


def spatial_inertia(m, c, I_c):
    """Generalised inertia (6x6, linear first) of a body about its frame origin."""
    C = hat(c)
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * C
    M[3:, :3] = m * C
    M[3:, 3:] = I_c - m * C @ C
    return M


def wrench_to_C(R, p, F):
    """A wrench given in a body frame placed at (R, p) in C, expressed in C (Ad^T of the inverse)."""
    f, tau = R @ F[:3], R @ F[3:]
    return np.concatenate([f, np.cross(p, f) + tau])


def support_wrench_body_sum(model, data, g_C, loads=()):
    """F^S = sum_i Ad^T (M_i dV_i - ad_{V_i}^T M_i V_i - F^G_i) - F^M, after pin.forwardKinematics(q, v, a).

    loads: (p_C, f_C) pairs of point forces in C (the reaction manipulation wrench F^M).
    """
    F = np.zeros(6)
    for i in range(1, model.njoints):
        Y = model.inertias[i]
        M = spatial_inertia(Y.mass, np.array(Y.lever), np.array(Y.inertia))
        V, A = data.v[i].vector, data.a[i].vector
        oMi = data.oMi[i]
        R, p = np.array(oMi.rotation), np.array(oMi.translation)
        F_inertial = M @ A - ad(V).T @ M @ V
        F_gravity = M @ np.concatenate([R.T @ g_C, np.zeros(3)])
        F += wrench_to_C(R, p, F_inertial - F_gravity)
    for p_C, f_C in loads:
        F -= np.concatenate([f_C, np.cross(p_C, f_C)])
    return F
