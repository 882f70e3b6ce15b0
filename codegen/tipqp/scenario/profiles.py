"""Time laws of the paper's experiments: the quintic path, the lambda profiles, the load ramp."""

from __future__ import annotations

import numpy as np


def quintic(s):
    """10 s^3 - 15 s^4 + 6 s^5 on [0, 1] (sec. 5's path law, its typo corrected), clamped outside."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def lambda_profile(kind: str, t, *, lambda_m: float = 0.0, period: float = 1.0, value: float = 0.0, rate: float = 0.0):
    t = np.asarray(t, dtype=float)
    if kind == "none":
        return np.zeros_like(t)
    if kind == "constant":
        return np.full_like(t, value)
    if kind == "bell":
        # Zero at rest, lambda_m at mid-motion (docs/model.md: the printed law is the reverse).
        half = period / 2.0
        return lambda_m * quintic(1.0 - np.abs(half - t) / half)
    if kind == "ramp":
        return rate * t / period
    raise ValueError(kind)
