"""Base kinematics P (V_C = P qdot_w) for every base type, checked against Pinocchio's own
kinematics: the wheels' material points at the ground contacts must not slip."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tipqp.errors import TipqpError
from tipqp.model import base_kinematics as bk

R = 0.05


def _wheeled_urdf(path, centres, axes):
    """Trunk 'base' + continuous wheels with centres (x, y, 0) and the given spin axes."""
    parts = [
        '<?xml version="1.0"?>\n<robot name="b">\n<link name="base"><inertial><mass value="10"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>\n'
    ]
    for i, (c, a) in enumerate(zip(centres, axes)):
        parts.append(
            f'<joint name="w{i}" type="continuous"><parent link="base"/><child link="l{i}"/>'
            f'<origin xyz="{c[0]} {c[1]} 0"/><axis xyz="{a[0]} {a[1]} {a[2]}"/>'
            f'<limit effort="1" velocity="10"/></joint>\n'
            f'<link name="l{i}"><inertial><mass value="1"/>'
            f'<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>\n'
        )
    path.write_text("".join(parts) + "</robot>\n")
    return path


def _contact_velocities(urdf, P, qdot_w, angles):
    """World velocity of each wheel's material point at its contact, from Pinocchio (v_full = [P qd; qd])."""
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    data = model.createData()
    names = [f"w{i}" for i in range(len(qdot_w))]
    dq = np.zeros(model.nv)
    v = np.zeros(model.nv)
    v[:6] = P @ qdot_w
    for i, n in enumerate(names):
        j = model.getJointId(n)
        dq[model.joints[j].idx_v] = angles[i]
        v[model.joints[j].idx_v] = qdot_w[i]
    q = pin.integrate(model, pin.neutral(model), dq)
    pin.forwardKinematics(model, data, q, v)
    out = []
    for n in names:
        j = model.getJointId(n)
        oMi = data.oMi[j]
        contact = np.array(oMi.translation) + np.array([0.0, 0.0, -R])  # right below the centre
        # velocity of the joint's body point that is at `contact` (spatial velocity in world frame)
        vw = oMi.act(data.v[j])
        out.append(np.array(vw.linear) + np.cross(np.array(vw.angular), contact))
    return np.array(out)


@pytest.mark.parametrize("n_wheels", [3, 4, 5])
def test_omni_any_layout_rolls_without_slip(tmp_path, n_wheels):
    rng = np.random.default_rng(n_wheels)
    # the paper's 0/120/240 deg layout, and evenly spread 4- and 5-wheel layouts turned by 0.3 rad
    ang = np.radians([0, 120, 240]) if n_wheels == 3 else np.linspace(0, 2 * np.pi, n_wheels, endpoint=False) + 0.3
    d = 0.3
    axes = np.stack([np.cos(ang), np.sin(ang), 0 * ang], axis=1)
    urdf = _wheeled_urdf(tmp_path / "o.urdf", d * axes, axes)
    # the generator takes degrees (exact sines, tipqp.model.exact)
    P = bk.omni_wheel_P(np.degrees(ang), R, d)
    A = bk.roller_wheel_rows(axes, np.hstack([d * axes[:, :2], np.full((n_wheels, 1), -R)]), R, np.full(n_wheels, 90.0))
    if n_wheels == 3:
        np.testing.assert_allclose(
            bk.roller_wheel_P(axes, np.hstack([d * axes[:, :2], np.full((3, 1), -R)]), R, np.full(3, 90.0)),
            P,
            atol=1e-15,
        )
    for _ in range(20):
        # A realisable wheel-rate vector: the rates produced by some base twist.
        qd = A @ rng.normal(size=3)
        vc = _contact_velocities(urdf, P, qd, rng.uniform(-np.pi, np.pi, n_wheels))
        t = np.stack([-np.sin(ang), np.cos(ang), 0 * ang], axis=1)
        np.testing.assert_allclose(np.sum(vc * t, axis=1), 0.0, atol=1e-12)  # no slip along the rolling direction
        np.testing.assert_allclose(vc[:, 2], 0.0, atol=1e-12)  # stays on the ground


