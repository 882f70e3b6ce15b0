"""Checks on the conservative support polygon (CSP): planar, convex, counter-clockwise."""

from __future__ import annotations

import numpy as np

from ..errors import TipqpError
from .fields import check_number


def check_csp(value, normal: np.ndarray, file, name: str, tol: float = 1e-9) -> np.ndarray:
    """Return the vertices as an (ns, 3) array or raise naming what is wrong with them."""
    if not isinstance(value, list) or len(value) < 3:
        raise TipqpError(file, name, "at least 3 vertices [x, y, z]", value)
    pts = []
    for i, v in enumerate(value):
        if not isinstance(v, list) or len(v) != 3:
            raise TipqpError(file, f"{name}[{i}]", "a vertex [x, y, z]", v)
        pts.append([check_number(c, file, f"{name}[{i}][{k}]") for k, c in enumerate(v)])
    pts = np.array(pts)
    heights = (pts - pts[0]) @ normal
    if np.max(np.abs(heights)) > 1e-6:
        i = int(np.argmax(np.abs(heights)))
        raise TipqpError(file, f"{name}[{i}]", "all vertices on one plane normal to support.normal", f"{heights[i]:.3g} m off the plane")
    n = len(pts)
    for i in range(n):
        a, b, c = pts[i], pts[(i + 1) % n], pts[(i + 2) % n]
        turn = float(np.cross(b - a, c - b) @ normal)
        if np.linalg.norm(b - a) < 1e-9:
            raise TipqpError(file, f"{name}[{(i + 1) % n}]", "distinct consecutive vertices", pts[(i + 1) % n].tolist())
        if abs(turn) < tol:
            raise TipqpError(file, f"{name}[{(i + 1) % n}]", "a strictly convex polygon (no collinear vertices)", "a degenerate corner")
        if turn < 0:
            area = sum(float(np.cross(pts[k], pts[(k + 1) % n]) @ normal) for k in range(n))
            what = "clockwise order" if area < 0 and all(
                float(np.cross(pts[(k + 1) % n] - pts[k], pts[(k + 2) % n] - pts[(k + 1) % n]) @ normal) < 0 for k in range(n)
            ) else "a non-convex corner"
            raise TipqpError(file, name, "vertices counter-clockwise about support.normal (convex)", what)
    return pts
