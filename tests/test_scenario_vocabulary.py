"""Issue 15 item 7, the scenario vocabulary: per end-effector waypoints (poses, offsets in world or
start axes, holds) joined by the quintic, CSV trajectories, and per load frame load laws. Every
expectation here is computed from the scenario's numbers and the forward kinematics, not from
tipqp.scenario.tasks or loads."""

import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tipqp.errors import TipqpError
from tipqp.paths import repo_root
from tipqp.scenario.frames import rz
from tipqp.scenario.run import run_compiled
from tipqp.scenario.scenario import load_scenario

SCEN = repo_root() / "scenarios"
HANDS = SCEN / "hands_waypoints.toml"
DT = 0.025
Q0_DEG = [0.0, 0.0, 0.0, 5.0, 0.0, 0.0, -90.0, 0.0, 0.0, -45.0, -5.0, 0.0, 0.0, 90.0, 0.0, 0.0, 45.0]


def _rz_deg(a):
    return Rotation.from_euler("z", a, degrees=True).as_matrix()


def _rot_err(Ra, Rb):
    return np.linalg.norm(Rotation.from_matrix(Ra @ Rb.T).as_rotvec())


def _omms_scenario(tmp_path, task: str, load: str = '[load]\nlaw = "none"\n', model=None, duration=8.0):
    model = model or SCEN / "omms" / "planner.toml"
    text = f"""[scenario]
model = "{model}"
duration = {duration}
tpc = true

[initial]
q_deg = {Q0_DEG}

[lambda]
profile = "none"

{load}
{task}
"""
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def _refused(path, sym):
    with pytest.raises(TipqpError) as e:
        load_scenario(path, fk=sym.fk)
    assert "\n" not in str(e.value).split("\n  hint")[0]
    return e.value


@pytest.fixture(scope="module")
def hands(omms_sym):
    sc = load_scenario(HANDS, fk=omms_sym.fk)
    p0, R0 = omms_sym.fk(np.radians(Q0_DEG))  # base at the world origin: C is the world
    return sc, p0, R0


def _last_waypoints(p0, R0):
    """The hands' last waypoints in hands_waypoints.toml, from its numbers."""
    left = (p0[0] + [0.30, 0.0, -0.08], _rz_deg(10.0) @ R0[0])
    right = (p0[1] + R0[1] @ [0.05, 0.0, 0.0], R0[1] @ _rz_deg(-10.0))
    return left, right


def test_waypoints_are_reached_at_their_times(hands):
    sc, p0, R0 = hands
    (pl, Rl), (pr, Rr) = _last_waypoints(p0, R0)
    assert sc.ee_ref_p.shape == (321, 2, 3) and sc.ee_ref_R.shape == (321, 2, 3, 3)
    # left: forward and down at t = 3 s, held until 4.5 s, then further and turned by 7 s
    down = p0[0] + [0.25, 0.0, -0.08]
    for k in (120, 150, 180):
        assert np.abs(sc.ee_ref_p[k, 0] - down).max() < 1e-12
        assert np.abs(sc.ee_ref_R[k, 0] - R0[0]).max() < 1e-12
    assert np.abs(sc.ee_ref_p[280:, 0] - pl).max() < 1e-12
    assert max(_rot_err(R, Rl) for R in sc.ee_ref_R[280:, 0]) < 1e-12
    # right: a world position at t = 3 s, then start + 5 cm along its start x axis, turned, by 6 s
    assert np.abs(sc.ee_ref_p[120, 1] - [0.55, -0.13, 0.50]).max() < 1e-12
    assert np.abs(sc.ee_ref_R[120, 1] - R0[1]).max() < 1e-12
    assert np.abs(sc.ee_ref_p[240:, 1] - pr).max() < 1e-12
    assert max(_rot_err(R, Rr) for R in sc.ee_ref_R[240:, 1]) < 1e-12
    # the start pose at t = 0
    assert np.abs(sc.ee_ref_p[0] - p0).max() < 1e-12


