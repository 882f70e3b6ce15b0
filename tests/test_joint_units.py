"""Units by joint type (issue 15, item 5): a prismatic joint takes metres and m/s in the scenario
(initial.q, posture.target), in range messages and in figure labels; `_deg` keys are refused for
a robot that plans one. On the lift robot (mecanum6 plus a prismatic torso lift, planned)."""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pytest
from lift_robot import LIFT, write_config

from tipqp.errors import TipqpError
from tipqp.interface import config_log_columns
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root
from tipqp.scenario.figure import build_figure, joint_groups
from tipqp.scenario.scenario import load_scenario

ARM_DEG = [0.0, 60.0, -110.0, -40.0, 0.0, 0.0]
REACH = repo_root() / "scenarios" / "mecanum6_reach.toml"


def _fk(q):
    return np.zeros((1, 3)), np.eye(3)[None]


def _scenario(tmp_path, initial: str, posture: str = "", duration: float = 8.0) -> object:
    """The mecanum6 reach on the lift robot (torso lift planned last), its [initial] joint key
    replaced by `initial`, and a [posture] table when given."""
    write_config(tmp_path, "lock_unplanned = true", names=[LIFT[0]])
    text = REACH.read_text().replace('model = "mecanum6/planner.toml"', 'model = "planner.toml"')
    text = re.sub(r"q_deg = \[[^\]]*\]", initial, text).replace("duration = 8.0", f"duration = {duration!r}")
    p = tmp_path / "sc.toml"
    p.write_text(text + (f"\n[posture]\nweight = 1000.0\n{posture}\n" if posture else ""))
    return p


def _err(path) -> TipqpError:
    with pytest.raises(TipqpError) as info:
        load_scenario(path, fk=_fk)
    return info.value


def test_initial_q_takes_metres_for_a_prismatic_joint_and_degrees_for_revolute(tmp_path):
    sc = load_scenario(
        _scenario(tmp_path, f"q = {[0.0] * 4 + ARM_DEG + [0.15]!r}", "target = " + repr([0.0] * 10 + [0.25])), fk=_fk
    )
    assert sc.cfg.joint_types[-1] == "prismatic" and sc.cfg.joints[-1] == LIFT[0]
    assert sc.q0[-1] == 0.15  # not radians(0.15) = 0.0026
    np.testing.assert_array_equal(sc.q0[:10], np.radians([0.0] * 4 + ARM_DEG))
    assert sc.posture[-1] == 0.25 and np.all(sc.posture[:10] == 0.0)


@pytest.mark.parametrize("key", ["initial", "posture"])
def test_deg_keys_are_refused_when_a_planned_joint_is_prismatic(tmp_path, key):
    vec = [0.0] * 4 + ARM_DEG + [0.15]
    path = (
        _scenario(tmp_path, f"q_deg = {vec!r}")
        if key == "initial"
        else _scenario(tmp_path, f"q = {vec!r}", f"target_deg = {vec!r}")
    )
    e = _err(path)
    field = "initial.q_deg" if key == "initial" else "posture.target_deg"
    assert e.field == field and e.found == f"prismatic joint {LIFT[0]}"
    assert "metres for prismatic" in e.expected


@pytest.mark.parametrize(
    "initial, field, expected, found",
    [
        # the torso's URDF range [0, 0.35] m scaled by 0.95 (eq. 31): [0, 0.3325] m
        (
            f"q = {[0.0] * 4 + ARM_DEG + [0.34]!r}",
            "initial.q[10]",
            "torso_lift within its scaled range [0, 0.3325] m",
            "0.34 m",
        ),
        # a revolute joint's range in degrees: the URDF's +-3.1416 rad scaled by 0.95 = +-171.0004 deg
        (
            f"q = {[0.0] * 4 + [175.0] + ARM_DEG[1:] + [0.1]!r}",
            "initial.q[4]",
            "joint_1 within its scaled range [-171, 171] deg",
            "175 deg",
        ),
    ],
)
def test_range_messages_are_in_the_joints_unit(tmp_path, initial, field, expected, found):
    e = _err(_scenario(tmp_path, initial))
    assert (e.field, e.expected, e.found) == (field, expected, found)


def test_both_keys_or_neither_are_refused(tmp_path):
    vec = [0.0] * 4 + ARM_DEG + [0.1]
    e = _err(_scenario(tmp_path, f"q = {vec!r}\nq_deg = {vec!r}"))
    assert e.field == "initial.q_deg" and "not both" in e.expected
    e = _err(_scenario(tmp_path, "gravity_typo = 1"))
    assert e.field == "initial.q" and e.found == "nothing" and "initial.q_deg" in e.expected


