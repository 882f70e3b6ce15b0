"""The symbolic model (Pinocchio on SX, composed in CasADi) against Pinocchio numeric and the paper."""

import numpy as np
import pytest

from tipqp.verify import checks

N = 120


@pytest.mark.parametrize("which", ["frame placements", "frame Jacobians", "mass-matrix", "centre of mass"])
def test_kinematics_and_mass_rows_match_pinocchio(omms_sym, which):
    res = {r.name.split(":")[0].split(" (")[0]: r for r in checks.kinematics_checks(omms_sym, N)}
    r = next(v for k, v in res.items() if k.startswith(which))
    assert r.samples == N
    assert r.max_error < 1e-10, r


def test_support_wrench_matches_rnea_and_paper_body_sum(omms_sym):
    rnea, body_sum = checks.support_wrench_checks(omms_sym, N)
    assert rnea.max_error < 1e-9, rnea
    assert body_sum.max_error < 1e-9, body_sum


def test_static_zmp_is_com_projection(omms_sym):
    r = checks.static_zmp_check(omms_sym, N)
    assert r.max_error < 1e-10, r


def test_static_tpc_sign_matches_zmp_inside(omms_sym):
    r = checks.static_tpc_sign_check(omms_sym, N)
    assert r.max_error == 0.0, r


def test_u_is_dt_times_tipover_power(omms_sym):
    """u = A_T qd - B_T equals dt * Xi^T F^S with the finite-difference acceleration (eq. 46)."""
    from tipqp.verify.numeric_model import NumericModel
    from tipqp.verify.samples import random_states

    cfg = omms_sym.cfg
    num = NumericModel(cfg, omms_sym.info)
    mon = omms_sym.functions["monitor"]
    csp = cfg.csp
    for q, qd_prev, qd, g, load, _, _, flat in random_states(cfg, N, seed=11):
        u = np.array(mon(q, qd_prev, qd, g, load, flat)[0]).ravel()
        F = num.support_wrench(q, qd_prev, qd, g, load)
        for i in range(cfg.ns):
            p, pn = csp[i], csp[(i + 1) % cfg.ns]
            e = (p - pn) / np.linalg.norm(p - pn)
            xi = np.concatenate([-np.cross(e, p), e])
            assert u[i] == pytest.approx(cfg.dt * xi @ F, rel=1e-9, abs=1e-9)
