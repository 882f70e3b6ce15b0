"""Issue 15, item 1's verify row: the standing robot's generated ZMP against its centre of mass
projected onto the wheel-contact plane that Pinocchio measures in the URDF (not the config's)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from support_robots import R_WHEEL, write_differential, write_quadruped

from tipqp.model.planner_config import load_planner_config
from tipqp.symbolic.model import SymbolicModel, load_symbolic_model
from tipqp.verify.skip import SKIPPABLE
from tipqp.verify.support_plane import support_plane_check


@pytest.fixture(scope="module")
def diff_sym(tmp_path_factory):
    d = tmp_path_factory.mktemp("diff")
    cfg = load_planner_config(write_differential(d))
    return load_symbolic_model(cfg, d / "export")


def _with_csp(sym, csp) -> SymbolicModel:
    # the monitor takes the CSP as an input, so the same generated functions serve another config's plane
    return SymbolicModel(dataclasses.replace(sym.cfg, csp=np.asarray(csp)), sym.rigid_body, sym.info, sym.functions)


def test_row_holds_on_the_shipped_robots(omms_sym, mecanum6_sym):
    for sym, z in ((omms_sym, -0.06), (mecanum6_sym, -0.05)):
        r = support_plane_check(sym, 50)
        assert r.holds and not r.skipped and r.samples == 50 and r.max_error < 1e-12, r
        assert f"contact plane z = {z:g} m" in r.detail and "radius typed in the config" in r.detail, r


def test_row_measures_the_radius_in_the_collision_geometry(diff_sym):
    r = support_plane_check(diff_sym, 50)
    assert r.holds and r.max_error < 1e-12, r
    assert "contact plane z = 0 m" in r.detail and "radius typed" not in r.detail, r


def test_row_catches_a_support_plane_at_axle_height_minus_r(diff_sym):
    # issue 15 item 1 as it was: C silently the URDF root (on the ground) while the CSP was
    # computed for C at axle height, r below it: the plane 0.0985 m under the wheels
    csp = diff_sym.cfg.csp.copy()
    csp[:, 2] -= R_WHEEL
    r = support_plane_check(_with_csp(diff_sym, csp), 50)
    assert not r.holds, r
    assert r.max_error == pytest.approx(R_WHEEL, abs=1e-12), r


def test_row_catches_a_wrong_typed_radius(mecanum6_sym):
    # no collision shapes on mecanum6: the typed radius is the row's too, so a CSP off by a
    # millimetre from that plane is a failure of 1 mm
    csp = mecanum6_sym.cfg.csp + np.array([0.0, 0.0, 1e-3])
    r = support_plane_check(_with_csp(mecanum6_sym, csp), 20)
    assert not r.holds and r.max_error == pytest.approx(1e-3, abs=1e-12), r


def test_row_is_skipped_without_wheels(tmp_path):
    cfg = load_planner_config(write_quadruped(tmp_path, legs_locked=True))
    sym = SymbolicModel(cfg, {}, {}, {})
    r = support_plane_check(sym, 10)
    assert r.skipped and r.holds and "planar base has no wheels" in r.detail, r


def test_row_can_be_skipped():
    assert "support-plane" in SKIPPABLE
