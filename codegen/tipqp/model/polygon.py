"""Checks on the conservative support polygon (CSP): planar, convex, counter-clockwise."""

from __future__ import annotations

import numpy as np

from ..errors import TipqpError
from .fields import check_number

CSP_MAX_M = 1000.0  # largest |coordinate| of a CSP vertex accepted (m)


def check_csp(value, normal: np.ndarray, file, name: str, tol: float = 1e-9) -> np.ndarray:
    """Return the vertices as an (ns, 3) array or raise naming what is wrong with them."""
    if not isinstance(value, list) or len(value) < 3:
        raise TipqpError(file, name, "at least 3 vertices [x, y, z]", value)
    pts = []
    for i, v in enumerate(value):
        if not isinstance(v, list) or len(v) != 3:
            raise TipqpError(file, f"{name}[{i}]", "a vertex [x, y, z]", v)
        # within 1 km of frame C: a support polygon is the size of the robot, and the convexity
        # tests below square the coordinates (1e200 would overflow them to inf)
        pts.append([check_number(c, file, f"{name}[{i}][{k}]", lo=-CSP_MAX_M, hi=CSP_MAX_M) for k, c in enumerate(v)])
    pts = np.array(pts)
    heights = (pts - pts[0]) @ normal
    if np.max(np.abs(heights)) > 1e-6:
        i = int(np.argmax(np.abs(heights)))
        raise TipqpError(
            file,
            f"{name}[{i}]",
            "all vertices on one plane normal to support.normal",
            f"{heights[i]:.3g} m off the plane",
        )
    n = len(pts)
    edges = np.roll(pts, -1, axis=0) - pts  # edge i: vertex i -> i + 1
    for i in range(n):
        if np.linalg.norm(edges[i]) < 1e-9:
            raise TipqpError(file, f"{name}[{(i + 1) % n}]", "distinct consecutive vertices", pts[(i + 1) % n].tolist())
    # turn[i] > 0: a left turn at vertex i + 1; all left turns = convex and counter-clockwise.
    turns = np.cross(edges, np.roll(edges, -1, axis=0)) @ normal
    for i in range(n):
        if abs(turns[i]) < tol:
            raise TipqpError(
                file,
                f"{name}[{(i + 1) % n}]",
                "a strictly convex polygon (no collinear vertices)",
                "a degenerate corner",
            )
    if np.any(turns < 0):
        what = "clockwise order" if np.all(turns < 0) else "a non-convex corner"
        raise TipqpError(file, name, "vertices counter-clockwise about support.normal (convex)", what)
    # Left turns everywhere also fit a star that winds twice; a convex polygon turns once.
    dots = np.einsum("ij,ij->i", edges, np.roll(edges, -1, axis=0))
    if abs(np.sum(np.arctan2(turns, dots)) - 2.0 * np.pi) > 1e-6:
        raise TipqpError(file, name, "a simple convex polygon (turning once around)", "a self-intersecting polygon")
    return pts
