"""The URDF mass rules that follow physics and the URDF spec (model/urdf_inertials.py): massless
links, point masses and round-off are accepted, what no rigid body can be is refused, on tiny
URDFs written under tmp_path. The numbers are the ones found in example-robot-data 6.0.0."""

import numpy as np
import pinocchio as pin
import pytest

from tipqp.errors import TipqpError
from tipqp.model.mass_matrix import _mass_matrix, check_planned_mass_matrix
from tipqp.model.planner_config import load_planner_config
from tipqp.model.urdf_inertials import PSD_RTOL, SCALE_LENGTH, TRIANGLE_RTOL, check_urdf_inertials
from tipqp.model.urdf_limits import read_urdf_root
from tipqp.model.urdf_tree import read_urdf_tree
from tipqp.paths import repo_root

BASE = '<link name="base"><inertial><mass value="10"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'


def _inertial(mass, ixx, iyy, izz, ixy=0.0, ixz=0.0, iyz=0.0) -> str:
    return (
        f'<inertial><origin xyz="0.1 0 0"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial>'
    )


def _urdf(tmp_path, arm: str, tool: str = "", joint: str = "revolute"):
    """base -(joint)-> arm -(fixed)-> tool; arm and tool are the <link> bodies given."""
    text = (
        f'<robot name="tiny">{BASE}<link name="arm">{arm}</link><link name="tool">{tool}</link>'
        f'<joint name="j1" type="{joint}"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        '<joint name="j2" type="fixed"><parent link="arm"/><child link="tool"/><origin xyz="0.2 0 0"/></joint>'
        "</robot>"
    )
    p = tmp_path / "tiny.urdf"
    p.write_text(text)
    return p


def _check(p):
    return check_urdf_inertials(p, read_urdf_root(p))


def _refused(p) -> TipqpError:
    with pytest.raises(TipqpError) as info:
        _check(p)
    e = info.value
    assert e.file.endswith("tiny.urdf") and "\n" not in str(e), str(e)
    return e


def test_mass_zero_with_zero_inertia_is_a_massless_link(tmp_path):
    # tiago_dual's base_footprint and grasping frames: <mass value="0.0"/> and a zero inertia
    masses = _check(_urdf(tmp_path, _inertial(2.0, 0.01, 0.01, 0.01), tool=_inertial("0.0", 0, 0, 0)))
    assert masses == {"base": 10.0, "arm": 2.0, "tool": 0.0}


def test_mass_zero_with_an_inertia_is_refused(tmp_path):
    # bolt.urdf's feet: mass 0 with ixx 5.7e-7 (rotational inertia needs mass)
    e = _refused(_urdf(tmp_path, _inertial(2.0, 0.01, 0.01, 0.01), tool=_inertial(0, "0.00000057", 8.4e-7, 5.3e-7)))
    assert e.field == "link tool <inertial><inertia ixx>" and "mass 0" in e.expected and e.found == "0.00000057"


def test_massless_links_where_a_joint_moves_nothing_are_refused(tmp_path):
    # romeo.urdf's RHand moves only mass-0 links: that joint would have no inertia at all
    e = _refused(_urdf(tmp_path, _inertial(0, 0, 0, 0), tool=_inertial(0, 0, 0, 0)))
    assert e.field == "link arm <inertial>" and "moved by joint j1" in e.expected


def test_point_mass_is_accepted(tmp_path):
    # tiago_dual's tool links and wrist force-torque sensors: 0.1 kg with a zero inertia
    masses = _check(_urdf(tmp_path, _inertial(2.0, 0.01, 0.01, 0.01), tool=_inertial(0.1, 0, 0, 0)))
    assert masses["tool"] == 0.1
    # a point mass alone on the moving link: its mass is off the axis (origin x = 0.1 m), it moves
    assert _check(_urdf(tmp_path, _inertial(2.0, 0, 0, 0)))["arm"] == 2.0


