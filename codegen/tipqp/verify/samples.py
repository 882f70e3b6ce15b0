"""Random states spread over the joint ranges, plus the corners, for the cross-checks."""

from __future__ import annotations

import numpy as np


def _ranges(cfg):
    # Continuous joints (wheels) have no range: any angle is a valid state.
    lo = np.where(np.isfinite(cfg.q_lo), cfg.q_lo, -np.pi)
    hi = np.where(np.isfinite(cfg.q_hi), cfg.q_hi, np.pi)
    return lo, hi


def _gravity(rng, tilt_sigma=0.1):
    tilt = rng.normal(size=2) * tilt_sigma
    g = np.array([tilt[0], tilt[1], -1.0])
    return 9.81 * g / np.linalg.norm(g)


def random_states(cfg, n: int, seed: int = 0):
    """Yield (q, qd_prev, qd, g_C, load, task_vel, lambda, csp) within limits (wheels: any angle)."""
    rng = np.random.default_rng(seed)
    lo, hi = _ranges(cfg)
    for _ in range(n):
        q = rng.uniform(lo, hi)
        qd_prev = rng.uniform(-cfg.qd_max, cfg.qd_max)
        qd = qd_prev + cfg.dt * rng.uniform(-cfg.qdd_max, cfg.qdd_max)
        g = _gravity(rng)
        load = rng.uniform(0.0, 2000.0, size=len(cfg.loads))
        task = rng.uniform(-0.5, 0.5, size=cfg.ntask)
        lam = rng.uniform(0.0, 1.0)
        yield q, qd_prev, qd, g, load, task, lam, cfg.csp.reshape(-1)


def corner_states(cfg, seed: int = 0):
    """The edges of the input space: every joint at a range limit (each pattern below), zero
    velocity, the velocity limit, ten times the velocity limit (large velocity), no load and
    2 kN loads, lambda 0 and 1, level and strongly tilted gravity."""
    rng = np.random.default_rng(seed)
    lo, hi = _ranges(cfg)
    nq = cfg.nq
    q_patterns = [
        lo,
        hi,
        np.where(np.arange(nq) % 2 == 0, lo, hi),
        np.where(np.arange(nq) % 2 == 0, hi, lo),
        np.clip(np.zeros(nq), lo, hi),
    ]
    qd_patterns = [np.zeros(nq), cfg.qd_max, -cfg.qd_max, 10.0 * cfg.qd_max * np.where(np.arange(nq) % 2 == 0, 1, -1)]
    gravities = [np.array([0.0, 0.0, -9.81]), 9.81 * np.array([0.5, -0.3, -0.81]) / np.linalg.norm([0.5, -0.3, -0.81])]
    nload = len(cfg.loads)
    for q in q_patterns:
        for qd_prev in qd_patterns:
            for k, g in enumerate(gravities):
                # Same velocity (zero acceleration) or the acceleration limit, alternately.
                qd = qd_prev if k == 0 else qd_prev + cfg.dt * cfg.qdd_max
                load = np.zeros(nload) if k == 0 else np.full(nload, 2000.0)
                task = rng.uniform(-0.5, 0.5, size=cfg.ntask) * k
                yield q.copy(), qd_prev.copy(), qd, g, load, task, float(k), cfg.csp.reshape(-1)


def states_with_corners(cfg, n_random: int, seed: int = 0):
    """The corners, then n_random random states."""
    yield from corner_states(cfg, seed)
    yield from random_states(cfg, n_random, seed)


def n_corners(cfg) -> int:
    return sum(1 for _ in corner_states(cfg))
