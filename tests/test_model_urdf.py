"""The OMMS URDF (scenarios/omms/omms.urdf) against Table I's POE model and section 5.

Pinocchio is the reference for the URDF; the POE formula with Table I's twists
(tipqp.model.poe) is the reference for the paper's kinematics. Decisions: docs/model.md.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from tipqp.errors import TipqpError
from tipqp.model import poe

REPO = Path(__file__).resolve().parents[1]
TABLE1 = REPO / "scenarios" / "omms" / "table1.toml"
URDF = REPO / "scenarios" / "omms" / "omms.urdf"
# the OMMS's URDF writer is a script beside its data, not a module of the package
MAKE_URDF = REPO / "scenarios" / "omms" / "make_urdf.py"
_spec = importlib.util.spec_from_file_location("omms_make_urdf", MAKE_URDF)
make_urdf = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = make_urdf  # its dataclasses look their module up there
_spec.loader.exec_module(make_urdf)
build_urdf, load_table1, main, write_urdf = (
    make_urdf.build_urdf,
    make_urdf.load_table1,
    make_urdf.main,
    make_urdf.write_urdf,
)

Q_L0_DEG = [5.0, 0.0, 0.0, -90.0, 0.0, 0.0, -45.0]
Q_R0_DEG = [-5.0, 0.0, 0.0, 90.0, 0.0, 0.0, 45.0]
# CSP vertices of section 5 as the paper lists them (p1, p2, p3: clockwise seen from +z).
CSP_EXP12 = [(0.15, 0.0, -0.06), (-0.147, -0.2546, -0.06), (-0.147, 0.2546, -0.06)]
CSP_EXP34 = [(0.294, 0.0, -0.06), (-0.147, -0.2546, -0.06), (-0.147, 0.2546, -0.06)]


@pytest.fixture(scope="module")
def table():
    return load_table1(TABLE1)


@pytest.fixture(scope="module")
def model():
    return pin.buildModelFromUrdf(str(URDF), pin.JointModelFreeFlyer())


def full_q(model, q_w, q_l, q_r):
    """Pinocchio configuration: trunk at the identity, wheels as (cos, sin), arm angles."""
    q = pin.neutral(model)
    for i, a in enumerate(q_w):
        j = model.getJointId(f"wheel_{i + 1}_joint")
        q[model.idx_qs[j]] = np.cos(a)
        q[model.idx_qs[j] + 1] = np.sin(a)
    for side, qs in (("left", q_l), ("right", q_r)):
        for i, a in enumerate(qs):
            q[model.idx_qs[model.getJointId(f"{side}_joint_{i + 1}")]] = a
    return q


def frame_pose(model, data, name):
    return data.oMf[model.getFrameId(name)].homogeneous


def test_model_structure(model, table):
    assert model.nq == 7 + 3 * 2 + 14 and model.nv == 6 + 3 + 14
    for i in range(3):
        assert model.joints[model.getJointId(f"wheel_{i + 1}_joint")].shortname() == "JointModelRUBZ"
    for side in ("left", "right"):
        for i in range(7):
            assert model.existJointName(f"{side}_joint_{i + 1}")
        for f in ("base", "ee", "load"):
            assert model.existFrame(f"{side}_{f}")
    # Joint-frame origins (decision M4) in L at zero angles: shoulder x3, elbow, forearm, wrist x2.
    expected = [(0, 0, 0.495)] * 3 + [(0.03, 0, 0.225), (0, 0, 0.225), (0, 0, 0), (0, 0, 0)]
    for arm in table.arms:
        np.testing.assert_allclose(arm.origins, expected, atol=1e-15)
        np.testing.assert_allclose(arm.shoulder, (0, 0, 0.495), atol=1e-15)
        np.testing.assert_allclose(arm.elbow, (0.03, 0, 0.225), atol=1e-15)
        np.testing.assert_allclose(arm.wrist, (0, 0, 0), atol=1e-15)


def test_fk_matches_poe(model, table):
    """(a) Arm joint frames, link frames, EE and load frames, wheel frames vs POE, 200 samples."""
    data = model.createData()
    rng = np.random.default_rng(20080709)
    n = 200
    worst = 0.0
    for _ in range(n):
        q_w = rng.uniform(-np.pi, np.pi, 3)
        q_arm = {arm.side: rng.uniform(arm.q_low, arm.q_high) for arm in table.arms}
        q = full_q(model, q_w, q_arm["left"], q_arm["right"])
        pin.framesForwardKinematics(model, data, q)
        for arm in table.arms:
            s = arm.side
            qa = q_arm[s]
            for i in range(7):
                g0 = poe.transform(None, arm.origins[i])  # g_{L,ji}(0): L's orientation, point on axis i
                expected = poe.fk_poe(arm.g_c0, arm.twists[: i + 1], qa[: i + 1], g0)
                for name in (f"{s}_joint_{i + 1}", f"{s}_link_{i + 1}"):
                    err = np.max(np.abs(frame_pose(model, data, name) - expected))
                    worst = max(worst, err)
                    assert err < 1e-12, (name, err)
            for name, point in ((f"{s}_ee", arm.wrist), (f"{s}_load", arm.com[6])):
                expected = poe.fk_poe(arm.g_c0, arm.twists, qa, poe.transform(None, point))
                err = np.max(np.abs(frame_pose(model, data, name) - expected))
                assert err < 1e-12, (name, err)
            # Base frames: g_cl(0), g_cr(0) as used (erratum E9) and close to the print.
            np.testing.assert_allclose(frame_pose(model, data, f"{s}_base"), arm.g_c0, atol=1e-15)
        for i, th in enumerate(table.wheel_angles):
            a = np.array([np.cos(th), np.sin(th), 0.0])
            xi_w = np.concatenate([np.zeros(3), a])  # Table I: axes through the origin of C
            R0 = poe.rot_z(th) @ poe.rot_y(np.pi / 2)
            g0 = poe.transform(R0, table.contact_radius * a)
            np.testing.assert_allclose(R0[:, 2], a, atol=1e-15)  # wheel frame z = wheel axis
            expected = poe.fk_poe(np.eye(4), [xi_w], [q_w[i]], g0)
            err = np.max(np.abs(frame_pose(model, data, f"wheel_{i + 1}") - expected))
            assert err < 1e-12, (f"wheel_{i + 1}", err)
    assert worst < 1e-12


def test_table1_printed_values(table):
    """The values used stay within the rounding of the print (erratum E9) and mirror each other."""
    import tomllib

    raw = tomllib.loads(TABLE1.read_text())
    for arm, key in ((table.left, "g_cl0_printed"), (table.right, "g_cr0_printed")):
        printed = np.array(raw[f"{arm.side}_arm"][key])
        assert np.max(np.abs(arm.g_c0 - printed)) < 5e-5
    for i in range(3):
        printed = np.array(raw["wheels"][f"xi_w{i + 1}"])[3:]
        th = table.wheel_angles[i]
        assert np.max(np.abs(printed - (np.cos(th), np.sin(th), 0.0))) < 5e-4
    # Erratum E1: the corrected xi_l2 mirrors xi_r2; erratum E2: the right limits mirror the left.
    assert raw["left_arm"]["xi_l2_printed"] == [0.0, -0.495, 0.0, 1.0, 0.0, 0.0]
    np.testing.assert_array_equal(table.left.twists[1], table.right.twists[1])
    np.testing.assert_allclose(np.degrees(table.right.q_low), -np.degrees(table.left.q_high), atol=1e-12)
    np.testing.assert_allclose(np.degrees(table.right.q_high), -np.degrees(table.left.q_low), atol=1e-12)


def test_total_mass(model, table):
    """(b) 60 + 3 x 1.6 + 2 x 13.236 kg."""
    assert pin.computeTotalMass(model) == pytest.approx(91.272, abs=1e-12)
    assert table.total_mass() == pytest.approx(91.272, abs=1e-12)


def test_link7_mass_centres_at_initial_configuration(model, table):
    """(c) Section 5: link-7 mass centres at (0.2903, +-0.1276, 0.7039) in C."""
    data = model.createData()
    q = full_q(model, [0, 0, 0], np.radians(Q_L0_DEG), np.radians(Q_R0_DEG))
    pin.framesForwardKinematics(model, data, q)
    for side, y in (("left", 0.1276), ("right", -0.1276)):
        j = model.getJointId(f"{side}_joint_7")
        com = data.oMi[j].act(model.inertias[j].lever)
        np.testing.assert_allclose(com, (0.2903, y, 0.7039), atol=1e-12)
        np.testing.assert_allclose(data.oMf[model.getFrameId(f"{side}_load")].translation, com, atol=1e-12)
    # c7_local: ~0.15 m from the wrist centre (docs/model.md, decision M6).
    for arm in table.arms:
        assert 0.14 < np.linalg.norm(arm.c7_local - (arm.wrist - arm.origins[6])) < 0.16


def test_wrist_centres_at_initial_configuration(model):
    """(d) The reading guide's check: wrist centres at (0.2889, +-0.1276, 0.5534) in C."""
    data = model.createData()
    q = full_q(model, [0, 0, 0], np.radians(Q_L0_DEG), np.radians(Q_R0_DEG))
    pin.framesForwardKinematics(model, data, q)
    for side, y in (("left", 0.1276), ("right", -0.1276)):
        p = data.oMf[model.getFrameId(f"{side}_ee")].translation
        np.testing.assert_allclose(p, (0.2889, y, 0.5534), atol=1e-4)