def test_mecanum_rolls_without_slip_along_rollers(tmp_path):
    rng = np.random.default_rng(7)
    centres = np.array([[0.22, 0.19], [0.22, -0.19], [-0.22, 0.19], [-0.22, -0.19]])
    alpha = np.radians([45.0, -45.0, -45.0, 45.0])
    axes = np.tile([0.0, 1.0, 0.0], (4, 1))
    urdf = _wheeled_urdf(tmp_path / "m.urdf", centres, axes)
    P = bk.mecanum_P(centres, R, np.degrees(alpha))
    assert P.shape == (6, 4) and np.linalg.matrix_rank(P) == 3
    # Roller axis in the ground plane: spin axis (+y) turned by alpha towards the rolling direction (-x).
    s = np.stack([-np.sin(alpha), np.cos(alpha), 0 * alpha], axis=1)
    for _ in range(20):
        V = rng.normal(size=3)
        qd = np.linalg.pinv(P[[0, 1, 5]]) @ V  # the rates that realise V
        np.testing.assert_allclose(P[[0, 1, 5]] @ qd, V, atol=1e-12)
        vc = _contact_velocities(urdf, P, qd, rng.uniform(-np.pi, np.pi, 4))
        np.testing.assert_allclose(np.sum(vc * s, axis=1), 0.0, atol=1e-12)
        np.testing.assert_allclose(vc[:, 2], 0.0, atol=1e-12)
    # Pure forward: all four wheels at the same rate give vx = r qd, nothing else.
    np.testing.assert_allclose(P @ np.ones(4), [R, 0, 0, 0, 0, 0], atol=1e-15)


def test_differential_drive_is_nonholonomic_and_rolls(tmp_path):
    rng = np.random.default_rng(3)
    w = 0.5
    urdf = _wheeled_urdf(tmp_path / "d.urdf", [[0.1, w / 2], [0.1, -w / 2]], [[0, 1, 0], [0, 1, 0]])
    P = bk.differential_P(w, R, axle_x=0.1)
    assert P.shape == (6, 2)
    for _ in range(20):
        qd = rng.uniform(-5, 5, size=2)  # any pair of rates is realisable
        V = P @ qd
        # A conventional wheel does not slip in any direction: the full contact velocity is zero.
        vc = _contact_velocities(urdf, P, qd, rng.uniform(-np.pi, np.pi, 2))
        np.testing.assert_allclose(vc, 0.0, atol=1e-12)
        # nonholonomic: the axle centre never moves sideways
        np.testing.assert_allclose(V[1] + V[5] * 0.1, 0.0, atol=1e-15)
    np.testing.assert_allclose(P @ [1.0, 1.0], [R, 0, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(P @ [1.0, -1.0], [0, -0.1 * (-2 * R / w), 0, 0, 0, -2 * R / w], atol=1e-15)


def test_planar_and_fixed_bases():
    P = bk.planar_twist_P()
    np.testing.assert_array_equal(P @ [1.0, 2.0, 3.0], [1.0, 2.0, 0, 0, 0, 3.0])
    assert bk.fixed_P().shape == (6, 0)


def test_csp_from_contacts_with_margin():
    pts = [[0.3, 0.2, -0.05], [-0.3, 0.2, -0.05], [0.3, -0.2, -0.05], [-0.3, -0.2, -0.05], [0.0, 0.0, -0.05]]
    csp = bk.shrink_polygon(pts, np.array([0.0, 0.0, 1.0]), 0.02, None, "m")
    assert len(csp) == 4
    np.testing.assert_allclose(np.sort(np.abs(csp[:, 0])), [0.28] * 4, atol=1e-15)
    np.testing.assert_allclose(np.abs(csp[:, 1]), [0.18] * 4, atol=1e-15)
    np.testing.assert_allclose(csp[:, 2], -0.05, atol=1e-15)
    area = sum(np.cross(csp[k], csp[(k + 1) % 4])[2] for k in range(4))
    assert area > 0  # counter-clockwise about +z
    with pytest.raises(TipqpError):
        bk.shrink_polygon(pts, np.array([0.0, 0.0, 1.0]), 0.25, None, "m")
    with pytest.raises(TipqpError):
        bk.shrink_polygon(pts[:2], np.array([0.0, 0.0, 1.0]), 0.0, None, "m")  # two wheels span no area
