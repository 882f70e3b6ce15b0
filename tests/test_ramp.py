"""Sloped ground: gravity tilted in C, and a support plane tilted with respect to C.

The ZMP must lie on the support plane, the static ZMP must be where the line through the
centre of mass along gravity meets the plane, and each TPC value must be
u_j = -dt (n . f) dist_j(ZMP) (docs/model.md M9, for a general normal n)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root
from tipqp.symbolic.model import load_symbolic_model
from tipqp.symbolic.quantities import RigidBody


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _signed_dist(z, csp, n):
    """Signed distance of z from each edge line of the CCW polygon (positive inside)."""
    out = []
    for i in range(len(csp)):
        a, b = csp[i], csp[(i + 1) % len(csp)]
        e = (b - a) / np.linalg.norm(b - a)
        inward = np.cross(n, e)
        out.append((z - a) @ inward)
    return np.array(out)


@pytest.fixture(scope="module")
def tilted(tmp_path_factory):
    """The OMMS on a support plane tilted 12 deg about x of C (its config copied, normal and CSP rotated)."""
    d = tmp_path_factory.mktemp("tilted")
    src = repo_root() / "scenarios" / "omms" / "planner.toml"
    Rt = _rx(np.radians(12.0))
    cfg0 = load_planner_config(src)
    csp = (cfg0.csp @ Rt.T).tolist()
    n = (Rt @ [0.0, 0.0, 1.0]).tolist()
    text = src.read_text().replace('urdf = "omms.urdf"', f'urdf = "{(src.parent / "omms.urdf").as_posix()}"')
    text = text.replace("normal = [0.0, 0.0, 1.0]", f"normal = {n!r}")
    start = text.index("csp = [[")
    end = text.index("\n", start)
    text = text[:start] + f"csp = {csp!r}" + text[end:]
    (d / "planner.toml").write_text(text)
    cfg = load_planner_config(d / "planner.toml")
    return cfg, load_symbolic_model(cfg, d / "export")


def _state(rng, cfg, amp):
    q = np.clip(rng.uniform(-1.5, 1.5, cfg.nq), cfg.q_lo, cfg.q_hi)
    qd_prev = amp * rng.uniform(-1, 1, cfg.nq)
    qd = qd_prev + amp * rng.uniform(-0.5, 0.5, cfg.nq)
    return q, qd_prev, qd


@pytest.mark.parametrize("which", ["level_plane_tilted_gravity", "tilted_plane"])
def test_ramp_zmp_and_tpc_sign(which, omms_cfg, omms_sym, tilted):
    cfg, sym = (omms_cfg, omms_sym) if which == "level_plane_tilted_gravity" else tilted
    rng = np.random.default_rng(12)
    mon = sym.functions["monitor"]
    rb = RigidBody(sym.rigid_body, sym.info, cfg)  # Pinocchio's q order from the planner's
    n = cfg.normal
    csp = cfg.csp
    seen_in = seen_out = 0
    for k in range(60):
        # gravity 0-15 deg off the support normal (a ramp), any azimuth
        tilt, az = np.radians(rng.uniform(0, 15)), rng.uniform(0, 2 * np.pi)
        g_dir = -(np.cos(tilt) * n + np.sin(tilt) * (np.cos(az) * _perp(n) + np.sin(az) * np.cross(n, _perp(n))))
        g_C = 9.81 * g_dir
        static = k % 2 == 0
        q, qd_prev, qd = _state(rng, cfg, 0.0 if static else 0.5)
        u, F_S, zmp, _ = (np.array(x).ravel() for x in mon(q, qd_prev, qd, g_C, np.zeros(len(cfg.loads)), csp.ravel()))
        assert abs((zmp - csp[0]) @ n) < 1e-12  # on the support plane
        if static:
            c = np.array(ca.evalf(rb.f["com"](rb.q_pin(ca.DM(q))))).ravel()  # static ZMP: COM projected along gravity
            s = ((csp[0] - c) @ n) / (g_C @ n)
            np.testing.assert_allclose(zmp, c + s * g_C, atol=1e-10)
        dist = _signed_dist(zmp, csp, n)
        np.testing.assert_allclose(u, -cfg.dt * (F_S[:3] @ n) * dist, atol=1e-9 * (1 + np.abs(u).max()))
        assert F_S[:3] @ n > 0
        inside = bool(np.all(dist > 0))
        assert inside == bool(np.all(u < 0))
        seen_in += inside
        seen_out += not inside
    assert seen_in > 5 and seen_out > 5  # both cases exercised


def _perp(n):
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    p = a - (a @ n) * n
    return p / np.linalg.norm(p)
