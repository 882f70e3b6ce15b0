"""Random states spread over the joint ranges, for the cross-checks."""

from __future__ import annotations

import numpy as np


def random_states(cfg, n: int, seed: int = 0):
    """Yield (q, qd_prev, qd, g_C, load, task_vel, lambda, csp) within limits (wheels: any angle)."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(cfg.q_lo), cfg.q_lo, -np.pi)
    hi = np.where(np.isfinite(cfg.q_hi), cfg.q_hi, np.pi)
    for _ in range(n):
        q = rng.uniform(lo, hi)
        qd_prev = rng.uniform(-cfg.qd_max, cfg.qd_max)
        qd = qd_prev + cfg.dt * rng.uniform(-cfg.qdd_max, cfg.qdd_max)
        tilt = rng.normal(size=3) * 0.1
        g = 9.81 * np.array([tilt[0], tilt[1], -1.0]) / np.linalg.norm([tilt[0], tilt[1], -1.0])
        load = rng.uniform(0.0, 2000.0, size=len(cfg.loads))
        task = rng.uniform(-0.5, 0.5, size=cfg.ntask)
        lam = rng.uniform(0.0, 1.0)
        yield q, qd_prev, qd, g, load, task, lam, cfg.csp.reshape(-1)
