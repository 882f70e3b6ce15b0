"""Issue 12, item 2: the URDF's masses and inertias are checked like the config, before
urdfdom can silently drop an <inertial> (one TipqpError line naming link and attribute)."""

import os
import re
import subprocess
import sys

import pytest

from tipqp.errors import TipqpError
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root

OMMS = repo_root() / "scenarios" / "omms"
URDF = (OMMS / "omms.urdf").read_text()
CONFIG = (OMMS / "planner.toml").read_text()
TRUNK_MASS = r'(<link name="trunk">.*?)<mass value="60.0"/>'
TRUNK_INERTIA = r'(<link name="trunk">.*?)<inertia [^>]*/>'


def _write(tmp_path, pattern=None, repl=None, urdf_text=None):
    u = urdf_text if urdf_text is not None else URDF
    if pattern:
        assert re.search(pattern, u, flags=re.S), pattern
        u = re.sub(pattern, repl, u, count=1, flags=re.S)
    (tmp_path / "robot.urdf").write_text(u)
    p = tmp_path / "planner.toml"
    p.write_text(CONFIG.replace('urdf = "omms.urdf"', 'urdf = "robot.urdf"'))
    return p


def _err(p) -> TipqpError:
    with pytest.raises(TipqpError) as info:
        load_planner_config(p)
    return info.value


def _inertia(ixx, iyy, izz, ixy=0.0):
    return rf'\1<inertia ixx="{ixx}" ixy="{ixy}" ixz="0.0" iyy="{iyy}" iyz="0.0" izz="{izz}"/>'


CASES = [
    # (id, pattern, replacement, field, words of `expected`)
    ("mass abc", TRUNK_MASS, r'\1<mass value="abc"/>', "link trunk <inertial><mass value>", "a finite number"),
    ("mass nan", TRUNK_MASS, r'\1<mass value="nan"/>', "link trunk <inertial><mass value>", "a finite number"),
    ("mass inf", TRUNK_MASS, r'\1<mass value="inf"/>', "link trunk <inertial><mass value>", "a finite number"),
    (
        "mass with underscore",
        TRUNK_MASS,
        r'\1<mass value="6_0"/>',
        "link trunk <inertial><mass value>",
        "a finite number",
    ),
    ("mass missing attribute", TRUNK_MASS, r"\1<mass/>", "link trunk <inertial><mass value>", "a finite number"),
    # mass 0 is a massless link (URDF allows it), but the trunk's inertia stays: no body has one without mass
    ("mass 0", TRUNK_MASS, r'\1<mass value="0"/>', "link trunk <inertial><inertia ixx>", "0 on a link of mass 0"),
    ("mass -60", TRUNK_MASS, r'\1<mass value="-60"/>', "link trunk <inertial><mass value>", "a mass >= 0"),
    ("mass 1e308", TRUNK_MASS, r'\1<mass value="1e308"/>', "link trunk <inertial><mass value>", "<= 1e+06 kg"),
    ("no mass element", TRUNK_MASS, r"\1", "link trunk <inertial><mass>", "exactly one <mass>"),
    (
        "two mass elements",
        TRUNK_MASS,
        r'\1<mass value="60.0"/><mass value="1"/>',
        "link trunk <inertial><mass>",
        "exactly one",
    ),
    ("ixx -8.55", TRUNK_INERTIA, _inertia(-8.55, 8.55, 2.7), "link trunk <inertial><inertia>", "semi-definite"),
    (
        "inertia indefinite off-diagonal",
        TRUNK_INERTIA,
        _inertia(1.0, 1.0, 1.0, ixy=2.0),
        "link trunk <inertial><inertia>",
        "semi-definite",
    ),
    ("triangle inequality", TRUNK_INERTIA, _inertia(1.0, 1.0, 2.5), "link trunk <inertial><inertia>", "triangle"),
    ("inertia 1e308", TRUNK_INERTIA, _inertia(1e308, 1e308, 1e308), "link trunk <inertial><inertia ixx>", "<= 1e+06"),
    ("inertia nan", TRUNK_INERTIA, _inertia("nan", 8.55, 2.7), "link trunk <inertial><inertia ixx>", "a finite number"),
    (
        "inertia attribute missing",
        r'(<link name="trunk">.*?<inertia [^>]*?) iyz="0.0"',
        r"\1",
        "link trunk <inertial><inertia iyz>",
        "a finite number",
    ),
    (
        "origin xyz two numbers",
        r'(<link name="trunk">.*?)<origin xyz="0.0 0.0 0.6"',
        r'\1<origin xyz="0.0 0.6"',
        "link trunk <inertial><origin xyz>",
        "three finite numbers",
    ),
    (
        "origin rpy nan",
        r'(<link name="trunk">.*?<origin xyz="0.0 0.0 0.6") rpy="0.0 0.0 0.0"',
        r'\1 rpy="nan 0 0"',
        "link trunk <inertial><origin rpy>",
        "a finite number",
    ),
    (
        "origin far away",
        r'(<link name="trunk">.*?)<origin xyz="0.0 0.0 0.6"',
        r'\1<origin xyz="0.0 0.0 1e9"',
        "link trunk <inertial><origin xyz>",
        "within 1000 m",
    ),
    (
        "two inertials",
        r'(<link name="trunk">\s*)(<inertial>.*?</inertial>)',
        r"\1\2\2",
        "link trunk <inertial>",
        "at most one",
    ),
    (
        "trunk inertial deleted",
        r'(<link name="trunk">\s*)<inertial>.*?</inertial>',
        r"\1",
        "link trunk <inertial>",
        "mass on the root body",
    ),
    (
        "arm link 7 inertial deleted",
        r'(<link name="left_link_7">\s*)<inertial>.*?</inertial>',
        r"\1",
        "link left_link_7 <inertial>",
        "moved by joint left_joint_7",
    ),
    ("duplicate link", r'(<link name="left_ee"/>)', r'\1<link name="left_ee"/>', "link left_ee", "distinct link names"),
    (
        "joint child unknown",
        r'(<joint name="left_ee_joint".*?<child link=)"left_ee"',
        r'\1"nowhere"',
        "joint left_ee_joint <child link>",
        "one link of this URDF",
    ),
]


