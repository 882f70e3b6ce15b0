"""planner.toml base types, locked joints and per-end-effector tasks, on copies of the
mecanum6 robot in tmp_path (its URDF used as published; joints the config does not plan
are locked: Pinocchio's reduced model in the exporter)."""

from __future__ import annotations

import re
import shutil

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from tipqp.errors import TipqpError
from tipqp.model import base_kinematics as bk
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root
from tipqp.symbolic.model import load_symbolic_model
from tipqp.symbolic.quantities import RigidBody

SRC = repo_root() / "scenarios" / "mecanum6"
ARM = ["joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6"]
WHEELS = ["wheel_fl_joint", "wheel_fr_joint", "wheel_rl_joint", "wheel_rr_joint"]


def _write(tmp_path, base: str, names: list[str], locked: dict, tasks=("pose",), support=None):
    shutil.copy(SRC / "mecanum6.urdf", tmp_path / "mecanum6.urdf")
    n = len(names)
    ees = "".join(
        f'[[end_effector]]\nframe = "{f}"\nsuffix = "e{k}"\ntask = "{t}"\n\n'
        for k, (f, t) in enumerate(zip(["tool", "link_4"], tasks))
    )
    lock = "{ " + ", ".join(f"{k} = {v!r}" for k, v in locked.items()) + " }"
    text = f"""[robot]
name = "variant"
urdf = "mecanum6.urdf"
root_link = "base"

[base]
{base}

[joints]
names = {names!r}
suffixes = {[f"j{i}" for i in range(n)]!r}
locked = {lock}
acceleration_limits = {[3.0] * n!r}
range_scale_low = 0.95
range_scale_high = 0.95
velocity_scale = 0.9
acceleration_scale = 0.9

[cost]
W = {[1.0] * n!r}

[support]
normal = [0.0, 0.0, 1.0]
{support or "csp = [[0.19, -0.16, -0.05], [0.19, 0.16, -0.05], [-0.19, 0.16, -0.05], [-0.19, -0.16, -0.05]]"}

[control]
sample_time = 0.025

{ees}[[load]]
frame = "tool"
suffix = "t"
"""
    (tmp_path / "planner.toml").write_text(text)
    return tmp_path / "planner.toml"


def _full_model_state(locked: dict, values: dict):
    """Pinocchio (double, full URDF, free flyer) configuration with the given joint values."""
    model = pin.buildModelFromUrdf(str(SRC / "mecanum6.urdf"), pin.JointModelFreeFlyer())
    dq = np.zeros(model.nv)
    for name, v in {**locked, **values}.items():
        dq[model.joints[model.getJointId(name)].idx_v] = v
    return model, pin.integrate(model, pin.neutral(model), dq)


def test_locked_joints_match_the_full_model(tmp_path):
    locked = {"joint_6": 0.7, "wheel_rl_joint": 1.3, "wheel_rr_joint": -0.4}
    cfg = load_planner_config(
        _write(
            tmp_path,
            'type = "differential"\nwheel_joints = ["wheel_fl_joint", "wheel_fr_joint"]\n'
            "wheel_radius = 0.05\ntrack_width = 0.38\naxle_x = 0.22",
            WHEELS[:2] + ARM[:5],
            locked,
            tasks=("position",),
            support='csp = "wheels"\nextra_contacts = [[-0.22, 0.19, -0.05], [-0.22, -0.19, -0.05]]   # the locked rear wheels as casters\ncsp_margin = 0.03',
        )
    )
    assert cfg.locked == locked and cfg.nq == 7 and cfg.ntask == 3
    np.testing.assert_allclose(cfg.P, bk.differential_P(0.38, 0.05, 0.22), atol=0)
    np.testing.assert_allclose(np.abs(cfg.csp), [[0.19, 0.16, 0.05]] * 4, atol=1e-15)
    sym = load_symbolic_model(cfg, tmp_path / "export")
    assert sym.info["nv"] == 6 + 7
    model, _ = _full_model_state(locked, {})
    data = model.createData()
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = rng.uniform(-1.5, 1.5, cfg.nq)
        _, qf = _full_model_state(locked, dict(zip(cfg.joints, q)))
        pin.framesForwardKinematics(model, data, qf)
        M = data.oMf[model.getFrameId("tool")]
        p, R = sym.fk(q)
        np.testing.assert_allclose(p[0], M.translation, atol=1e-12)
        np.testing.assert_allclose(R[0], M.rotation, atol=1e-12)
        # static support wrench of the reduced model = Pinocchio's floating-base gravity rows of the full one
        model.gravity.linear = np.array([0.0, 0.0, -9.81])
        tau = pin.rnea(model, data, qf, np.zeros(model.nv), np.zeros(model.nv))
        z = np.zeros(cfg.nq)
        _, F_S, _, _ = sym.functions["monitor"](q, z, z, [0, 0, -9.81], np.zeros(1), cfg.csp.ravel())
        np.testing.assert_allclose(np.array(F_S).ravel(), tau[:6], atol=1e-10)


