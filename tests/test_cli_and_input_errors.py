"""The CLI's help and its handling of a user's mistakes: a clear message, exit 2, no traceback."""

import subprocess
import sys

import pytest

from tipqp.errors import TipqpError
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root

CONFIG = repo_root() / "scenarios" / "omms" / "planner.toml"


def tipqp(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tipqp", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("cmd", ["generate", "build", "run", "verify", "build-exporter"])
def test_every_command_has_help(cmd):
    r = tipqp(cmd, "--help")
    assert r.returncode == 0
    assert f"usage: tipqp {cmd}" in r.stdout


def test_missing_scenario_is_a_clear_error(tmp_path):
    r = tipqp("run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "out"))
    assert r.returncode == 2
    assert "nope.toml" in r.stderr and "expected a readable TOML file" in r.stderr
    assert "Traceback" not in r.stderr


def test_run_refuses_to_overwrite_without_force(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    r = tipqp("run", str(repo_root() / "scenarios" / "fig7.toml"), "--out", str(out))
    assert r.returncode == 2 and "--force" in r.stderr
    assert (out / "keep.txt").read_text() == "precious"


def _edited_config(tmp_path, old, new):
    text = CONFIG.read_text()
    assert old in text
    p = tmp_path / "planner.toml"
    p.write_text(text.replace(old, new).replace('urdf = "omms.urdf"', f'urdf = "{CONFIG.parent / "omms.urdf"}"'))
    return p


@pytest.mark.parametrize(
    "old,new,field,expected",
    [
        ("sample_time = 0.025", "sample_time = 0.025\nsampel = 1", "control.sampel", "a known key"),
        ("W = [0.25, 0.25, 0.25,", "W = [0.25, 0.25,", "cost.W", "17 numbers"),
        ("sample_time = 0.025", "sample_time = nan", "control.sample_time", "a finite number"),
        ('frame = "left_ee"', 'frame = "left_hand"', "end_effector[0].frame", "a link of omms.urdf"),
        (
            "csp = [[0.15, 0.0, -0.06], [-0.147, 0.2546, -0.06], [-0.147, -0.2546, -0.06]]",
            "csp = [[0.15, 0.0, -0.06], [-0.147, -0.2546, -0.06], [-0.147, 0.2546, -0.06]]",
            "support.csp",
            "counter-clockwise",
        ),
        (
            "csp = [[0.15, 0.0, -0.06], [-0.147, 0.2546, -0.06], [-0.147, -0.2546, -0.06]]",
            "csp = [[0.15, 0.0, -0.06], [-0.147, 0.2546, -0.06], [-0.147, -0.2546, 0.1]]",
            "support.csp[2]",
            "on one plane",
        ),
        (
            '"wheel_1_joint", "wheel_2_joint", "wheel_3_joint",\n  "left',
            '"wheel_1_joint", "wheel_2_joint", "wheel_9_joint",\n  "left',
            "joints.names[2]",
            "a joint of omms.urdf",
        ),
    ],
)
def test_bad_planner_config_names_file_field_expected_found(tmp_path, old, new, field, expected):
    p = _edited_config(tmp_path, old, new)
    with pytest.raises(TipqpError) as info:
        load_planner_config(p)
    msg = str(info.value)
    assert str(p) in msg or "omms.urdf" in msg
    assert f"'{field}'" in msg, msg
    assert expected in msg, msg


def test_malformed_toml(tmp_path):
    p = tmp_path / "planner.toml"
    p.write_text("[robot\nname = 1")
    with pytest.raises(TipqpError, match="valid TOML"):
        load_planner_config(p)