def test_an_all_revolute_robot_reads_q_and_q_deg_alike(tmp_path, mecanum6_sym):
    """The shipped scenarios keep q_deg; initial.q with the same degrees gives the same q0."""
    a = load_scenario(REACH, fk=mecanum6_sym.fk)
    text = REACH.read_text().replace(
        'model = "mecanum6/planner.toml"', f'model = "{REACH.parent}/mecanum6/planner.toml"'
    )
    (tmp_path / "q.toml").write_text(text.replace("q_deg = [", "q = ["))
    b = load_scenario(tmp_path / "q.toml", fk=mecanum6_sym.fk)
    np.testing.assert_array_equal(a.q0, b.q0)
    np.testing.assert_array_equal(a.ee_ref_p, b.ee_ref_p)


def test_rate_panels_say_m_per_s_for_linear_rates(tmp_path):
    cfg = load_planner_config(write_config(tmp_path, "lock_unplanned = true", names=[LIFT[0]]))
    groups = joint_groups(cfg)
    assert [(g[0], g[2]) for g in groups] == [
        ("wheel rotation rates", ["rad/s"] * 4),
        ("arm a joint rates", ["rad/s"] * 6),
        ("arm x joint rates", ["m/s"]),
    ]
    cols = config_log_columns(cfg)
    log = np.zeros((5, len(cols)))
    log[:, cols.index("t")] = 0.025 * np.arange(5)
    fig = build_figure(log, cols, cfg.csp, groups=groups)
    assert [ax.get_ylabel() for ax in fig.axes[:3]] == ["rad/s", "rad/s", "m/s"]
    # a planar base's twist: vx, vy in m/s, wz in rad/s, in one panel that says which is which
    planar = SimpleNamespace(
        wheel_joints=["base_vx", "base_vy", "base_wz"],
        base={"type": "planar"},
        suffixes=["vx", "vy", "wz", "a1"],
        joint_types=["virtual_linear", "virtual_linear", "virtual_angular", "revolute"],
    )
    assert joint_groups(planar)[0] == ("base twist rates", ["vx", "vy", "wz"], ["m/s", "m/s", "rad/s"])
    cols = ["t"] + [f"qd_{s}" for s in planar.suffixes] + [c for c in cols if not c.startswith(("t", "qd_"))]
    log = np.zeros((5, len(cols)))
    fig = build_figure(log, cols, cfg.csp, groups=joint_groups(planar)[:1])
    ax = fig.axes[0]
    assert ax.get_ylabel() == "m/s, rad/s"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["vx (m/s)", "vy (m/s)", "wz (rad/s)"]


def test_compiled_run_plans_the_lift_in_metres(tmp_path):
    """Generate, build and run the lift robot holding its tool with the posture term pulling the
    torso from 0.15 m to 0.25 m: the log's q of the lift is metres, and it settles at 0.25 m
    (a target read as degrees would have been 0.0044 m)."""
    from tipqp.build import build_runtime
    from tipqp.generate import pipeline
    from tipqp.scenario.run import run_compiled
    from tipqp.symbolic.model import load_symbolic_model

    sc_path = _scenario(
        tmp_path, f"q = {[0.0] * 4 + ARM_DEG + [0.15]!r}", f"target = {[0.0] * 4 + ARM_DEG + [0.25]!r}", duration=4.0
    )
    # without the stability term, which would trade part of the target for a lower mass centre
    text = sc_path.read_text().replace('kind = "reach_plane_x"', 'kind = "hold"')
    sc_path.write_text(text.replace('profile = "bell"', 'profile = "none"'))
    res = pipeline.generate(tmp_path / "planner.toml", tmp_path / "gen")
    lib = build_runtime(res.outdir, tmp_path / "build", "lift")
    cfg = load_planner_config(tmp_path / "planner.toml")
    sym = load_symbolic_model(cfg, tmp_path / "export")
    sc = load_scenario(sc_path, fk=sym.fk)
    status, log, cols = run_compiled(sc, lib)
    c = {k: i for i, k in enumerate(cols)}
    assert status == 0 and np.all(log[:, c["qp_status"]] == 0)
    lift = log[:, c["q_x1"]]
    assert lift[0] == 0.15  # the log's row 0 is the initial state, in metres
    assert abs(lift[-1] - 0.25) < 1e-6, lift[-1]
    # it moves at the URDF's 0.1 m/s scaled by beta = 0.9 (measured: 0.045 m in the first 20 steps)
    assert np.abs(log[:, c["qd_x1"]]).max() == pytest.approx(0.09, abs=1e-7)
    assert log[:, c["ee_pos_err_t"]].max() < 1e-3
