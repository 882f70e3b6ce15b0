"""Where the simulated robot touches the floor.

The planner guards a conservative support polygon (CSP) inside the robot's real support: the
paper draws it inside the wheel contacts, and `support.csp = "wheels"` is their hull moved
inwards by `support.csp_margin`. The simulator stands the robot on the real points, so a TPC that
holds the ZMP on the CSP's edge leaves load on every contact, as it does on the robot:

* "wheels" (the default for a wheeled base): the wheel contact points the config loader measures
  in the URDF (the typed [base] geometry the base kinematics use agrees with them to 1e-6 m) plus
  `support.extra_contacts` (casters);
* "csp": the CSP's vertices, a robot whose real support is the planner's polygon itself. The
  ZMP then predicts when it tips (docs/simulation.md, claim 2) and the margin study
  (robustness.py) measures how far inside it the planner must stay.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass

import numpy as np

from ..errors import TipqpError
from .contacts import edge_distances

SUPPORTS = ("wheels", "csp")
PLANE_TOL = 1e-9  # m: the contacts and the CSP on one floor plane


@dataclass(frozen=True)
class Support:
    kind: str
    points: np.ndarray  # (nc, 3) the contact points in C, on the support plane
    polygon: np.ndarray  # (nv, 3) their convex hull, counter-clockwise seen from +z


def wheel_contacts(base: dict) -> np.ndarray | None:
    """Ground contact points (n x 3, in C) of a wheeled base, None without wheels: the config
    loader measures them in the URDF (model/support_geometry.py: each wheel joint's origin, the
    wheel radius below it)."""
    pts = base.get("wheel_contacts")
    return None if pts is None else np.asarray(pts, dtype=float)


def default_kind(cfg) -> str:
    return "wheels" if wheel_contacts(cfg.base) is not None else "csp"


def _extra_contacts(cfg) -> list:
    # the config loader checked them but keeps only the CSP they make; the sim needs the points
    with open(cfg.file, "rb") as fh:
        raw = tomllib.load(fh)
    return raw.get("support", {}).get("extra_contacts", [])


def _hull_ccw(points: np.ndarray) -> np.ndarray:
    """Convex hull of points on one horizontal plane, counter-clockwise (monotone chain)."""
    xy = sorted({(float(p[0]), float(p[1])) for p in points})

    def turn(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(seq):
        out: list = []
        for p in seq:
            # a point on the line through the last two is not a vertex: no zero-area corners
            while len(out) >= 2 and turn(out[-2], out[-1], p) <= 0.0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(xy), half(reversed(xy))
    hull = lower[:-1] + upper[:-1]
    z = float(points[0][2])
    return np.array([[x, y, z] for x, y in hull])


def support_for(cfg, csp, kind: str | None = None) -> Support:
    """The contact points of the simulated robot (kind None: default_kind)."""
    csp = np.asarray(csp, dtype=float)
    kind = kind or default_kind(cfg)
    if kind not in SUPPORTS:
        raise TipqpError(None, "--support", " or ".join(SUPPORTS), kind)
    if kind == "csp":
        return Support(kind, csp.copy(), csp.copy())
    wheels = wheel_contacts(cfg.base)
    if wheels is None:
        raise TipqpError(
            cfg.file, "base.type", "a wheeled base for `--support wheels` (or `--support csp`)", cfg.base["type"]
        )
    pts = np.vstack([wheels, np.asarray(_extra_contacts(cfg), dtype=float).reshape(-1, 3)])
    z = float(csp[0][2])
    if np.max(np.abs(pts[:, 2] - z)) > PLANE_TOL:
        raise TipqpError(
            cfg.file,
            "base.wheel_radius",
            f"wheel contacts on the CSP's plane z = {z!r} in C for `tipqp simulate`",
            pts[:, 2].tolist(),
        )
    hull = _hull_ccw(pts)
    if len(hull) < 3:
        raise TipqpError(
            cfg.file,
            "support.extra_contacts",
            "contact points spanning an area for `--support wheels` (e.g. casters), or `--support csp`",
            pts.tolist(),
        )
    return Support(kind, pts, hull)


def csp_inside(support: Support, csp) -> float:
    """The smallest distance (m) of a CSP vertex inside the support's polygon (negative: the
    planner's polygon reaches outside what the robot stands on)."""
    return float(edge_distances(np.asarray(csp, dtype=float)[:, :2], support.polygon).min())