def test_round_off_below_the_tolerance_is_accepted_and_beyond_it_refused(tmp_path):
    # a thin rod along x: moments (0, 1e-6, 1e-6); scale = trace = 2e-6, tolerance 1e-9 of it = 2e-15
    assert PSD_RTOL == 1e-9
    for ixx in ("-2e-22", "-1.9e-15"):  # -2e-22: the order of anymal's and go1's round-off
        assert _check(_urdf(tmp_path, _inertial(0.5, ixx, 1e-6, 1e-6)))["arm"] == 0.5
    e = _refused(_urdf(tmp_path, _inertial(0.5, "-2.1e-15", 1e-6, 1e-6)))
    assert e.field == "link arm <inertial><inertia>" and "semi-definite" in e.expected
    assert e.found.startswith("principal moments -2.1e-15, 1e-06, 1e-06")


def test_a_point_mass_with_round_off_is_judged_against_its_mass(tmp_path):
    # iCub's r_hip_2: 0.526 kg, ixx = iyy = -5.42101e-20 (2^-64: a computed zero), izz 0. Its own
    # trace is round-off, so the scale is m (1 mm)^2 = 5.26e-7 and the tolerance 5.26e-16.
    assert SCALE_LENGTH == 1e-3
    assert _check(_urdf(tmp_path, _inertial(0.526, -5.42101e-20, -5.42101e-20, 0)))["arm"] == 0.526
    e = _refused(_urdf(tmp_path, _inertial(0.526, -6e-16, -6e-16, 0)))
    assert "5.26e-07" in e.expected
    # tiago's antennas: 1 mg with moments -3.5e-8 .. 9.1e-8, far beyond round-off
    e = _refused(_urdf(tmp_path, _inertial(1e-6, 3.5e-8, 3.5e-8, 9.1e-8, ixy=5e-8)))
    assert e.field == "link arm <inertial><inertia>" and e.found.startswith("principal moments -1.5e-08")


def test_triangle_inequality_within_the_tolerance_is_accepted_and_beyond_it_refused(tmp_path):
    # moments (1, 1, 2 + d): a thin disc at d = 0; tolerance 1e-6 of the trace (4)
    assert TRIANGLE_RTOL == 1e-6
    assert _check(_urdf(tmp_path, _inertial(3.0, 1, 1, "2.0000039")))["arm"] == 3.0
    e = _refused(_urdf(tmp_path, _inertial(3.0, 1, 1, "2.0000041")))
    assert e.field == "link arm <inertial><inertia>" and "I1 + I2 >= I3" in e.expected
    assert e.found == "principal moments 1, 1, 2 kg m^2"
    # pr2's sensor_mount_link: 0.001, 0.001, 0.01 (all of it about one axis: no body)
    e = _refused(_urdf(tmp_path, _inertial(0.05, 0.001, 0.001, 0.01)))
    assert "triangle" in e.expected and e.found == "principal moments 0.001, 0.001, 0.01 kg m^2"


# ---- the planned joints' mass matrix (model/mass_matrix.py): moving some mass is not enough ----


