"""Input validation (issue 6, part 1): every user mistake ends in a TipqpError naming the file,
the field, what was expected and what was found; the CLI prints it on one line, exit 2."""

import re
import subprocess
import sys
import warnings

import numpy as np
import pytest

from tipqp.errors import TipqpError
from tipqp.model.planner_config import load_planner_config
from tipqp.model.polygon import check_csp
from tipqp.paths import repo_root
from tipqp.scenario.scenario import load_scenario

OMMS = repo_root() / "scenarios" / "omms"
FIG7 = repo_root() / "scenarios" / "fig7.toml"
URDF = (OMMS / "omms.urdf").read_text()
CONFIG = (OMMS / "planner.toml").read_text()
UP = np.array([0.0, 0.0, 1.0])


def _config(tmp_path, urdf_edit=None, config_edit=None):
    """A copy of the OMMS planner.toml (and, when edited, its URDF) in tmp_path."""
    text = CONFIG
    if config_edit:
        assert config_edit[0] in text
        text = text.replace(*config_edit)
    urdf = OMMS / "omms.urdf"
    if urdf_edit:
        u = URDF
        assert re.search(urdf_edit[0], u, flags=re.S), urdf_edit[0]
        u = re.sub(urdf_edit[0], urdf_edit[1], u, count=1, flags=re.S)
        urdf = tmp_path / "robot.urdf"
        urdf.write_text(u)
    p = tmp_path / "planner.toml"
    p.write_text(text.replace('urdf = "omms.urdf"', f'urdf = "{urdf}"'))
    return p


def _err(fn, *args, **kw) -> TipqpError:
    with pytest.raises(TipqpError) as info:
        fn(*args, **kw)
    return info.value


URDF_CASES = [
    ("not XML", (r"<robot", "<robot <<"), None, "a readable URDF"),
    (
        "limit not a number",
        (r'(<joint name="left_joint_2".*?<limit[^>]*?)lower="[^"]*"', r'\1lower="low"'),
        "joint left_joint_2 <limit lower>",
        "a number",
    ),
    (
        "NaN limit",
        (r'(<joint name="left_joint_2".*?<limit[^>]*?)upper="[^"]*"', r'\1upper="nan"'),
        "joint left_joint_2 <limit upper>",
        "not NaN",
    ),
    (
        "lower above upper",
        (r'(<joint name="left_joint_2".*?<limit[^>]*?)lower="[^"]*"', r'\1lower="3.5"'),
        "joint left_joint_2 <limit>",
        "lower <= upper",
    ),
    (
        "unknown joint type",
        (r'(<joint name="left_joint_2" type=)"revolute"', r'\1"hinge"'),
        "joint left_joint_2 type",
        "one of revolute",
    ),
    (
        "wheel joint not continuous",
        (r'(<joint name="wheel_2_joint" type=)"continuous"', r'\1"prismatic"'),
        "base.wheel_joints[1]",
        "a continuous joint",
    ),
]


@pytest.mark.parametrize("case,edit,field,expected", URDF_CASES, ids=[c[0] for c in URDF_CASES])
def test_bad_urdf(tmp_path, case, edit, field, expected):
    e = _err(load_planner_config, _config(tmp_path, urdf_edit=edit))
    assert e.field == field and expected in e.expected, str(e)
    assert e.file.endswith(("robot.urdf", "planner.toml"))


def test_wheel_joint_revolute_with_limits_is_not_a_wheel(tmp_path):
    edit = (r'<joint name="wheel_3_joint" type="continuous">', '<joint name="wheel_3_joint" type="revolute">')
    u = URDF.replace(*edit)
    u = re.sub(r'(<joint name="wheel_3_joint".*?<limit )', r'\1lower="-1" upper="1" ', u, count=1, flags=re.S)
    (tmp_path / "robot.urdf").write_text(u)
    p = tmp_path / "planner.toml"
    p.write_text(CONFIG.replace('urdf = "omms.urdf"', f'urdf = "{tmp_path / "robot.urdf"}"'))
    e = _err(load_planner_config, p)
    assert e.field == "base.wheel_joints[2]" and "range [-1, 1]" in str(e.found)