def test_planar_base_rates_are_the_trunk_twist(tmp_path):
    cfg = load_planner_config(
        _write(
            tmp_path,
            'type = "planar"\nvelocity_limits = [0.8, 0.6, 1.2]',
            ["base_vx", "base_vy", "base_wz"] + ARM,
            {w: 0.0 for w in WHEELS},
            tasks=("pose", "none"),
        )
    )
    assert cfg.wheel_joints == ["base_vx", "base_vy", "base_wz"] and cfg.nq == 9 and cfg.ntask == 6
    np.testing.assert_allclose(cfg.qd_max[:3], [0.8, 0.6, 1.2])
    assert np.all(np.isinf(cfg.q_lo[:3]))
    sym = load_symbolic_model(cfg, tmp_path / "export")
    rb = RigidBody(sym.rigid_body, sym.info, cfg)
    q = np.concatenate([[0.3, -0.2, 0.1], np.radians([10, 60, -110, -40, 20, 30])])
    qs = ca.SX.sym("q", cfg.nq)
    J = np.array(ca.Function("J", [qs], [rb.frame_jacobian(qs, "tool")])(q))
    p, _ = sym.fk(q)
    p = p[0]
    np.testing.assert_allclose(J[:, 0], [1, 0, 0, 0, 0, 0], atol=1e-15)  # vx moves the tool along x
    np.testing.assert_allclose(J[:, 1], [0, 1, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(J[:, 2], [-p[1], p[0], 0, 0, 0, 1], atol=1e-12)  # wz: e_z x p
    # the base-rate entries of q are not joint angles: the kinematics ignore them
    q2 = q.copy()
    q2[:3] = [5.0, -3.0, 2.0]
    np.testing.assert_allclose(sym.fk(q2)[0], sym.fk(q)[0], atol=0)
    z = np.zeros(cfg.nq)
    qd = np.concatenate([[0.2, -0.1, 0.3], np.zeros(6)])
    V_C = np.array(sym.functions["monitor"](q, z, qd, [0, 0, -9.81], np.zeros(1), cfg.csp.ravel())[3]).ravel()
    np.testing.assert_allclose(V_C, [0.2, -0.1, 0, 0, 0, 0.3], atol=0)
    # x = [qd; s]; rows: task, coupling (ns), rate (nq), s bounds (ns): the "none" task adds no rows
    qp = sym.functions["qp"]
    assert (qp.size1_out("A"), qp.size2_out("A")) == (6 + 2 * cfg.ns + cfg.nq, cfg.nq + cfg.ns)


def test_fixed_base_has_no_base_rates(tmp_path):
    cfg = load_planner_config(_write(tmp_path, 'type = "fixed"', ARM, {w: 0.0 for w in WHEELS}))
    assert cfg.P.shape == (6, 0) and cfg.wheel_joints == [] and cfg.nq == 6
    sym = load_symbolic_model(cfg, tmp_path / "export")
    q = np.radians([10, 60, -110, -40, 20, 30])
    qd = np.full(6, 0.3)
    V_C = np.array(sym.functions["monitor"](q, qd, qd, [0, 0, -9.81], np.zeros(1), cfg.csp.ravel())[3]).ravel()
    np.testing.assert_array_equal(V_C, np.zeros(6))
    # at rest the base carries the whole weight (the locked wheels included)
    z = np.zeros(6)
    F_S = np.array(sym.functions["monitor"](q, z, z, [0, 0, -9.81], np.zeros(1), cfg.csp.ravel())[1]).ravel()
    assert F_S[2] == pytest.approx(9.81 * 61.05, abs=1e-9)
    qp = sym.functions["qp"]
    assert (qp.size1_out("A"), qp.size2_out("A")) == (6 + 2 * cfg.ns + 6, 6 + cfg.ns)  # x = [qd; s]


@pytest.mark.parametrize(
    "base, names, locked, support, field",
    [
        (
            'type = "planar"\nvelocity_limits = [1, 1, 1]',
            ARM + ["base_vx", "base_vy", "base_wz"],
            {w: 0.0 for w in WHEELS},
            None,
            "joints.names",
        ),
        ('type = "fixed"', ARM, {"wheel_fl_joint": 0.0}, None, "joints.names"),  # wheels neither planned nor locked
        ('type = "fixed"', ARM, {**{w: 0.0 for w in WHEELS}, "no_joint": 1.0}, None, "joints.locked.no_joint"),
        (
            'type = "fixed"',
            ARM,
            {**{w: 0.0 for w in WHEELS}, "joint_1": 1.0},
            None,
            "joints.names[0]",
        ),  # planned and locked
        (
            'type = "differential"\nwheel_joints = ["wheel_fl_joint", "wheel_fr_joint"]\nwheel_radius = 0.05\ntrack_width = 0.38\naxle_x = 0.22',
            WHEELS[:2] + ARM,
            {"wheel_rl_joint": 0.0, "wheel_rr_joint": 0.0},
            'csp = "wheels"',
            "support.csp_margin",
        ),  # 2 contacts: no area
        (
            'type = "mecanum"\nwheel_joints = '
            + repr(WHEELS)
            + "\nwheel_positions = [[0.22, 0.19], [0.22, -0.19], [-0.22, 0.19], [-0.22, -0.19]]\n"
            "roller_angles_deg = [45.0, 45.0, 45.0, 45.0]\nwheel_radius = 0.05",
            WHEELS + ARM,
            {},
            None,
            "base.roller_angles_deg",
        ),  # rank 2
        (
            'type = "mecanum"\nwheel_joints = '
            + repr(WHEELS)
            + "\nwheel_positions = [[0.22, 0.19], [0.22, -0.19], [-0.22, 0.19], [-0.22, -0.19]]\n"
            "roller_angles_deg = [45.0, -45.0, -45.0, 45.0]\nwheel_radius = 0.05",
            WHEELS + ARM,
            {},
            'csp = "wheels"\ncsp_margin = 0.5',
            "support.csp_margin",
        ),
    ],
)
def test_config_mistakes_name_the_field(tmp_path, base, names, locked, support, field):
    path = _write(tmp_path, base, names, locked, support=support)
    with pytest.raises(TipqpError) as e:
        load_planner_config(path)
    assert e.value.field == field, str(e.value)


@pytest.mark.parametrize("kind", ["planar", "fixed"])
def test_planar_and_fixed_bases_run_compiled(tmp_path, kind):
    """Generate, build and run a reach with the compiled planner for the bases without wheels."""
    from tipqp.build import build_runtime
    from tipqp.generate import pipeline
    from tipqp.scenario.run import run_compiled
    from tipqp.scenario.scenario import load_scenario

    if kind == "planar":
        base, names, q0, target = (
            'type = "planar"\nvelocity_limits = [0.8, 0.6, 1.2]',
            ["base_vx", "base_vy", "base_wz"] + ARM,
            [0.0] * 3,
            1.35,
        )
    else:
        base, names, q0, target = 'type = "fixed"', ARM, [], 0.45  # within the arm's own reach
    config = _write(tmp_path, base, names, {w: 0.0 for w in WHEELS})
    res = pipeline.generate(config, tmp_path / "gen")
    lib = build_runtime(res.outdir, tmp_path / "build", "variant")
    text = (repo_root() / "scenarios" / "mecanum6_reach.toml").read_text()
    text = text.replace('model = "mecanum6/planner.toml"', 'model = "planner.toml"')
    text = re.sub(r"q_deg = \[[^\]]*\]", f"q_deg = {q0 + [0.0, 60.0, -110.0, -40.0, 0.0, 0.0]!r}", text)
    text = text.replace("target_x = 1.35", f"target_x = {target!r}")
    (tmp_path / "sc.toml").write_text(text)
    cfg = load_planner_config(config)
    sym = load_symbolic_model(cfg, tmp_path / "export")
    sc = load_scenario(tmp_path / "sc.toml", fk=sym.fk)
    status, log, cols = run_compiled(sc, lib)
    c = {k: i for i, k in enumerate(cols)}
    assert status == 0 and np.all(log[:, c["qp_status"]] == 0)
    assert log[:, [c[f"u_{i + 1}"] for i in range(cfg.ns)]].max() <= 1e-6
    assert log[:, c["ee_pos_err_e0"]].max() < 1e-3
    if kind == "planar":
        assert log[-1, c["base_x"]] > 0.25  # the arm alone cannot reach x = 1.35 m
    else:
        assert np.all(log[:, c["base_x"]] == 0.0) and np.all(log[:, c["base_y"]] == 0.0)