def _chain(tmp_path, mid: str, end: str, axis2: str = "0 0 1"):
    """base -(j1, z)-> mid -(j2)-> end: two revolute joints, end's body given."""
    text = (
        f'<robot name="tiny">{BASE}<link name="mid">{mid}</link><link name="end">{end}</link>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="mid"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        f'<joint name="j2" type="revolute"><parent link="mid"/><child link="end"/><origin xyz="0 0 0.3"/>'
        f'<axis xyz="{axis2}"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    p = tmp_path / "tiny.urdf"
    p.write_text(text)
    root = read_urdf_root(p)
    _check(p)  # the URDF's own rules pass: it is the planned motion that has no inertia
    return root, read_urdf_tree(p, root)


def _mm_refused(tmp_path, root, tree, planned) -> TipqpError:
    with pytest.raises(TipqpError) as info:
        check_planned_mass_matrix(tmp_path / "planner.toml", root, tree, planned, {})
    assert info.value.field == "joints.names" and "\n" not in str(info.value)
    return info.value


def test_a_joint_turning_point_masses_on_its_axis_is_refused(tmp_path):
    def point(xyz):
        return f'<inertial><origin xyz="{xyz}"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>'

    # both point masses on j1's z axis (end's frame is 0.3 m up it): j1 turns 2 kg and has no inertia
    root, tree = _chain(tmp_path, point("0 0 0.2"), point("0 0 0.2"))
    e = _mm_refused(tmp_path, root, tree, ["j1", "j2"])
    assert e.found.startswith("j1 moves 2 kg but 0 kg m^2 along its motion (point masses on its axis)"), e.found
    # end's mass 0.1 m off the common z axis of j1 and j2: each has 0.01 kg m^2, but both move it the
    # same way (M = 0.01 [[1, 1], [1, 1]]); planning one of them (the other locked) is fine
    root, tree = _chain(tmp_path, point("0 0 0.2"), point("0.1 0 0.2"))
    e = _mm_refused(tmp_path, root, tree, ["j1", "j2"])
    assert "move the same masses the same way" in e.found and {"j1", "j2"} <= set(e.found.split()[:3]), e.found
    assert abs(float(e.found.rsplit(" ", 1)[1].rstrip(")"))) < 1e-12, e.found
    check_planned_mass_matrix(tmp_path / "planner.toml", root, tree, ["j1"], {})
    # j2 about x, end's mass 0.1 m along x from it: on j2's axis (j1 turns it, 0.1 m off z)
    root, tree = _chain(tmp_path, point("0 0 0.2"), point("0.1 0 0"), axis2="1 0 0")
    e = _mm_refused(tmp_path, root, tree, ["j1", "j2"])
    assert e.found.startswith("j2 moves 1 kg but 0 kg m^2"), e.found
    # off both axes, moved in different directions (-0.1, 0.1, 0) and (0, -0.2, 0.1) per rad/s: definite
    root, tree = _chain(tmp_path, point("0 0 0.2"), point("0.1 0.1 0.2"), axis2="1 0 0")
    check_planned_mass_matrix(tmp_path / "planner.toml", root, tree, ["j1", "j2"], {})


def test_the_mass_matrix_is_pinocchios_on_the_shipped_robots():
    rng = np.random.default_rng(3)
    for robot in ("omms", "mecanum6"):
        cfg = load_planner_config(repo_root() / "scenarios" / robot / "planner.toml")
        root = read_urdf_root(cfg.urdf)
        tree = read_urdf_tree(cfg.urdf, root)
        planned = [n for n in cfg.joints if n in tree.joints]
        values = dict(cfg.locked) | {n: float(rng.uniform(-1, 1)) for n in planned}
        M, _ = _mass_matrix(root, tree, planned, values)
        model = pin.buildModelFromUrdf(str(cfg.urdf))
        q = pin.neutral(model)
        for n, v in values.items():
            jm = model.joints[model.getJointId(n)]
            q[jm.idx_q : jm.idx_q + jm.nq] = [v] if jm.nq == 1 else [np.cos(v), np.sin(v)]
        Mp = pin.crba(model, model.createData(), q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        idx = [model.joints[model.getJointId(n)].idx_v for n in planned]
        assert np.abs(M - Mp[np.ix_(idx, idx)]).max() < 1e-12 * np.abs(Mp).max(), robot


def test_the_config_refuses_a_planned_joint_that_turns_a_point_mass_on_its_axis(tmp_path):
    omms = repo_root() / "scenarios" / "omms"
    urdf = (omms / "omms.urdf").read_text()
    block = urdf[
        urdf.index('<link name="left_link_7">') : urdf.index("</link>", urdf.index('<link name="left_link_7">'))
    ]
    point = block.replace(
        '<origin xyz="0.09769712372542172 0.0005032857274593072 0.11446414628171109"', '<origin xyz="0 0.05 0"'
    )
    point = point.replace(
        'ixx="0.0013" ixy="0.0" ixz="0.0" iyy="0.0013" iyz="0.0" izz="0.0019"',
        'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"',
    )
    assert point != block
    (tmp_path / "robot.urdf").write_text(urdf.replace(block, point))
    cfg = tmp_path / "planner.toml"
    cfg.write_text((omms / "planner.toml").read_text().replace('urdf = "omms.urdf"', 'urdf = "robot.urdf"'))
    with pytest.raises(TipqpError) as info:
        load_planner_config(cfg)
    e = info.value
    assert e.file == str(cfg) and e.field == "joints.names", str(e)
    assert e.found.startswith("left_joint_7 moves 0.768 kg but"), str(e)