def test_the_quintic_joins_the_waypoints(hands):
    sc, p0, R0 = hands
    # half-way in time is half-way along the path (s(1/2) = 1/2), also for the turn
    assert np.abs(sc.ee_ref_p[60, 0] - (p0[0] + 0.5 * np.array([0.25, 0.0, -0.08]))).max() < 1e-12
    assert _rot_err(sc.ee_ref_R[180, 1], R0[1] @ _rz_deg(-5.0)) < 1e-12
    # s(1/4) = 10/64 - 15/256 + 6/1024
    s = 10 / 64 - 15 / 256 + 6 / 1024
    assert np.abs(sc.ee_ref_p[30, 0] - (p0[0] + s * np.array([0.25, 0.0, -0.08]))).max() < 1e-12
    # zero velocity at each waypoint (central difference; the peak speed of the first segment is
    # 1.875 |offset| / 3 s = 0.165 m/s)
    v = np.linalg.norm(np.diff(sc.ee_ref_p, axis=0), axis=2) / DT
    assert v[:, 0].max() > 0.16
    for k, e in ((120, 0), (180, 0), (280, 0), (120, 1), (240, 1)):
        assert (v[k - 1, e] + v[k, e]) / 2 < 2e-4, (k, e)
    # held between 3 and 4.5 s
    assert np.all(sc.ee_ref_p[120:181, 0] == sc.ee_ref_p[120, 0])


def test_load_laws_per_frame(hands):
    sc, _, _ = hands
    t = np.arange(320) * DT
    assert sc.load.shape == (320, 2)
    np.testing.assert_array_equal(sc.load[:, 0], np.where(t >= 2.0 - 1e-12, 40.0, 0.0))
    assert sc.load[79, 0] == 0.0 and sc.load[80, 0] == 40.0
    np.testing.assert_array_equal(sc.load[:, 1], 15.0)


def test_compiled_run_ends_with_the_hands_at_their_targets(hands, omms_sym, omms_runtime_lib):
    """Per-hand targets and a step load through the compiled planner with the TPC. Measured: the last
    step ends 0.7 um (left) and 1.7 um (right) from the last waypoints, 1.7e-6 and 2.4e-6 rad."""
    sc, p0, R0 = hands
    status, log, cols = run_compiled(sc, omms_runtime_lib, no_timing=True)
    c = {n: i for i, n in enumerate(cols)}
    assert status == 0 and len(log) == 320
    assert np.all(log[:, c["qp_status"]] == 0)
    assert log[:, [c["u_1"], c["u_2"], c["u_3"]]].max() <= 1e-6
    q = log[-1, [c[f"q_{s}"] for s in sc.cfg.suffixes]]
    p_C, R_C = omms_sym.fk(q)
    Rz = rz(log[-1, c["base_yaw"]])
    p_W = np.array([log[-1, c["base_x"]], log[-1, c["base_y"]], 0.0]) + p_C @ Rz.T
    R_W = np.einsum("ij,ejk->eik", Rz, R_C)
    for e, (p, R) in enumerate(_last_waypoints(p0, R0)):
        assert np.linalg.norm(p_W[e] - p) < 1e-5, e
        assert _rot_err(R_W[e], R) < 1e-5, e
    # the base carried the hands: it moved forward (the arms alone would have met joint 1's limits)
    assert log[-1, c["base_x"]] > 0.1


