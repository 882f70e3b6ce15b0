"""A run's log read by column name: the view the claims, the sweep and the report share.

Kept apart from claims.py (the paper's section 5 conclusions), which is one user of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..interface import is_solved
from .scenario import Scenario


@dataclass
class Run:
    """One scenario's result: the scenario, the C status and the log with its column names."""

    name: str
    sc: Scenario
    status: int
    log: np.ndarray
    cols: list
    failure_reason: str = ""  # diagnose.infeasibility_reason of the failing step, if any
    no_path_motion: bool = False  # diagnose.path_motion_exists found no rate along the path at the failing step

    def __post_init__(self):
        self.c = {n: i for i, n in enumerate(self.cols)}

    def col(self, name):
        return self.log[:, self.c[name]]

    def cols_of(self, names):
        return self.log[:, [self.c[n] for n in names]]

    @property
    def t(self):
        return self.col("t")

    @property
    def u(self):
        return self.cols_of([f"u_{j + 1}" for j in range(self.sc.cfg.ns)])

    def qd(self, group: str):
        """Rates of a joint group: 'wheel' (the wheel joints) or 'arm' (all others)."""
        cfg = self.sc.cfg
        wheels = set(cfg.wheel_joints)
        pick = [s for j, s in zip(cfg.joints, cfg.suffixes) if (j in wheels) == (group == "wheel")]
        return self.cols_of([f"qd_{s}" for s in pick])

    @property
    def zmp_xy(self):
        return self.cols_of(["zmp_x", "zmp_y"])

    @property
    def completed(self) -> bool:
        return is_solved(self.status) and len(self.log) == self.sc.n_steps

    @property
    def ok_rows(self) -> int:
        """Rows whose QP was solved (a failing step's row holds the fallback command)."""
        st = self.col("qp_status")
        bad = np.flatnonzero(~is_solved(st))
        return int(bad[0]) if bad.size else len(self.log)


def margin(xy: np.ndarray, csp: np.ndarray) -> np.ndarray:
    """Signed distance (m) of each point to the CSP boundary, > 0 inside (CSP counter-clockwise)."""
    v = np.asarray(csp)[:, :2]
    e = np.roll(v, -1, axis=0) - v
    n_in = np.stack([-e[:, 1], e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]
    dist = np.einsum("kij,ij->ki", np.asarray(xy)[:, None, :] - v[None], n_in)
    return dist.min(axis=1)


def centre(csp: np.ndarray) -> np.ndarray:
    """The CSP's centre: the centroid of its vertices (for a triangle, the centroid of its area)."""
    return np.asarray(csp)[:, :2].mean(axis=0)