CONFIG_CASES = [
    (
        "load frame the URDF lacks",
        ('frame = "left_load"', 'frame = "left_cargo"'),
        "load[0].frame",
        "a link of omms.urdf",
    ),
    (
        "wheel angles vs wheel count",
        ("wheel_angles_deg = [0.0, 120.0, 240.0]", "wheel_angles_deg = [0.0, 120.0]"),
        "base.wheel_angles_deg",
        "3 numbers",
    ),
    (
        "wheels not first",
        (
            'wheel_joints = ["wheel_1_joint", "wheel_2_joint", "wheel_3_joint"]',
            'wheel_joints = ["wheel_2_joint", "wheel_1_joint", "wheel_3_joint"]',
        ),
        "joints.names",
        "the wheel joints first",
    ),
    ("infinite number", ("wheel_radius = 0.06", "wheel_radius = inf"), "base.wheel_radius", "a finite number"),
    ("missing key", ("sample_time = 0.025", ""), "control.sample_time", "this key to be present"),
    (
        "CSP collinear",
        (
            "csp = [[0.15, 0.0, -0.06], [-0.147, 0.2546, -0.06], [-0.147, -0.2546, -0.06]]\n\n[control]",
            "csp = [[0.15, 0.0, -0.06], [0.0, 0.0, -0.06], [-0.15, 0.0, -0.06]]\n\n[control]",
        ),
        "support.csp[1]",
        "strictly convex",
    ),
    (
        "CSP repeated vertex",
        (
            "csp = [[0.15, 0.0, -0.06], [-0.147, 0.2546, -0.06], [-0.147, -0.2546, -0.06]]\n\n[control]",
            "csp = [[0.15, 0.0, -0.06], [0.15, 0.0, -0.06], [-0.147, -0.2546, -0.06]]\n\n[control]",
        ),
        "support.csp[1]",
        "distinct consecutive vertices",
    ),
]


@pytest.mark.parametrize("case,edit,field,expected", CONFIG_CASES, ids=[c[0] for c in CONFIG_CASES])
def test_bad_planner_config(tmp_path, case, edit, field, expected):
    e = _err(load_planner_config, _config(tmp_path, config_edit=edit))
    assert e.field == field and expected in e.expected, str(e)


def test_csp_non_convex_and_clockwise_and_off_plane():
    square = [[0.2, 0.2, -0.06], [-0.2, 0.2, -0.06], [-0.2, -0.2, -0.06], [0.2, -0.2, -0.06]]
    check_csp(square, UP, "f", "csp")  # the valid one passes
    dart = [square[0], [0.0, 0.05, -0.06], square[1], square[2], square[3]]  # a reflex corner at (0, 0.05)
    assert "non-convex" in _err(check_csp, dart, UP, "f", "csp").found
    assert "clockwise" in _err(check_csp, square[::-1], UP, "f", "csp").found
    tilted = [v[:2] + [v[2] + 0.01 * k] for k, v in enumerate(square)]
    assert "off the plane" in _err(check_csp, tilted, UP, "f", "csp").found
    assert _err(check_csp, square[:2], UP, "f", "csp").expected == "at least 3 vertices [x, y, z]"
    assert _err(check_csp, [[0, 0], [1, 0, 0], [0, 1, 0]], UP, "f", "csp").field == "csp[0]"
    # a coordinate whose square overflows (the parser fuzz found 1e200 reaching numpy's norm) is
    # refused by name before any geometry is computed on it
    huge = [[1e200, 0.2, -0.06]] + square[1:]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy overflow warning on the way to the error
        e = _err(check_csp, huge, UP, "f", "csp")
    assert (e.field, e.expected, e.found) == ("csp[0][0]", "a number <= 1000.0", 1e200)