def test_csv_trajectory_is_reproduced_at_its_sample_times(mecanum6_sym):
    sc = load_scenario(SCEN / "mecanum6_csv.toml", fk=mecanum6_sym.fk)
    rows = np.loadtxt(SCEN / "trajectories" / "mecanum6_sway.csv", delimiter=",", comments="#", skiprows=3)
    q0 = np.radians([0.0, 0.0, 0.0, 0.0, 0.0, 60.0, -110.0, -40.0, 0.0, 0.0])
    p0, R0 = mecanum6_sym.fk(q0)
    for t, dx, dy, dz in rows:
        k = int(round(t / DT))
        assert np.abs(sc.ee_ref_p[k, 0] - (p0[0] + [dx, dy, dz])).max() < 1e-12, t
    assert np.abs(sc.ee_ref_p[240:, 0] - (p0[0] + rows[-1, 1:])).max() < 1e-12  # held after the last row
    assert np.abs(sc.ee_ref_R[:, 0] - R0[0]).max() < 1e-12  # no angle columns: the start orientation
    # continuous velocity: the largest change per step is that of the sampled cosines (about 0.0016 m/s);
    # straight lines between the rows would change it by about 0.01 m/s at every row
    dv = np.abs(np.diff(np.diff(sc.ee_ref_p[:, 0], axis=0), axis=0)).max() / DT
    assert dv < 0.003
    t = np.arange(281) * DT
    np.testing.assert_allclose(sc.load[:, 0], np.interp(t[:280], [0.0, 2.0], [0.0, 30.0]), rtol=0, atol=1e-12)


def test_csv_poses_with_angles_and_a_late_first_row(tmp_path, omms_sym):
    """World positions with roll/pitch/yaw, the first row after t = 0: the reference starts at the
    start pose, passes through each row, and turns as the rows say."""
    rows = [(1.0, 0.35, 0.10, 0.55, 0.0, -40.0, -20.0), (2.0, 0.40, 0.12, 0.50, 5.0, -35.0, -10.0)]
    (tmp_path / "left.csv").write_text(
        "t, x, y, z, roll_deg, pitch_deg, yaw_deg\n" + "".join(",".join(map(str, r)) + "\n" for r in rows)
    )
    path = _omms_scenario(tmp_path, '[task]\nkind = "waypoints"\n[task.ee.left_ee]\ncsv = "left.csv"\n', duration=3.0)
    sc = load_scenario(path, fk=omms_sym.fk)
    p0, R0 = omms_sym.fk(np.radians(Q0_DEG))
    assert np.abs(sc.ee_ref_p[0, 0] - p0[0]).max() < 1e-12 and _rot_err(sc.ee_ref_R[0, 0], R0[0]) < 1e-12
    for t, x, y, z, *rpy in rows:
        k = int(round(t / DT))
        assert np.abs(sc.ee_ref_p[k, 0] - [x, y, z]).max() < 1e-12
        assert _rot_err(sc.ee_ref_R[k, 0], Rotation.from_euler("xyz", rpy, degrees=True).as_matrix()) < 1e-12
    assert np.abs(sc.ee_ref_p[:, 1] - p0[1]).max() < 1e-12  # the right hand, not given, holds


@pytest.mark.parametrize(
    "csv,where,expected",
    [
        ("t,dx,dy,dz\n0.5,0.1,0.0,0.0\n1.0,0.2,abc,0.0\n", "row 2 (line 3), column 'dy'", "a number"),
        ("t,dx,dy,dz\n0.5,0.1,0.0,0.0\n0.5,0.2,0.0,0.0\n", "row 2 (line 3), column 't'", "greater than the previous"),
        ("# a comment\nt,dx,dy,dz\n\n1.0,0.1,inf,0.0\n", "row 1 (line 4), column 'dy'", "a finite number"),
        ("t,dx,dy\n1.0,0.1,0.0\n", "header", "t, x, y, z"),
        ("t,dx,dy,dz,speed\n1.0,0.1,0.0,0.0,3\n", "header, column 5", "one of"),
        ("t,dx,dy,dz\n1.0,0.1,0.0\n", "row 1 (line 2)", "4 cells"),
        ("t,dx,dy,dz\n1.0,0.1,0.0,0\n2.0,0.1,0.0,1e7\n", "row 2 (line 3), column 'dz'", "within +-1e+06 m"),
        ("t,dx,dy,dz,yaw_deg\n1.0,0.1,0.0,0.0,3\n", "header", "all of roll_deg, pitch_deg, yaw_deg"),
        (
            "t,dx,dy,dz,roll_deg,pitch_deg,yaw_deg\n1.0,0,0,0,0,0,10\n2.0,0,0,0,0,0,175\n",
            "row 2 (line 3), columns roll_deg",
            "within 170 deg",
        ),
    ],
)
def test_a_bad_csv_names_its_file_row_and_column(tmp_path, omms_sym, csv, where, expected):
    (tmp_path / "bad.csv").write_text(csv)
    path = _omms_scenario(tmp_path, '[task]\nkind = "waypoints"\n[task.ee.left_ee]\ncsv = "bad.csv"\n')
    e = _refused(path, omms_sym)
    assert e.file == str(tmp_path / "bad.csv") and where in e.field and expected in e.expected, str(e)


