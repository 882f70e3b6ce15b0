"""The MuJoCo model and the servo references of `tipqp simulate` (tipqp.sim), without running a
scenario: the builder for both shipped robots, the rate interpolation, the edge geometry."""

import tomllib
from dataclasses import replace

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is the optional extra sim: pip install -e '.[sim]'")

from tipqp.errors import TipqpError  # noqa: E402
from tipqp.model.planner_config import load_planner_config  # noqa: E402
from tipqp.paths import repo_root  # noqa: E402
from tipqp.sim.contacts import centre_of_pressure, edge_distances, first_crossing, spans_area  # noqa: E402
from tipqp.sim.mjcf import ContactModel, ModelError, build_mjcf, check_level  # noqa: E402
from tipqp.sim.reference import MidpointRates, RampRates  # noqa: E402
from tipqp.sim.support import csp_inside, default_kind, support_for  # noqa: E402


@pytest.fixture(scope="module", params=["omms", "mecanum6", "tiago_dual"])
def robot(request):
    import pinocchio as pin

    cfg = load_planner_config(repo_root() / "scenarios" / request.param / "planner.toml")
    # free flyer: Pinocchio's centre of mass leaves out the universe body, where a fixed root would go
    pm = pin.buildModelFromUrdf(str(cfg.urdf), pin.JointModelFreeFlyer())
    return cfg, pm


def test_model_has_the_urdf_mass_joints_and_contacts(robot):
    cfg, pm = robot
    sm = build_mjcf(cfg, cfg.csp)
    m = mujoco.MjModel.from_xml_string(sm.xml)
    assert m.body_mass.sum() == pytest.approx(sum(i.mass for i in pm.inertias), rel=1e-12)
    assert sm.joint_names == [n for n in cfg.joints if n not in cfg.virtual_joints]
    assert m.nv == 6 + len(sm.joint_names)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    for g, v in zip(sm.contact_geoms, cfg.csp):
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g)
        # the sphere's lowest point is the CSP vertex, on the floor (z = 0) at the start
        bottom = d.geom_xpos[gid] - [0, 0, m.geom_size[gid][0]]
        assert np.allclose(bottom, [v[0], v[1], 0.0], atol=1e-12)
    # only the contact spheres can touch the floor
    assert [
        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(m.ngeom) if m.geom_contype[i]
    ] == sm.contact_geoms


def test_mass_centre_matches_pinocchio_at_a_random_pose(robot):
    import pinocchio as pin

    cfg, pm = robot
    sm = build_mjcf(cfg, cfg.csp)
    m = mujoco.MjModel.from_xml_string(sm.xml)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.0, 1.0, len(sm.joint_names))
    for name, val in zip(sm.joint_names, q):
        d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = val
    mujoco.mj_forward(m, d)
    qp = pin.neutral(pm)
    for name, val in zip(sm.joint_names, q):
        j = pm.joints[pm.getJointId(name)]
        qp[j.idx_q : j.idx_q + j.nq] = [np.cos(val), np.sin(val)] if j.nq == 2 else [val]
    c = pin.centerOfMass(pm, pm.createData(), qp)
    trunk = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "trunk")
    assert np.allclose(d.subtree_com[trunk] - d.xpos[trunk], c, atol=1e-12)


def test_model_errors_move_the_trunk_mass_centre(omms_cfg):
    base = mujoco.MjModel.from_xml_string(build_mjcf(omms_cfg, omms_cfg.csp).xml)
    off = mujoco.MjModel.from_xml_string(
        build_mjcf(omms_cfg, omms_cfg.csp, error=ModelError(trunk_com_shift=(0.02, 0, 0))).xml
    )
    trunk = mujoco.mj_name2id(base, mujoco.mjtObj.mjOBJ_BODY, "trunk")
    assert off.body_ipos[trunk] - base.body_ipos[trunk] == pytest.approx([0.02, 0.0, 0.0])
    soft = build_mjcf(omms_cfg, omms_cfg.csp, contact=ContactModel(time_constant=0.01))
    assert 'solref="0.01 1.0"' in soft.xml


