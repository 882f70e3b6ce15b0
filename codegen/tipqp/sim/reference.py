"""Servo references from the planner's rates.

The planner holds qd_k over step k (q_{k+1} = q_k + dt qd_k) and evaluates its ZMP at t_k with
the finite-difference acceleration (qd_k - qd_{k-1}) / dt. Replay: the rate is piecewise linear
through qd_k at the step midpoints, so the acceleration around t_k is exactly that difference.
Closed loop (causal: qd_{k+1} is not known at t_k): the rate ramps from qd_{k-1} at t_k to qd_k
at t_{k+1}, the same acceleration over the step the planner's u_k was computed for.
"""

from __future__ import annotations

import numpy as np


class MidpointRates:
    """x(t), v(t), a(t) for v piecewise linear through rates[k] at (k + 1/2) dt, v = 0 up to
    -dt/2 (at rest before the start: the planner's qd_prev at step 0 is 0), x(0) = x0."""

    def __init__(self, rates: np.ndarray, dt: float, x0: np.ndarray):
        rates = np.atleast_2d(np.asarray(rates, dtype=float))
        n, d = rates.shape
        self.dt, self.n = dt, n
        # nodes -dt/2, dt/2, ..., (n + 1/2) dt: evenly spaced, so the segment is found by division
        self.V = np.vstack([np.zeros((1, d)), rates, rates[-1:]])
        self.A = np.diff(self.V, axis=0) / dt
        X = np.vstack([np.zeros((1, d)), np.cumsum(0.5 * (self.V[1:] + self.V[:-1]) * dt, axis=0)])
        x_at0 = X[0] + self.V[0] * (dt / 2) + 0.5 * self.A[0] * (dt / 2) ** 2
        self.X = X - x_at0 + np.asarray(x0, dtype=float)

    def sample(self, ts: np.ndarray):
        """x, v, a at the times ts: arrays (len(ts), d)."""
        h = np.asarray(ts, dtype=float) + 0.5 * self.dt
        rest = h <= 0.0
        i = np.minimum((np.maximum(h, 0.0) / self.dt).astype(int), self.n)
        h = np.where(rest, 0.0, h - i * self.dt)[:, None]
        a = np.where(rest[:, None], 0.0, self.A[i])
        return self.X[i] + self.V[i] * h + 0.5 * a * h * h, self.V[i] + a * h, a


class RampRates:
    """Closed loop: over [t_k, t_k + dt] the rate goes linearly from the last command to the new
    one; the position is integrated continuously (a servo that follows its commanded path)."""

    def __init__(self, x0: np.ndarray, dt: float):
        self.dt = dt
        self.t0 = 0.0
        self.x0 = np.asarray(x0, dtype=float).copy()
        self.v0 = np.zeros_like(self.x0)
        self.a = np.zeros_like(self.x0)

    def command(self, t_k: float, rate: np.ndarray) -> None:
        """A new command at t_k (the previous segment is advanced to t_k first)."""
        x, v, _ = self.sample([t_k])
        self.t0, self.x0, self.v0 = t_k, x[0], v[0]
        self.a = (np.asarray(rate, dtype=float) - v) / self.dt

    def sample(self, ts: np.ndarray):
        """x, v, a at the times ts (past the segment: the commanded rate held)."""
        tau = np.asarray(ts, dtype=float)[:, None] - self.t0
        h = np.minimum(tau, self.dt)
        extra = np.maximum(tau - self.dt, 0.0)
        v_end = self.v0 + self.a * h
        x = self.x0 + self.v0 * h + 0.5 * self.a * h * h + v_end * extra
        return x, v_end, np.where(tau <= self.dt, self.a, 0.0)


def base_world_rates(base: np.ndarray, V_C: np.ndarray, dt: float) -> np.ndarray:
    """World-frame chord rates (x, y, yaw) of the trunk over each step: the exact SE(2) motion
    under the body twist the planner commanded, divided by dt."""
    from ..scenario.reference_planner import se2_step

    out = np.empty((len(base), 3))
    for k in range(len(base)):
        out[k] = (se2_step(base[k], V_C[k], dt) - base[k]) / dt
    return out