def _scenario(tmp_path, old, new):
    text = FIG7.read_text().replace('model = "omms/planner.toml"', f'model = "{OMMS / "planner.toml"}"')
    assert old in text, old
    p = tmp_path / "s.toml"
    p.write_text(text.replace(old, new))
    return p


Q0 = "q_deg = [0.0, 0.0, 0.0, 5.0, 0.0, 0.0, -90.0,"
SCENARIO_CASES = [
    ("NaN angle", Q0, "q_deg = [0.0, 0.0, 0.0, nan, 0.0, 0.0, -90.0,", "initial.q_deg[3]", "a finite number"),
    (
        "infinite gravity",
        "gravity = [0.0, 0.0, -9.81]",
        "gravity = [0.0, 0.0, -inf]",
        "initial.gravity[2]",
        "a finite number",
    ),
    ("NaN load rate", 'law = "none"', 'law = "ramp"\nrate = nan', "load.rate", "a finite number"),
    (
        "initial state outside the limits",
        Q0,
        "q_deg = [0.0, 0.0, 0.0, 89.0, 0.0, 0.0, -90.0,",
        "initial.q_deg[3]",
        "left_joint_1 within its scaled range",
    ),
    ("wrong vector length", Q0, "q_deg = [0.0, 0.0, 5.0, 0.0, 0.0, -90.0,", "initial.q_deg", "17 numbers"),
    ("unknown key", "tpc = true", "tpc = true\ntcp = false", "scenario.tcp", "a known key"),
    (
        "CSP clockwise",
        "csp = [[0.15, 0.0, -0.06], [-0.147, 0.2546, -0.06], [-0.147, -0.2546, -0.06]]",
        "csp = [[0.15, 0.0, -0.06], [-0.147, -0.2546, -0.06], [-0.147, 0.2546, -0.06]]",
        "support.csp",
        "counter-clockwise",
    ),
    (
        "CSP vertex count",
        "csp = [[0.15, 0.0, -0.06], [-0.147, 0.2546, -0.06], [-0.147, -0.2546, -0.06]]",
        "csp = [[0.2, 0.2, -0.06], [-0.2, 0.2, -0.06], [-0.2, -0.2, -0.06], [0.2, -0.2, -0.06]]",
        "support.csp",
        "3 vertices (the generated code's edge count)",
    ),
]


@pytest.mark.parametrize("case,old,new,field,expected", SCENARIO_CASES, ids=[c[0] for c in SCENARIO_CASES])
def test_bad_scenario(tmp_path, omms_sym, case, old, new, field, expected):
    e = _err(load_scenario, _scenario(tmp_path, old, new), fk=omms_sym.fk)
    assert e.field == field and expected in e.expected, str(e)
    assert e.file == str(tmp_path / "s.toml")


def test_cli_prints_one_line_and_exits_2_for_a_bad_config(tmp_path):
    p = _config(tmp_path, urdf_edit=(r'(<joint name="wheel_2_joint" type=)"continuous"', r'\1"prismatic"'))
    r = subprocess.run([sys.executable, "-m", "tipqp", "build", "--config", str(p)], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "base.wheel_joints[1]" in lines[0] and str(p) in lines[0], r.stderr


def test_self_intersecting_star_is_refused():
    """A pentagram turns left at every vertex but winds twice: not a convex polygon."""
    import numpy as np

    from tipqp.errors import TipqpError
    from tipqp.model.polygon import check_csp

    ang = np.radians(90 + 144 * np.arange(5))
    star = [[0.2 * np.cos(a), 0.2 * np.sin(a), -0.06] for a in ang]
    with pytest.raises(TipqpError, match="self-intersecting"):
        check_csp(star, np.array([0.0, 0.0, 1.0]), "f.toml", "support.csp")
