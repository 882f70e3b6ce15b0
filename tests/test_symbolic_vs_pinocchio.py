"""The symbolic model (Pinocchio on SX, composed in CasADi) against Pinocchio numeric, the
paper's per-body formulas in numpy, adam-robotics, and the physics invariants."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tipqp.verify import checks
from tipqp.verify.adam_voice import adam_checks
from tipqp.verify.discretisation import convergence_check, finite_difference_check, tipover_twists
from tipqp.verify.numeric_model import NumericModel

N = 120


@pytest.fixture(scope="module")
def all_frames(omms_sym, tmp_path_factory):
    from tipqp.symbolic.exporter import export_rigid_body

    num = NumericModel(omms_sym.cfg, omms_sym.info)
    rb = export_rigid_body(omms_sym.cfg.urdf, checks.all_frame_names(num), tmp_path_factory.mktemp("export_all"))
    return rb, rb.pop("model_info")


def test_kinematics_dynamics_terms_match_pinocchio_on_every_frame(omms_sym, all_frames):
    results = checks.kinematics_checks(omms_sym, N, rb_all=all_frames)
    assert len(results) == 8
    assert "(24 frames)" in results[0].name  # trunk, 3 wheels, 2 arm bases, 14 links, 2 ee, 2 loads
    for r in results:
        assert r.samples == N
        assert r.max_error < 1e-10, r


def test_support_wrench_matches_rnea_paper_body_sum_and_adam(omms_sym):
    for r in checks.support_wrench_checks(omms_sym, N) + adam_checks(omms_sym, N):
        assert r.samples == N, r
        assert r.max_error < 1e-9, r


def test_static_zmp_is_com_projection(omms_sym):
    r = checks.static_zmp_check(omms_sym, N)
    assert r.max_error < 1e-10, r


def test_static_tpc_sign_matches_zmp_inside(omms_sym):
    r = checks.static_tpc_sign_check(omms_sym, N)
    assert r.max_error == 0.0, r
    inside = int(r.detail.split()[0])
    assert 0 < inside < N, r  # both sides of the iff are exercised


def test_tilted_gravity_zmp_on_support_plane(omms_sym):
    r = checks.tilted_zmp_on_plane_check(omms_sym, N)
    assert r.max_error < 1e-10, r


def test_u_is_dt_times_tipover_power(omms_sym):
    """u = A_T qd - B_T equals dt * Xi^T F^S with the finite-difference acceleration (eq. 46)."""
    r = finite_difference_check(omms_sym, N)
    assert r.max_error < 1e-12, r


def test_tipover_twists_by_hand():
    """docs/model.md M9: edge 1 of experiments 1-2's CSP gives xi_1 = [-0.0391, -0.0456, -0.0976; 0.7592, -0.6508, 0]."""
    csp = np.array([[0.15, 0.0, -0.06], [-0.147, 0.2546, -0.06], [-0.147, -0.2546, -0.06]])
    xi1 = tipover_twists(csp)[:, 0]
    assert xi1 == pytest.approx([-0.0391, -0.0456, -0.0976, 0.7592, -0.6508, 0.0], abs=1e-4)


def test_discretisation_converges_at_first_order(omms_sym):
    r = convergence_check(omms_sym, dts=(0.02, 0.01, 0.005), n_traj=3)
    slope = float(r.detail.split()[1].rstrip(";"))
    assert abs(slope - 1.0) < 0.05, r
    errs = [float(x.split(": ")[1]) for x in r.detail.split("; ")[1].removesuffix(" (N m)").split(", ")]
    assert errs[0] > errs[1] > errs[2] > 0, r


@settings(max_examples=40, deadline=None, derandomize=True)
@given(data=st.data())
def test_support_wrench_and_terms_on_drawn_states(omms_sym, data):
    """Hypothesis for check 2: F^S, the mass rows and the bias term vs Pinocchio at drawn states."""
    import casadi as ca
    import pinocchio as pin

    from tipqp.symbolic.quantities import RigidBody

    cfg = omms_sym.cfg
    num = NumericModel(cfg, omms_sym.info)
    unit = lambda n: np.array(data.draw(st.lists(st.floats(0, 1), min_size=n, max_size=n)))  # noqa: E731
    lo = np.where(np.isfinite(cfg.q_lo), cfg.q_lo, -np.pi)
    hi = np.where(np.isfinite(cfg.q_hi), cfg.q_hi, np.pi)
    q = lo + unit(cfg.nq) * (hi - lo)
    qd_prev = (2 * unit(cfg.nq) - 1) * 2 * cfg.qd_max
    qd = qd_prev + (2 * unit(cfg.nq) - 1) * cfg.dt * cfg.qdd_max
    gx, gy = data.draw(st.floats(-0.5, 0.5)), data.draw(st.floats(-0.5, 0.5))
    g = 9.81 * np.array([gx, gy, -1.0]) / np.linalg.norm([gx, gy, -1.0])
    load = 2000 * unit(len(cfg.loads))
    F_sym = np.array(omms_sym.functions["monitor"](q, qd_prev, qd, g, load, cfg.csp.reshape(-1))[1]).ravel()
    assert checks.rel_err(F_sym, num.support_wrench(q, qd_prev, qd, g, load)) < 1e-9
    rb = RigidBody(omms_sym.rigid_body, omms_sym.info, cfg)
    assert checks.rel_err(np.array(ca.evalf(rb.base_rows_M(ca.DM(q)))), num.mass_matrix(q)[:6] @ num.S) < 1e-10
    num.model.gravity.linear = np.zeros(3)
    bias = pin.rnea(num.model, num.data, num.q_pin(q), num.S @ qd_prev, np.zeros(num.model.nv))[:6]
    assert (
        checks.rel_err(np.array(ca.evalf(rb.base_bias(ca.DM(q), ca.DM(qd_prev), ca.DM.zeros(3)))).ravel(), bias) < 1e-10
    )
