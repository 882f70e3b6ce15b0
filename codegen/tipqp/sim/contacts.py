"""The centre of pressure of the contact normal forces and distances to the support polygon's edges."""

from __future__ import annotations

import numpy as np


def centre_of_pressure(forces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """CoP in C (x, y) of per-contact normal forces (n, nc); NaN where no contact carries load.
    The contacts are points fixed on the trunk (1 mm spheres), so their position in C is the
    support point's: a tilt of 1e-5 rad moves them by 1e-8 m."""
    total = forces.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cop = forces @ np.asarray(points, dtype=float)[:, :2] / total[:, None]
    cop[~(total > 0.0)] = np.nan
    return cop


AREA_TOL = 1e-9  # m^2: twice a triangle's area below this is a line (1 um across a 1 m edge)


def spans_area(forces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Per row of forces (n, nc): do the loaded contacts (force > 0) span an area? While they do,
    the robot stands (a fourth or sixth contact may lift as the load moves over a redundant
    support); once they do not, it turns about an edge or a point: it tips."""
    from itertools import combinations

    xy = np.asarray(points, dtype=float)[:, :2]
    loaded = forces > 0.0
    out = np.zeros(len(forces), dtype=bool)
    for a, b, c in combinations(range(len(xy)), 3):
        u, v = xy[b] - xy[a], xy[c] - xy[a]
        if abs(u[0] * v[1] - u[1] * v[0]) > AREA_TOL:
            out |= loaded[:, a] & loaded[:, b] & loaded[:, c]
    return out


def edge_distances(points_xy: np.ndarray, csp: np.ndarray) -> np.ndarray:
    """Signed distance (positive inside) of each point to each edge of the counter-clockwise CSP:
    shape (npoints, ns); edge i joins vertex i and i + 1."""
    v = np.asarray(csp, dtype=float)[:, :2]
    e = np.roll(v, -1, axis=0) - v
    e /= np.linalg.norm(e, axis=1)[:, None]
    n_in = np.stack([-e[:, 1], e[:, 0]], axis=1)
    pts = np.atleast_2d(points_xy)
    return np.stack([(pts - v[i]) @ n_in[i] for i in range(len(v))], axis=1)


# m: a ZMP this little outside is on the edge (a binding TPC holds u_j <= 0 to the solver's
# tolerance, about 1e-8 m here), not across it
OUTSIDE_TOL = 1e-6


def first_crossing(t: np.ndarray, margin: np.ndarray) -> float | None:
    """The time the sampled margin first goes below -OUTSIDE_TOL, linearly interpolated."""
    margin = np.asarray(margin) + OUTSIDE_TOL
    bad = np.flatnonzero(margin < 0.0)
    if bad.size == 0:
        return None
    k = int(bad[0])
    if k == 0:
        return float(t[0])
    m0, m1 = margin[k - 1], margin[k]
    return float(t[k - 1] + (t[k] - t[k - 1]) * m0 / (m0 - m1))