def test_writer_is_deterministic(tmp_path):
    """(e) Two runs give the same bytes, equal to the committed URDF; the CLI writes the same."""
    a, b, c = tmp_path / "a.urdf", tmp_path / "b.urdf", tmp_path / "c.urdf"
    write_urdf(TABLE1, a)
    write_urdf(TABLE1, b)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() == URDF.read_bytes(), "scenarios/omms/omms.urdf is stale: regenerate it"
    r = subprocess.run(
        [sys.executable, str(MAKE_URDF), str(TABLE1), str(c)], cwd=tmp_path, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert c.read_bytes() == URDF.read_bytes()


def _edit(tmp_path, old, new, count=1):
    text = TABLE1.read_text()
    assert old in text, old
    p = tmp_path / "table1.toml"
    p.write_text(text.replace(old, new, count))
    return p


@pytest.mark.parametrize(
    "old, new, field, words",
    [
        (
            "mass = [2.7, 2.472, 2.376, 2.304, 1.536, 1.08, 0.768]\ninertia_diag = [\n  [0.019",
            "inertia_diag = [\n  [0.019",
            "left_arm.mass",
            "missing",
        ),
        ("wheel_radius = 0.06", "wheel_radius = -0.06", "model_decisions.wheel_radius", "positive"),
        (
            "xi_l3 = [0.0, 0.0, 0.0, 0.0, 0.0, -1.0]",
            "xi_l3 = [0.0, 0.0, 0.0, 0.0, -1.0]",
            "left_arm.xi_l3",
            "6 finite numbers",
        ),
        (
            "xi_l2 = [0.0, 0.495, 0.0, 1.0, 0.0, 0.0]",
            "xi_l2 = [0.0, -0.495, 0.0, 1.0, 0.0, 0.0]",
            "left_arm.xi_l2",
            "spherical shoulder",
        ),
        ("q_low_deg = [-30.0, -120.0", "q_low_deg = [30.0, -120.0", "initial_configuration.q_r_deg[0]", "within"),
        (
            "xi_r5 = [0.0, 0.0, 0.0, 0.0, 0.0, -1.0]",
            "xi_r5 = [0.0, 0.0, 0.0, 0.0, 0.0, -2.0]",
            "right_arm.xi_r5",
            "unit axis",
        ),
        ("g_cl0_yaw_deg = -20.0", "g_cl0_yaw_deg = 20.0", "left_arm.g_cl0_yaw_deg", "E9"),
        (
            "contact_radius = 0.30",
            "contact_radius = 0.30\nwheel_radiu = 0.06",
            "model_decisions.wheel_radiu",
            "unknown",
        ),
        ('format = "tipqp-table1/1"', 'format = "tipqp-table1/2"', "format", "tipqp-table1/1"),
        ('"section5"]', '"wrist"]', "model_decisions.link_com[6]", "section5"),
    ],
)
def test_malformed_table_gives_clear_error(tmp_path, old, new, field, words):
    """(f) A malformed or incomplete table1.toml names the file, the field and what was expected."""
    p = _edit(tmp_path, old, new)
    with pytest.raises(TipqpError) as ei:
        load_table1(p)
    msg = str(ei.value)
    assert str(p) in msg and f"'{field}'" in msg and words in msg, msg
    assert ei.value.field == field


def test_unreadable_inputs(tmp_path, capsys):
    with pytest.raises(TipqpError, match="readable TOML file"):
        load_table1(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("format = \n")
    with pytest.raises(TipqpError, match="valid TOML"):
        load_table1(bad)
    # The CLI prints the message and exits with status 2, without a traceback.
    assert main([str(bad), str(tmp_path / "out.urdf")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and str(bad) in err and "Traceback" not in err
    assert not (tmp_path / "out.urdf").exists()


def _support_wrench_static(model, q):
    """F^S at rest: the first six rows of the free-flyer RNEA (trunk at identity, g = -9.81 z)."""
    data = model.createData()
    z = np.zeros(model.nv)
    return pin.rnea(model, data, q, z, z)[:6].copy()


def _tipover_twists(csp_printed):
    """docs/model.md decision M9: vertices counter-clockwise, e_i from vertex i+1 to vertex i."""
    P = [np.array(p, dtype=float) for p in csp_printed]
    ccw = [P[0], P[2], P[1]]  # the paper's order is clockwise seen from +z
    xis = []
    for i in range(3):
        p, p_next = ccw[i], ccw[(i + 1) % 3]
        e = (p - p_next) / np.linalg.norm(p - p_next)
        xis.append(np.concatenate([-np.cross(e, p), e]))
    return ccw, xis


def test_static_zmp_inside_every_csp(model):
    """Decision M2/M9: at rest in the initial configuration xi_i^T F^S < 0 for every edge of both CSPs."""
    q = full_q(model, [0, 0, 0], np.radians(Q_L0_DEG), np.radians(Q_R0_DEG))
    F = _support_wrench_static(model, q)
    com = pin.centerOfMass(model, model.createData(), q)
    m_g = pin.computeTotalMass(model) * 9.81
    np.testing.assert_allclose(F[:3], (0, 0, m_g), rtol=1e-12, atol=1e-9)
    # ZMP on z = -0.06: the vertical projection of the COM at rest.
    f, tau = F[:3], F[3:]
    zmp_xy = np.array([-tau[1], tau[0]]) / f[2]
    np.testing.assert_allclose(zmp_xy, com[:2], atol=1e-12)
    for csp in (CSP_EXP12, CSP_EXP34):
        ccw, xis = _tipover_twists(csp)
        a = np.array([c[:2] for c in ccw])
        signed_area = 0.5 * sum(a[i, 0] * a[(i + 1) % 3, 1] - a[(i + 1) % 3, 0] * a[i, 1] for i in range(3))
        assert signed_area > 0
        for xi in xis:
            assert xi @ F < 0
    # Outside the polygon the sign flips: put the whole weight at x = 0.2 (beyond p1 = 0.15).
    F_out = np.concatenate([[0, 0, m_g], np.cross([0.2, 0.0, 0.0], [0, 0, m_g])])
    assert max(xi @ F_out for xi in _tipover_twists(CSP_EXP12)[1]) > 0


def test_base_kinematics_rolling(model, table):
    """Decision M10: with V_C = P qdot_w no wheel slips along its rolling direction."""
    r, d = table.wheel_radius, table.contact_radius
    th = table.wheel_angles
    A = np.array([[-np.sin(t), np.cos(t), d] for t in th]) * (-1.0 / r)  # qdot_w = A [vx, vy, wz]
    P3 = np.linalg.pinv(A)
    P = np.zeros((6, 3))
    P[[0, 1, 5], :] = P3
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q_w = rng.uniform(-np.pi, np.pi, 3)
        q = full_q(
            model,
            q_w,
            rng.uniform(table.left.q_low, table.left.q_high),
            rng.uniform(table.right.q_low, table.right.q_high),
        )
        qd_w = rng.normal(size=3)
        v = np.zeros(model.nv)
        v[:6] = P @ qd_w
        for i in range(3):
            v[model.idx_vs[model.getJointId(f"wheel_{i + 1}_joint")]] = qd_w[i]
        pin.forwardKinematics(model, data, q, v)
        for i in range(3):
            j = model.getJointId(f"wheel_{i + 1}_joint")
            vw = pin.getVelocity(model, data, j, pin.ReferenceFrame.WORLD)  # spatial, at the origin of C
            c = np.array([d * np.cos(th[i]), d * np.sin(th[i]), -r])  # contact point
            v_c = vw.linear + np.cross(vw.angular, c)
            t = np.array([-np.sin(th[i]), np.cos(th[i]), 0.0])
            assert abs(t @ v_c) < 1e-12
            assert abs(v_c[2]) < 1e-12  # the wheel axes are horizontal: no vertical motion of the contact


def test_build_urdf_uses_source_name(table):
    text = build_urdf(table, "x.toml")
    assert "from x.toml." in text and text.endswith("</robot>\n")


def test_poe_library_against_pinocchio():
    """poe.py's exp, Ad, ad, hat/vee and axis helpers agree with Pinocchio (linear-first)."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        xi = rng.normal(size=6)
        th = rng.uniform(-3, 3)
        g = poe.exp_twist(xi, th)
        np.testing.assert_allclose(g, pin.exp6(pin.Motion(xi * th)).homogeneous, atol=1e-12)
        np.testing.assert_allclose(poe.twist_vee(poe.twist_hat(xi)), xi, atol=0)
        M = pin.SE3(g[:3, :3], g[:3, 3])
        np.testing.assert_allclose(poe.Ad(g), M.action, atol=1e-12)
        np.testing.assert_allclose(poe.inverse(g), M.inverse().homogeneous, atol=1e-12)
        xi2 = rng.normal(size=6)
        np.testing.assert_allclose(poe.ad(xi) @ xi2, pin.Motion(xi).cross(pin.Motion(xi2)).vector, atol=1e-12)
        np.testing.assert_allclose(poe.ad(xi), pin.Motion(xi).action, atol=1e-12)
        w = rng.normal(size=3)
        w /= np.linalg.norm(w)
        p = rng.normal(size=3)
        tw = poe.revolute_twist(w, p)
        a = poe.axis_point(tw)
        assert abs(a @ w) < 1e-12 and np.linalg.norm(np.cross(a - p, w)) < 1e-12
    # A pure translation (w = 0).
    np.testing.assert_allclose(poe.exp_twist([1, 2, 3, 0, 0, 0], 0.5)[:3, 3], [0.5, 1.0, 1.5])