def test_level_floor_only(omms_cfg):
    check_level(omms_cfg, [0, 0, -9.81], omms_cfg.csp, "s.toml")
    with pytest.raises(TipqpError, match="initial.gravity"):
        check_level(omms_cfg, [1.0, 0, -9.81], omms_cfg.csp, "s.toml")
    tilted = np.array(omms_cfg.csp)
    tilted[0, 2] = -0.05
    with pytest.raises(TipqpError, match="support.csp"):
        check_level(omms_cfg, [0, 0, -9.81], tilted, "s.toml")


def _at(ref, t):
    x, v, a = ref.sample([t])
    return x[0], v[0], a[0]


def test_midpoint_rates_give_the_planners_finite_difference_at_each_step():
    dt = 0.025
    rng = np.random.default_rng(0)
    rates = rng.normal(size=(30, 4))
    x0 = rng.normal(size=4)
    ref = MidpointRates(rates, dt, x0)
    assert np.allclose(_at(ref, 0.0)[0], x0)
    prev = np.zeros(4)
    for k in range(30):
        x, v, a = _at(ref, k * dt)
        assert np.allclose(a, (rates[k] - prev) / dt)
        assert np.allclose(v, 0.5 * (rates[k] + prev))
        assert np.allclose(_at(ref, (k + 0.5) * dt)[1], rates[k])
        prev = rates[k]
    # the position is the integral of the rate (trapezoid on a fine grid)
    ts = np.linspace(0.0, 29 * dt, 20001)
    x, v, _ = ref.sample(ts)
    integral = x0 + np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(ts)[:, None], axis=0)
    assert np.allclose(x[-1], integral, atol=1e-8)
    # before the start: at rest
    assert np.allclose(_at(ref, -dt)[1], 0.0) and np.allclose(_at(ref, -dt)[0], _at(ref, -dt / 2)[0])


def test_ramp_rates_accelerate_by_the_command_difference_over_one_step():
    dt = 0.025
    ref = RampRates(np.zeros(2), dt)
    ref.command(0.0, np.array([1.0, -2.0]))
    assert np.allclose(_at(ref, 0.01)[2], [1.0 / dt, -2.0 / dt])
    assert np.allclose(_at(ref, dt)[1], [1.0, -2.0])
    ref.command(dt, np.array([3.0, -2.0]))
    x, v, a = _at(ref, 1.5 * dt)
    assert np.allclose(a, [2.0 / dt, 0.0])
    assert np.allclose(v, [2.0, -2.0])
    # position continuous across the command: 0.5 * 1 * dt, then half a step at 1..2
    assert np.allclose(x[0], 0.5 * dt + dt / 2 * 1.5)
    # past the segment the commanded rate is held
    x2, v2, a2 = _at(ref, 3 * dt)
    assert np.allclose(v2, [3.0, -2.0]) and np.allclose(a2, 0.0)


def test_edges_cop_and_crossing():
    csp = np.array([[0.15, 0.0, -0.06], [-0.147, 0.2546, -0.06], [-0.147, -0.2546, -0.06]])
    d = edge_distances(np.array([[0.0, 0.0], [0.2, 0.0]]), csp)
    assert d[0].min() == pytest.approx(0.0976, abs=1e-4)  # docs/model.md M9
    assert d[1].min() < 0.0
    f = np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    cop = centre_of_pressure(f, csp)
    assert np.allclose(cop[0], csp[:, :2].mean(axis=0)) and np.all(np.isnan(cop[1])) and np.allclose(cop[2], csp[0, :2])
    assert first_crossing(np.array([0.0, 1.0, 2.0]), np.array([2.0, 1.0, -1.0])) == pytest.approx(1.5, abs=1e-5)
    assert first_crossing(np.array([0.0, 1.0]), np.array([1.0, -1e-9])) is None  # on the edge, not across
    assert first_crossing(np.array([0.0, 1.0]), np.array([1.0, 1.0])) is None