WP = '[task]\nkind = "waypoints"\n[task.ee.left_ee]\nwaypoints = [{}]\n'


@pytest.mark.parametrize(
    "task,field,expected",
    [
        (
            WP.format("{ t = 1.0, offset = [0.1, 0.0, 0.0] }").replace("left_ee", "left_hand"),
            "task.ee.left_hand",
            "left_ee, right_ee",
        ),
        (
            WP.format("{ t = 2.0, hold = true }, { t = 1.0, hold = true }"),
            "waypoints[1].t",
            "greater than the previous",
        ),
        (WP.format("{ t = 9.0, hold = true }"), "waypoints[0].t", "within scenario.duration"),
        (
            WP.format("{ t = 1.0, offset = [0.1, 0.0, 0.0], position = [0.3, 0.1, 0.5] }"),
            "waypoints[0]",
            "exactly one of",
        ),
        (WP.format("{ t = 1.0 }"), "waypoints[0]", "exactly one of"),
        (WP.format("{ t = 1.0, hold = false }"), "waypoints[0].hold", "true"),
        (
            WP.format("{ t = 1.0, position = [0.3, 0.1, 0.5], axes = 'start' }"),
            "waypoints[0].axes",
            "only with `offset`",
        ),
        (WP.format("{ t = 1.0, offset = [0.1, 0.0] }"), "waypoints[0].offset", "3 numbers"),
        (WP.format("{ t = 1.0, position = [0.1, 1e300, 0.0] }"), "waypoints[0].position[1]", "<= 1000000.0"),
        (WP.format("{ t = 1.0, offset = [0.1, 0.0, 0.0], axes = 'tool' }"), "waypoints[0].axes", "'world', 'start'"),
        (WP.format("{ t = 1.0, hold = true }") + "csv = 'x.csv'\n", "task.ee.left_ee", "either `waypoints` or `csv`"),
        ('[task]\nkind = "waypoints"\ntarget_x = 1.0\n', "task.target_x", "no such key with kind 'waypoints'"),
        (
            WP.format("{ t = 1.0, hold = true }").replace("waypoints", "hold", 1),
            "task.ee",
            "only with kind = 'waypoints'",
        ),
        ('[task]\nkind = "waypoints"\n[task.ee.left_ee]\ncsv = "none.csv"\n', "task.ee.left_ee.csv", "a CSV file"),
    ],
)
def test_a_bad_waypoint_is_one_error_line(tmp_path, omms_sym, task, field, expected):
    e = _refused(_omms_scenario(tmp_path, task), omms_sym)
    assert e.file == str(tmp_path / "s.toml") and field in e.field and expected in e.expected, str(e)


def test_a_position_task_takes_no_orientation(tmp_path, omms_sym):
    """An end-effector with task = "position" refuses rpy_deg (its orientation is not planned)."""
    cfg = (SCEN / "omms" / "planner.toml").read_text()
    cfg = cfg.replace('urdf = "omms.urdf"', f'urdf = "{SCEN / "omms" / "omms.urdf"}"')
    cfg = re.sub(r'(frame = "left_ee"\nsuffix = "l"\ntask = )"pose"', r'\1"position"', cfg)
    assert 'task = "position"' in cfg
    (tmp_path / "planner.toml").write_text(cfg)
    task = WP.format("{ t = 1.0, offset = [0.1, 0.0, 0.0], rpy_deg = [0.0, 0.0, 5.0] }")
    e = _refused(_omms_scenario(tmp_path, task, model=tmp_path / "planner.toml"), omms_sym)
    assert e.field.endswith("waypoints[0].rpy_deg") and "position task" in e.expected, str(e)
    ok = _omms_scenario(tmp_path, WP.format("{ t = 1.0, offset = [0.1, 0.0, 0.0] }"), model=tmp_path / "planner.toml")
    assert load_scenario(ok, fk=omms_sym.fk).ee_ref_p.shape == (321, 2, 3)