@pytest.mark.parametrize("case,pattern,repl,field,expected", CASES, ids=[c[0] for c in CASES])
def test_bad_inertial_is_refused_naming_link_and_attribute(tmp_path, case, pattern, repl, field, expected):
    e = _err(_write(tmp_path, pattern, repl))
    assert e.field == field and expected in e.expected, str(e)
    assert e.file.endswith("robot.urdf") and "\n" not in str(e)


def test_shipped_robots_and_massless_frames_pass(tmp_path):
    # left_ee/left_load/right_* and the arm mounts have no <inertial>: massless frames by design.
    assert not re.search(r'<link name="left_ee">', URDF) and '<link name="left_ee"/>' in URDF
    for robot in ("omms", "mecanum6"):
        load_planner_config(repo_root() / "scenarios" / robot / "planner.toml")
    # A thin disc has I_z = I_x + I_y exactly: on the triangle's edge, accepted.
    disc = r'(<link name="wheel_1">.*?)<inertia [^>]*/>'
    load_planner_config(_write(tmp_path, disc, _inertia(0.1, 0.2, 0.30000000000000004)))
    # A zero inertia with a mass is a point mass (positive semi-definite): the trunk as one still loads.
    assert load_planner_config(_write(tmp_path, TRUNK_INERTIA, _inertia(0, 0, 0))).robot == "omms"


def test_urdf_symlink_loop_and_unreadable_xml_are_one_line(tmp_path):
    p = _write(tmp_path)
    loop_a, loop_b = tmp_path / "loop_a.urdf", tmp_path / "loop_b.urdf"
    os.symlink(loop_b, loop_a)
    os.symlink(loop_a, loop_b)
    p.write_text(CONFIG.replace('urdf = "omms.urdf"', 'urdf = "loop_a.urdf"'))
    e = _err(p)
    assert e.field == "robot.urdf" and "loop_a.urdf" in str(e) and "\n" not in str(e)
    loop_cfg = tmp_path / "loop.toml"
    os.symlink(loop_cfg, loop_cfg)
    assert "\n" not in str(_err(loop_cfg))
    for text in ("<robot name='x'><link name='a'>", "", "<?xml version='1.0' encoding='no-such-codec'?><robot/>"):
        e = _err(_write(tmp_path, urdf_text=text))
        assert e.expected == "a readable URDF (XML)" and "\n" not in str(e), str(e)


def test_cli_refuses_a_bad_mass_with_one_line_and_exit_2(tmp_path):
    p = _write(tmp_path, TRUNK_MASS, r'\1<mass value="abc"/>')
    r = subprocess.run(
        [sys.executable, "-m", "tipqp", "generate", "--config", str(p), "--out", str(tmp_path / "gen")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip() == (
        f"tipqp: error: {tmp_path / 'robot.urdf'}: field 'link trunk <inertial><mass value>': "
        "expected a finite number, found 'abc'"
    )
    assert not (tmp_path / "gen").exists()
