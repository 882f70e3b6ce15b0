"""Summary statistics of a timing sample (microseconds in, microseconds out)."""

from __future__ import annotations

import numpy as np


def summary(us) -> dict:
    a = np.asarray(us, dtype=float).ravel()
    return {
        "n": int(a.size),
        "median_us": float(np.median(a)),
        "p99_us": float(np.percentile(a, 99)),
        "max_us": float(a.max()),
        "mean_us": float(a.mean()),
    }