HOLD = '[task]\nkind = "hold"\n'


def test_a_load_table_by_its_numbers(tmp_path, omms_sym):
    """Linear between the samples, the first value before them, the last after."""
    load = '[load]\nlaw = "table"\ntimes = [1.0, 3.0, 4.0]\nvalues = [10.0, 50.0, 0.0]\n'
    sc = load_scenario(_omms_scenario(tmp_path, HOLD, load), fk=omms_sym.fk)
    for k, v in ((0, 10.0), (40, 10.0), (80, 30.0), (120, 50.0), (140, 25.0), (160, 0.0), (319, 0.0)):
        assert abs(sc.load[k, 0] - v) < 1e-12 and abs(sc.load[k, 1] - v) < 1e-12, k


@pytest.mark.parametrize(
    "load,left,right",
    [
        ('[load]\nlaw = "constant"\nvalue = 25.0\n', lambda t: 25.0 + 0 * t, lambda t: 25.0 + 0 * t),
        ('[load]\nlaw = "ramp"\nrate = 10.0\ninitial = 5.0\n', lambda t: 5.0 + 10.0 * t, lambda t: 5.0 + 10.0 * t),
        (
            '[load]\nlaw = "step"\ntime = 1.5\nvalue = 30.0\ninitial = 2.0\n',
            lambda t: np.where(np.arange(len(t)) >= 60, 30.0, 2.0),
            lambda t: np.where(np.arange(len(t)) >= 60, 30.0, 2.0),
        ),
        (
            '[load]\nlaw = "table"\ntimes = [1.0, 3.0, 4.0]\nvalues = [10.0, 50.0, 0.0]\n',
            lambda t: np.interp(t, [1.0, 3.0, 4.0], [10.0, 50.0, 0.0]),
            lambda t: np.interp(t, [1.0, 3.0, 4.0], [10.0, 50.0, 0.0]),
        ),
        (
            '[load]\nlaw = "constant"\nvalue = 7.0\n[load.frame.right_load]\nlaw = "ramp"\nrate = -2.0\n',
            lambda t: 7.0 + 0 * t,
            lambda t: -2.0 * t,
        ),
        (
            '[load.frame.left_load]\nlaw = "table"\ncsv = "load.csv"\ncolumn = "left"\n',
            lambda t: np.interp(t, [0.0, 2.0, 6.0], [0.0, 20.0, 20.0]),
            lambda t: 0 * t,
        ),
    ],
    ids=["constant", "ramp", "step", "table", "per_frame_and_default", "csv_column"],
)
def test_load_laws_at_the_step_times(tmp_path, omms_sym, load, left, right):
    (tmp_path / "load.csv").write_text("t,left,right\n0,0,5\n2,20,5\n6,20,5\n")
    sc = load_scenario(_omms_scenario(tmp_path, HOLD, load), fk=omms_sym.fk)
    t = np.arange(320) * DT
    assert sc.load.shape == (320, 2)
    np.testing.assert_allclose(sc.load[:, 0], left(t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(sc.load[:, 1], right(t), rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "load,field,expected",
    [
        ('[load]\nlaw = "step"\nvalue = 3.0\nrate = 1.0\n', "load.rate", "only the keys of law 'step'"),
        ('[load]\nlaw = "constant"\n', "load.value", "this key to be present"),
        ('[load.frame.left_hand]\nlaw = "none"\n', "load.frame.left_hand", "left_load, right_load"),
        ("[load.frame.left_load]\nvalue = 3.0\n", "load.frame.left_load.law", "this key to be present"),
        ('[load]\nlaw = "table"\ntimes = [0.0, 1.0]\nvalues = [1.0]\n', "load.values", "2 numbers"),
        ('[load]\nlaw = "table"\ntimes = [1.0, 1.0]\nvalues = [1.0, 2.0]\n', "load.times[1]", "greater than"),
        ('[load]\nlaw = "table"\n', "load", "either `times` and `values` or `csv`"),
        ('[load]\nlaw = "table"\ncsv = "load.csv"\n', "header", "a column 'value'"),
        ('[load]\nlaw = "pulse"\n', "load.law", "one of"),
    ],
)
def test_a_bad_load_law_is_one_error_line(tmp_path, omms_sym, load, field, expected):
    (tmp_path / "load.csv").write_text("t,left\n0,0\n")
    e = _refused(_omms_scenario(tmp_path, HOLD, load), omms_sym)
    assert field in e.field and expected in e.expected, str(e)


def test_the_cli_prints_a_bad_csv_cell_on_one_line(tmp_path):
    """`tipqp run` with a bad trajectory row: exit 2, one line naming the CSV, row, line and column
    (the reference planner: the compiled one would first build the library the anchor needs)."""
    import subprocess
    import sys

    (tmp_path / "bad.csv").write_text("t,dx,dy,dz\n0.5,0.1,0.0,0.0\n1.0,0.2,0.1.5,0.0\n")
    path = _omms_scenario(tmp_path, '[task]\nkind = "waypoints"\n[task.ee.left_ee]\ncsv = "bad.csv"\n')
    r = subprocess.run(
        [sys.executable, "-m", "tipqp", "run", str(path), "--out", str(tmp_path / "out"), "--planner", "reference"],
        capture_output=True,
        text=True,
    )
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert str(tmp_path / "bad.csv") in lines[0] and "row 2 (line 3), column 'dy'" in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_mutated_csv_files_give_one_error_line_or_a_reference(tmp_path, omms_sym):
    """Random edits of a valid trajectory (cells replaced, deleted, rows swapped or cut): every load
    either gives a finite reference on the step grid or one TipqpError naming the CSV or the scenario."""
    rng = np.random.default_rng(15)
    good = [["t", "dx", "dy", "dz", "roll_deg", "pitch_deg", "yaw_deg"]]
    good += [[f"{0.5 * i:g}", f"{0.01 * i:g}", "0", f"{-0.005 * i:g}", "0", "0", f"{i:g}"] for i in range(1, 9)]
    junk = ["", "nan", "-inf", "1e400", "x", "0.1.2", " ", "#", "1e7", "-0.5", "5", '"3"', "t"]
    path = _omms_scenario(tmp_path, '[task]\nkind = "waypoints"\n[task.ee.left_ee]\ncsv = "m.csv"\n')
    outcomes = {"ok": 0, "refused": 0}
    for _ in range(120):
        rows = [list(r) for r in good]
        for _ in range(rng.integers(1, 4)):
            r = int(rng.integers(len(rows)))
            op = rng.integers(4)
            if op == 0 and rows[r]:
                rows[r][int(rng.integers(len(rows[r])))] = str(rng.choice(junk))
            elif op == 1 and rows[r]:
                del rows[r][int(rng.integers(len(rows[r])))]
            elif op == 2:
                s = int(rng.integers(len(rows)))
                rows[r], rows[s] = rows[s], rows[r]
            else:
                rows = rows[: r + 1]
        (tmp_path / "m.csv").write_text("".join(",".join(r) + "\n" for r in rows))
        try:
            sc = load_scenario(path, fk=omms_sym.fk)
        except TipqpError as e:
            assert e.file in (str(tmp_path / "m.csv"), str(path)) and "\n" not in str(e), str(e)
            outcomes["refused"] += 1
            continue
        assert np.isfinite(sc.ee_ref_p).all() and np.isfinite(sc.ee_ref_R).all()
        assert sc.ee_ref_p.shape == (321, 2, 3)
        outcomes["ok"] += 1
    assert outcomes["ok"] > 0 and outcomes["refused"] > 0, outcomes
