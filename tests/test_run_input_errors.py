"""Run-side inputs that used to end in a traceback, a wrong exit status or a silent change:
each is now one line naming file, field, expected and found (exit 2) before anything is written."""

import dataclasses
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from tipqp.errors import TipqpError
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root
from tipqp.runtime.binding import STATUS, Planner
from tipqp.scenario.run import check_labels, run_compiled
from tipqp.scenario.scenario import MAX_STEPS, load_scenario

OMMS = repo_root() / "scenarios" / "omms"
FIG7 = repo_root() / "scenarios" / "fig7.toml"


def tipqp(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tipqp", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def _planner(tmp_path, old=None, new=None):
    text = (OMMS / "planner.toml").read_text().replace('urdf = "omms.urdf"', f'urdf = "{OMMS / "omms.urdf"}"')
    if old is not None:
        assert old in text, old
        text = text.replace(old, new)
    p = tmp_path / "planner.toml"
    p.write_text(text)
    return p


def _scenario(tmp_path, old=None, new=None, planner=None):
    text = FIG7.read_text().replace('model = "omms/planner.toml"', f'model = "{planner or OMMS / "planner.toml"}"')
    if old is not None:
        assert old in text, old
        text = text.replace(old, new)
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def _err(fn, *a, **k) -> TipqpError:
    with pytest.raises(TipqpError) as info:
        fn(*a, **k)
    return info.value


@pytest.mark.parametrize("steps", [0, -1])
def test_zero_or_negative_steps_on_the_command_line(tmp_path, steps):
    r = tipqp("run", FIG7, "--steps", steps, "--out", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "field '--steps': expected an integer >= 1" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_duration_shorter_than_one_sample_time(tmp_path, omms_sym):
    e = _err(load_scenario, _scenario(tmp_path, "duration = 10.0", "duration = 0.001"), fk=omms_sym.fk)
    assert e.field == "scenario.duration" and "at least one control step of 0.025 s" in e.expected
    assert e.found == 0.001 and e.file == str(tmp_path / "s.toml")


def test_sample_time_longer_than_the_scenario(tmp_path, omms_sym):
    planner = _planner(tmp_path, "sample_time = 0.025", "sample_time = 1e9")
    e = _err(load_scenario, _scenario(tmp_path, planner=planner), fk=omms_sym.fk)
    # either refused in the config itself or as a scenario of zero steps; never an empty log
    assert e.field in ("scenario.duration", "control.sample_time"), str(e)


def test_duration_beyond_the_step_bound(tmp_path, omms_sym):
    for d in ("1e9", "1e300"):
        e = _err(load_scenario, _scenario(tmp_path, "duration = 10.0", f"duration = {d}"), fk=omms_sym.fk)
        assert e.field == "scenario.duration" and f"at most {MAX_STEPS} control steps" in e.expected, str(e)
    # the bound itself is a valid scenario length (nothing is allocated at this point)
    sc = load_scenario(
        _scenario(tmp_path, "duration = 10.0", f"duration = {MAX_STEPS * 0.025}"), fk=omms_sym.fk, n_steps=2
    )
    assert sc.n_steps == 2


@pytest.mark.parametrize("pose,index", [("[1e308, 0.0, 0.0]", 0), ("[0.0, -2e6, 0.0]", 1), ("[0.0, 0.0, 1e308]", 2)])
def test_huge_base_pose(tmp_path, omms_sym, pose, index):
    e = _err(load_scenario, _scenario(tmp_path, "base_pose = [0.0, 0.0, 0.0]", f"base_pose = {pose}"), fk=omms_sym.fk)
    assert e.field == f"initial.base_pose[{index}]" and "within +-" in e.expected


@pytest.mark.parametrize("g", ["[0.0, 0.0, 0.0]", "[0.0, 0.0, 9.81]", "[9.81, 0.0, 0.0]", "[0.0, 0.0, -1e-6]"])
def test_gravity_without_a_component_towards_the_support_plane(tmp_path, omms_sym, g):
    e = _err(load_scenario, _scenario(tmp_path, "gravity = [0.0, 0.0, -9.81]", f"gravity = {g}"), fk=omms_sym.fk)
    assert e.field == "initial.gravity" and "the ZMP is undefined" in e.expected, str(e)


def test_zero_gravity_exits_2_not_3(tmp_path):
    s = _scenario(tmp_path, "gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, 0.0]")
    r = tipqp("run", s, "--steps", 20, "--out", tmp_path / "out", cwd=tmp_path)
    assert r.returncode == 2 and "field 'initial.gravity'" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_tilted_gravity_is_still_accepted(tmp_path, omms_sym):
    sc = load_scenario(
        _scenario(tmp_path, "gravity = [0.0, 0.0, -9.81]", "gravity = [1.0, -2.0, -9.5]"), fk=omms_sym.fk
    )
    assert np.allclose(sc.g_C, [1.0, -2.0, -9.5])


def test_a_string_for_a_number_says_it_is_a_string(tmp_path):
    e = _err(load_planner_config, _planner(tmp_path, "sample_time = 0.025", 'sample_time = "0.025"'))
    assert e.field == "control.sample_time" and "the string '0.025'" in str(e), str(e)
    e = _err(load_planner_config, _planner(tmp_path, "sample_time = 0.025", "sample_time = true"))
    assert "the boolean true" in str(e), str(e)


@pytest.mark.parametrize("suffix", ["$\\frac$", "$x^$", "a$\\notacommand$"])
def test_a_suffix_matplotlib_cannot_typeset_is_refused_before_anything_is_written(suffix):
    cfg = SimpleNamespace(file="planner.toml", suffixes=["w1", "w2", suffix])
    e = _err(check_labels, cfg)
    assert e.field == "joints.suffixes[2]" and "figure label" in e.expected and repr(suffix) in str(e)
    check_labels(SimpleNamespace(file="p", suffixes=["l1", "r7", "$x_1$", "a\\$b"]))  # valid math and an escaped $


def test_a_bad_suffix_through_the_cli_writes_nothing(tmp_path):
    planner = _planner(tmp_path, '"l1"', '"$\\\\frac$"')
    r = tipqp("run", _scenario(tmp_path, planner=planner), "--steps", 20, "--out", tmp_path / "out", cwd=tmp_path)
    # refused by the name rule of the config or by the label check: either way before the run
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "joints.suffixes" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_tpc_on_is_never_truncated(omms_runtime_lib, omms_sym):
    sc = load_scenario(FIG7, fk=omms_sym.fk, n_steps=3)
    p = Planner(omms_runtime_lib)
    args = dict(
        q=sc.q0,
        qd_prev=np.zeros(sc.cfg.nq),
        base_pose=sc.base0,
        g_C=sc.g_C,
        load=sc.load[0],
        csp=sc.csp,
        ee_ref_p=sc.ee_ref_p[1],
        ee_ref_R=sc.ee_ref_R[1].transpose(0, 2, 1),
    )
    for bad in (2**40, 2**32, -(2**31) - 1, 0.5, "1"):
        with pytest.raises(ValueError, match="tpc_on"):
            p.step(**args, tpc_on=bad)
    for out_of_range in (2, -1, 2**31 - 1):  # fits a C int: step() itself refuses it
        assert p.step(**args, tpc_on=out_of_range).status == STATUS["INPUT_RANGE"]
    assert p.step(**args, tpc_on=True).status == STATUS["OK"]
    assert p.step(**args, tpc_on=np.True_).status == STATUS["OK"]
    n = sc.n_steps
    run_args = (
        sc.q0,
        sc.base0,
        sc.g_C,
        sc.csp.reshape(-1),
        sc.lam,
        sc.load,
        sc.ee_ref_p.reshape(n + 1, -1),
        sc.ee_ref_R.transpose(0, 1, 3, 2).reshape(n + 1, -1),
    )
    with pytest.raises(ValueError, match="tpc_on"):
        p.run(*run_args, tpc_on=2**40)
    assert p.run(*run_args, tpc_on=1)[0] == STATUS["OK"]


def test_run_returns_a_later_fault_after_a_task_relaxed_step(omms_sym, omms_runtime_lib):
    """planner.h: with continue_on_fault, run() returns the first fault's status; a warning
    (TASK_RELAXED) before it must not hide it (it did: `tipqp run` then said "ok")."""
    sc = load_scenario(repo_root() / "scenarios" / "fig9_relaxed.toml", fk=omms_sym.fk)
    st, log, cols = run_compiled(sc, omms_runtime_lib)
    status = log[:, cols.index("qp_status")]
    first = int(np.flatnonzero(status == STATUS["TASK_RELAXED"])[0])
    lam = sc.lam.copy()
    lam[first + 3] = np.nan  # a NONFINITE_INPUT fault three steps after the first relaxed one
    faulty = dataclasses.replace(sc, lam=lam, continue_on_fault=True)
    st, log, cols = run_compiled(faulty, omms_runtime_lib)
    status = log[:, cols.index("qp_status")]
    assert len(log) == sc.n_steps and status[first] == STATUS["TASK_RELAXED"]
    assert status[first + 3] == STATUS["NONFINITE_INPUT"]
    assert st == STATUS["NONFINITE_INPUT"]
