"""The scenario's reference time when a scaled task leaves it late or early (runtime/src/run.c).

tau (in steps) is the time of the reference the end-effectors are on. Step k asks for the
reference at T = tau + clamp(k + 1 - tau, WAIT, CATCH_UP) (k + 1 when on time), capped at the
table's end, and moves tau by the part of that stretch its command covers (task scale s). The
tables (one row per step time) are interpolated at a fractional T: linearly in position and
along the geodesic exp(f log(R_1 R_0')) R_0 in rotation, row T itself when T is whole.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

CATCH_UP = 2.0  # steps of reference one step may ask for while late (twice the speed)
WAIT = 0.5  # and at least this many while ahead (a task scaled above 1 where braking would tip)


def target(tau: float, k: int, n: int) -> float:
    return min(tau + max(min(float(k + 1) - tau, CATCH_UP), WAIT), float(n))


def advance(tau: float, T: float, s: float) -> float:
    return T if s == 1.0 else tau + s * (T - tau)


def ref_at(ref_p: np.ndarray, ref_R: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """ref_p (n+1, nee, 3), ref_R (n+1, nee, 3, 3) at step time T in [0, n]."""
    i = int(T)
    f = T - i
    if f == 0.0 or i >= len(ref_p) - 1:
        return ref_p[i], ref_R[i]
    p = ref_p[i] + f * (ref_p[i + 1] - ref_p[i])
    R = np.array(
        [
            Rotation.from_rotvec(f * Rotation.from_matrix(R1 @ R0.T).as_rotvec()).as_matrix() @ R0
            for R0, R1 in zip(ref_R[i], ref_R[i + 1])
        ]
    )
    return p, R


def targets_of_log(ref_t: np.ndarray, dt: float, n: int) -> np.ndarray:
    """Per logged step k, the reference time T_k (in steps) it asked for, from its ref_t column."""
    tau = np.asarray(ref_t, dtype=float) / dt
    # ref_t is tau * dt: a whole tau comes back within round-off of an integer
    near = np.abs(tau - np.round(tau)) < 1e-9
    tau = np.where(near, np.round(tau), tau)
    return np.array([target(float(t), k, n) for k, t in enumerate(tau)])
