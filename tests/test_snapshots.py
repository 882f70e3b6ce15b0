"""Panel (f)'s stick figure is built from the kinematic tree, for any robot: the chains, the
wheel spokes and the end-effector points are checked against Pinocchio's numeric kinematics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from test_bases_config import ARM, WHEELS, _write

from tipqp.model.planner_config import load_planner_config
from tipqp.scenario.snapshots import Skeleton, to_pinocchio_q
from tipqp.symbolic.model import load_symbolic_model
from tipqp.verify.numeric_model import NumericModel


def _check_against_pinocchio(sym, skel, q, base):
    """Every arm polyline is [trunk top, joint origins of the chain..., EE point], moved to the world."""
    num = NumericModel(sym.cfg)
    pin.forwardKinematics(num.model, num.data, num.q_pin(q))
    origins = np.array([num.data.oMi[j].translation for j in range(1, num.model.njoints)])
    # the skeleton's own model (double precision) names and places the bodies as the exporter's SX one
    assert skel.names == list(sym.info["bodies"])
    np.testing.assert_allclose(
        skel.origins(q), np.array(sym.rigid_body["bodies"](to_pinocchio_q(sym)(q))).T, atol=1e-12
    )
    lines = skel.lines(q, base, sym.cfg.csp)
    cy, sy = np.cos(base[2]), np.sin(base[2])
    R = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1.0]])
    to_world = lambda p: p @ R.T + [base[0], base[1], 0.0]  # noqa: E731
    arms = [p for k, p in lines if k == "arm"]
    assert len(arms) == len(skel.arms)
    ee_p, _ = sym.fk(q)
    for pts, chain, e in zip(arms, skel.arms, skel.arm_ee):
        want = [origins[i] for i in chain] + ([ee_p[e]] if e is not None else [])
        want = [w for k, w in enumerate(want) if k == 0 or np.linalg.norm(w - want[k - 1]) > 1e-9]
        np.testing.assert_allclose(pts[-len(want) :], to_world(np.array(want)), atol=1e-12)
    wheels = [p for k, p in lines if k == "wheel"]
    for pts, w in zip(wheels, skel.wheels):
        np.testing.assert_allclose(pts[1], to_world(origins[w]), atol=1e-12)
    return arms, wheels


def test_omms_two_arms_three_wheels(omms_sym):
    skel = Skeleton(omms_sym.cfg, omms_sym.fk)
    assert [len(a) for a in skel.arms] == [7, 7] and skel.arm_ee == [0, 1] and len(skel.wheels) == 3
    q = np.random.default_rng(1).uniform(-1, 1, omms_sym.cfg.nq)
    _check_against_pinocchio(omms_sym, skel, q, [0.4, -0.2, 0.7])


def test_mecanum6_one_arm_four_wheels(mecanum6_sym):
    """The arm of the mecanum robot (links named link_1..link_6) is drawn, out to its tool."""
    skel = Skeleton(mecanum6_sym.cfg, mecanum6_sym.fk)
    names = skel.names
    assert [[names[i] for i in a] for a in skel.arms] == [[f"link_{k}" for k in range(1, 7)]]
    assert skel.arm_ee == [0] and len(skel.wheels) == 4
    q = np.random.default_rng(2).uniform(-1, 1, mecanum6_sym.cfg.nq)
    arms, wheels = _check_against_pinocchio(mecanum6_sym, skel, q, [1.0, 0.5, -0.3])
    assert np.linalg.norm(arms[0][-1] - arms[0][-2]) > 0.01  # the tool point closes the chain


def test_locked_and_planar_variants(tmp_path):
    """Locked joints merge their links into the parent; a planar base has no wheel bodies."""
    a = tmp_path / "locked"
    a.mkdir()
    cfg = load_planner_config(
        _write(
            a,
            'type = "differential"\nwheel_joints = ["wheel_fl_joint", "wheel_fr_joint"]\n'
            "wheel_radius = 0.05\ntrack_width = 0.38\naxle_x = 0.22",
            WHEELS[:2] + ARM[:5],
            {"joint_6": 0.7, "wheel_rl_joint": 1.3, "wheel_rr_joint": -0.4},
            tasks=("position", "position"),
        )
    )
    sym = load_symbolic_model(cfg, a / "export")
    skel = Skeleton(sym.cfg, sym.fk)
    # link_6 (locked) is merged into link_5, which now carries the tool frame; link_4's EE is mid-chain
    assert [[skel.names[i] for i in c] for c in skel.arms] == [[f"link_{k}" for k in range(1, 6)]]
    assert skel.arm_ee == [0] and len(skel.wheels) == 2
    _check_against_pinocchio(sym, skel, np.random.default_rng(3).uniform(-1, 1, cfg.nq), [0.0, 0.0, 0.0])
    b = tmp_path / "planar"
    b.mkdir()
    cfg = load_planner_config(
        _write(
            b,
            'type = "planar"\nvelocity_limits = [0.8, 0.6, 1.2]',
            ["base_vx", "base_vy", "base_wz"] + ARM,
            {w: 0.0 for w in WHEELS},
        )
    )
    sym = load_symbolic_model(cfg, b / "export")
    skel = Skeleton(sym.cfg, sym.fk)
    assert len(skel.arms) == 1 and len(skel.arms[0]) == 6 and skel.wheels == []
    _check_against_pinocchio(sym, skel, np.random.default_rng(4).uniform(-1, 1, cfg.nq), [0.2, 0.1, 1.0])