def test_support_is_the_wheels_contact_points(robot):
    cfg, pm = robot
    sup = support_for(cfg, cfg.csp)
    assert sup.kind == default_kind(cfg) == "wheels"
    # each wheel touches the floor wheel_radius below its joint's origin in C (Pinocchio's forward
    # kinematics of the URDF, the trunk at the identity), then the casters (support.extra_contacts)
    import pinocchio as pin

    nw = len(cfg.wheel_joints)
    data = pm.createData()
    pin.forwardKinematics(pm, data, pin.neutral(pm))
    origins = np.array([data.oMi[pm.getJointId(w)].translation for w in cfg.wheel_joints])
    assert np.allclose(sup.points[:nw], origins - [0.0, 0.0, cfg.base["wheel_radius"]], atol=1e-12)
    casters = tomllib.loads(cfg.file.read_text()).get("support", {}).get("extra_contacts", [])
    assert len(sup.points) == nw + len(casters) and np.array_equal(sup.points[nw:], np.reshape(casters, (-1, 3)))
    # counter-clockwise hull, every point on or inside it
    assert np.min(edge_distances(sup.points[:, :2], sup.polygon)) > -1e-12
    e = np.roll(sup.polygon[:, :2], -1, axis=0) - sup.polygon[:, :2]
    assert np.all(e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0] > 0.0)
    m = mujoco.MjModel.from_xml_string(build_mjcf(cfg, sup.points).xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    for i, p in enumerate(sup.points):
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"contact_{i + 1}")
        assert np.allclose(d.geom_xpos[gid] - [0, 0, m.geom_size[gid][0]], [p[0], p[1], 0.0], atol=1e-12)


def test_the_csp_lies_inside_the_wheels_by_its_margin(omms_cfg, mecanum6_cfg):
    # mecanum6: csp = "wheels" moved 3 cm inwards; the OMMS's default CSP: p2, p3 3 mm inside
    # the rear wheels' edge (x = -0.147 vs -0.15), p1 at x = 0.15 well inside wheel 1 (x = 0.3)
    assert csp_inside(support_for(mecanum6_cfg, mecanum6_cfg.csp), mecanum6_cfg.csp) == pytest.approx(0.03, abs=1e-12)
    assert csp_inside(support_for(omms_cfg, omms_cfg.csp), omms_cfg.csp) == pytest.approx(0.003, abs=1e-12)
    on_csp = support_for(omms_cfg, omms_cfg.csp, "csp")
    assert on_csp.kind == "csp" and np.array_equal(on_csp.points, omms_cfg.csp)
    assert csp_inside(on_csp, omms_cfg.csp) == pytest.approx(0.0, abs=1e-12)


def test_support_errors_are_one_line(omms_cfg):
    with pytest.raises(TipqpError, match="--support"):
        support_for(omms_cfg, omms_cfg.csp, "tyres")
    planar = replace(omms_cfg, base={"type": "planar"})
    assert default_kind(planar) == "csp"
    with pytest.raises(TipqpError, match="base.type"):
        support_for(planar, omms_cfg.csp, "wheels")
    low = np.array(omms_cfg.csp)
    low[:, 2] = -0.05  # a CSP on another plane than the wheels' contacts
    with pytest.raises(TipqpError, match="base.wheel_radius"):
        support_for(omms_cfg, low)


def test_the_robot_stands_while_its_loaded_contacts_span_an_area():
    # two wheels on the y axis and two casters behind: any three of them, not only all four
    pts = np.array([[0.0, 0.2, 0.0], [0.0, -0.2, 0.0], [-0.2, 0.1, 0.0], [-0.2, -0.1, 0.0]])
    f = np.array(
        [
            [1.0, 1.0, 1.0, 1.0],  # all loaded
            [1.0, 1.0, 0.0, 1.0],  # a caster lifted: three contacts, an area
            [1.0, 1.0, 0.0, 0.0],  # both casters lifted: the wheel axis, a line (it tips)
            [0.0, 0.0, 1.0, 1.0],  # the casters alone: a line
            [0.0, 1.0, 1.0, 1.0],
        ]
    )
    assert spans_area(f, pts).tolist() == [True, True, False, False, True]
    # three contacts on one line never span an area
    line = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.3, 0.0, 0.0]])
    assert not spans_area(np.ones((1, 3)), line).any()
