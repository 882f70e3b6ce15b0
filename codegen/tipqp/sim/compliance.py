"""How much of a sudden change of the forces on the robot the soft contacts take up at once.

MuJoCo's soft constraint (impedance d, regulariser R = (1 - d) / d * diagApprox(A)) gives the
contact forces f = -(A + R)^-1 (a0 - a_ref), with A = J M^-1 J' the contacts' inverse inertia
and a0 their acceleration without contact forces. A jump of a0 (a commanded acceleration or a
load that jumps) therefore changes the contacts' acceleration by R (A + R)^-1 of it at once: the
support sinks in by that share, and the reference dynamics (the time constant) take it back. Per
mode of A the share taken up at once is the eigenvalue of A (A + R)^-1: d for a single contact,
less for a mode whose eigenvalue of A is small next to the diagonal (contacts close together, or
more contacts than the trunk has vertical degrees of freedom).
"""

from __future__ import annotations

import numpy as np

# an eigenvalue of A (A + R)^-1 below this is a direction no trunk motion moves (redundant contacts)
NULL_MODE = 1e-9


def immediate_shares(sim) -> np.ndarray:
    """The share of a jump of a0 the active contacts take up at once, per mode, largest first (the
    current state of sim, a tipqp.sim.engine.Simulation; modes no motion excites left out)."""
    mj, m, d = sim.mj, sim.m, sim.d
    mj.mj_forward(m, d)
    if mj.mj_isSparse(m):
        raise RuntimeError("immediate_shares reads the dense constraint Jacobian; this model's is sparse")
    n = int(d.nefc)
    T = mj.mjtConstraint
    rows = np.flatnonzero(np.isin(d.efc_type[:n], [T.mjCNSTR_CONTACT_FRICTIONLESS, T.mjCNSTR_CONTACT_PYRAMIDAL]))
    if rows.size == 0:
        return np.zeros(0)
    J = np.array(d.efc_J[: n * m.nv]).reshape(n, m.nv)[rows]
    MinvJt = np.zeros_like(J)
    mj.mj_solveM(m, d, MinvJt, J)  # row i: M^-1 J_i'
    A = J @ MinvJt.T
    R = np.diag(np.array(d.efc_R[:n])[rows])
    share = np.sort(np.linalg.eigvals(A @ np.linalg.inv(A + R)).real)[::-1]
    return share[share > NULL_MODE]
