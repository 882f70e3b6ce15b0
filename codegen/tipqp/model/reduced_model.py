"""The robot as Pinocchio builds it from the config, in double precision.

The same model the exporter instantiates on SX: the URDF with a free flyer, reduced by the
config's locked joints (Pinocchio's buildReducedModel, here through its Python binding). Here,
in the lowest layer, because both the figure (scenario/snapshots.py, the body tree) and the
checks (verify/numeric_model.py) rebuild it, and the scenario layer must not import verify.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def build_reduced_model(cfg) -> pin.Model:
    """The URDF on a free flyer with every joint of cfg.locked held at its value."""
    full = pin.buildModelFromUrdf(str(cfg.urdf), pin.JointModelFreeFlyer())
    if not cfg.locked:
        return full
    q_ref = pin.neutral(full)
    ids = []
    for name, value in sorted(cfg.locked.items()):
        j = full.getJointId(name)
        jm = full.joints[j]
        if jm.nq == 2:  # continuous joint: Pinocchio stores (cos, sin)
            q_ref[jm.idx_q : jm.idx_q + 2] = [np.cos(value), np.sin(value)]
        else:
            q_ref[jm.idx_q] = value
        ids.append(j)
    return pin.buildReducedModel(full, ids, q_ref)
