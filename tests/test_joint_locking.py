"""Locking at scale (issue 15, item 3): patterns and lock_unplanned in joints.locked, every missing
joint in one message, locked values inside the URDF range, on the lift robot (mecanum6 plus a
torso lift, a head, a caster and nine finger joints)."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib

import pytest
from lift_robot import CASTER, FINGERS, HEAD, LIFT, write_config

from tipqp.errors import TipqpError
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root

EXTRA = [LIFT[0], HEAD[0], CASTER, *FINGERS]


def _err(path) -> TipqpError:
    with pytest.raises(TipqpError) as info:
        load_planner_config(path)
    return info.value


def test_every_missing_joint_is_named_in_one_message(tmp_path):
    e = _err(write_config(tmp_path, locked='"hand_left_*" = 0.0'))
    assert e.field == "joints.names"
    missing = [n for n in EXTRA if not n.startswith("hand_left_")]
    assert e.found == f"{len(missing)} missing: " + ", ".join(missing)
    assert "joints.lock_unplanned = true" in e.expected


def test_cli_names_every_missing_joint_on_one_line(tmp_path):
    p = write_config(tmp_path)
    r = subprocess.run([sys.executable, "-m", "tipqp", "build", "--config", str(p)], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{len(EXTRA)} missing" in lines[0], r.stderr
    assert all(n in lines[0] for n in EXTRA)


def test_patterns_most_specific_wins(tmp_path):
    locked = "\n".join(
        [
            '"*" = 0.0',
            '"hand_*" = 0.3',
            '"hand_right_*" = 0.5',  # beats hand_*: more literal characters
            '"hand_left_finger_[12]" = 0.7',  # a bracket expression counts no characters: 17 > 10
            "hand_left_thumb = -0.2",  # an exact name beats every pattern
            "torso_lift = 0.15",
        ]
    )
    cfg = load_planner_config(write_config(tmp_path, locked=locked))
    expect = {CASTER: 0.0, HEAD[0]: 0.0, LIFT[0]: 0.15, "hand_left_thumb": -0.2}
    expect |= {f"hand_left_finger_{k}": 0.7 for k in (1, 2)} | {f"hand_left_finger_{k}": 0.3 for k in (3, 4)}
    expect |= {f"hand_right_finger_{k}": 0.5 for k in range(1, 5)}
    assert cfg.locked == dict(sorted(expect.items()))
    from tipqp.model.joint_locking import specificity

    assert [specificity(p) for p in ("*", "hand_*", "hand_right_*", "hand_left_finger_[12]")] == [0, 5, 11, 17]


def test_patterns_never_lock_a_planned_joint(tmp_path):
    cfg = load_planner_config(write_config(tmp_path, locked='"*" = 0.1', names=[LIFT[0]]))
    assert LIFT[0] not in cfg.locked and cfg.joints[-1] == LIFT[0]
    assert set(cfg.locked) == set(EXTRA) - {LIFT[0]} and set(cfg.locked.values()) == {0.1}


def test_equally_specific_patterns_with_different_values_are_refused(tmp_path):
    e = _err(write_config(tmp_path, "lock_unplanned = true", '"hand_?eft_finger_1" = 0.2\n"hand_left_finger_?" = 0.4'))
    assert e.field == 'joints.locked."hand_?eft_finger_1"'
    assert "hand_left_finger_1" in e.expected and "'hand_left_finger_?'" in e.expected and e.found == "0.2, 0.4"
    # the same value from both is no conflict
    cfg = load_planner_config(
        write_config(tmp_path, "lock_unplanned = true", '"hand_?eft_finger_1" = 0.4\n"hand_left_finger_?" = 0.4')
    )
    assert cfg.locked["hand_left_finger_1"] == 0.4 and cfg.locked["hand_left_finger_2"] == 0.4


def test_lock_unplanned_holds_the_urdf_zero_clamped_into_range(tmp_path):
    cfg = load_planner_config(write_config(tmp_path, "lock_unplanned = true", "head_pan = 0.25"))
    assert set(cfg.locked) == set(EXTRA)
    assert cfg.locked[HEAD[0]] == 0.25  # an entry wins over lock_unplanned
    assert cfg.locked["hand_right_finger_3"] == FINGERS["hand_right_finger_3"][0] == 0.1  # range [0.1, 1.4]
    assert cfg.locked["hand_left_finger_3"] == 0.0 and cfg.locked[LIFT[0]] == 0.0 and cfg.locked[CASTER] == 0.0


@pytest.mark.parametrize(
    "locked, field, found",
    [
        ('"gripper_*" = 0.0', 'joints.locked."gripper_*"', "1 matching none: gripper_*"),
        ('"gripper_*" = 0.0\nhed_pan = 0.0', "joints.locked", "2 matching none: gripper_*, hed_pan"),
        ('"joint_*" = 0.0', 'joints.locked."joint_*"', "1 matching none: joint_*"),  # only planned joints
    ],
)
def test_an_entry_matching_nothing_is_refused(tmp_path, locked, field, found):
    e = _err(write_config(tmp_path, "lock_unplanned = true", locked))
    assert (e.field, e.found) == (field, found), str(e)


@pytest.mark.parametrize(
    "locked, field, found",
    [
        ("torso_lift = 0.5", "joints.locked.torso_lift", "0.5 m, outside torso_lift [0, 0.35] m"),
        ("torso_lift = -0.01", "joints.locked.torso_lift", "-0.01 m, outside torso_lift [0, 0.35] m"),
        ("head_pan = 1.3", "joints.locked.head_pan", "1.3 rad, outside head_pan [-1.2, 1.2] rad"),
        # one line names every joint the pattern puts outside its range
        (
            '"hand_*" = 0.05',
            'joints.locked."hand_*"',
            "0.05 rad, outside " + "; ".join(f"hand_right_finger_{k} [0.1, 1.4] rad" for k in range(1, 5)),
        ),
    ],
)
def test_locked_values_are_inside_the_urdf_range(tmp_path, locked, field, found):
    e = _err(write_config(tmp_path, "lock_unplanned = true", locked))
    assert (e.field, e.found) == (field, found), str(e)


def test_range_ends_and_continuous_joints_are_accepted(tmp_path):
    cfg = load_planner_config(
        write_config(tmp_path, "lock_unplanned = true", "torso_lift = 0.35\ncaster_swivel = 40.0")
    )
    assert cfg.locked[LIFT[0]] == 0.35 and cfg.locked[CASTER] == 40.0


def test_a_fixed_joint_cannot_be_locked(tmp_path):
    e = _err(write_config(tmp_path, "lock_unplanned = true", "arm_mount = 0.0"))
    assert e.field == "joints.locked.arm_mount" and e.found == "arm_mount of type fixed"


def test_the_documented_table_form_is_toml_and_an_inline_table_cannot_span_lines():
    doc = (repo_root() / "docs" / "model.md").read_text()
    section = doc[doc.index("### Locking joints at scale") :]
    block = re.search(r"```toml\n(.*?)```", section, flags=re.S).group(1)
    locked = tomllib.loads(block)["joints"]["locked"]
    assert locked["hand_left_*"] == 0.0 and locked["torso_lift_joint"] == 0.15
    # the form the docs used to show, over several lines, is not TOML 1.0
    with pytest.raises(tomllib.TOMLDecodeError):
        tomllib.loads('[joints]\nlocked = {\n  "hand_left_*" = 0.0,\n  torso_lift_joint = 0.15\n}\n')
