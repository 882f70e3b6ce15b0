"""Issue 12, item 4: one rule for names that reach C identifiers, CasADi, CSV headers and file
names (robot.name), a CSV- and comment-safe one for suffixes, and the config errors that used to
be tracebacks (item 6): max_iter beyond a C int, no end-effector."""

import re
import shutil
import subprocess
import sys

import casadi as ca
import pytest

from tipqp.errors import TipqpError
from tipqp.model.names import ROBOT_NAME_MAX, check_robot_name, check_suffix
from tipqp.model.planner_config import load_planner_config
from tipqp.paths import repo_root

OMMS = repo_root() / "scenarios" / "omms"
CONFIG = (OMMS / "planner.toml").read_text().replace('urdf = "omms.urdf"', f'urdf = "{OMMS / "omms.urdf"}"')

GOOD_NAMES = ["omms", "mecanum6", "quad", "a", "arm2_base_v3", "x" * ROBOT_NAME_MAX]
BAD_NAMES = [
    "ömms",
    "omms_",
    "a__b",
    "_omms",
    "1omms",
    "Omms",
    "om-ms",
    "om ms",
    "",
    "omms\n",
    "a" * 300,
    "x" * (ROBOT_NAME_MAX + 1),
]


def _config(tmp_path, old, new):
    assert old in CONFIG, old
    p = tmp_path / "planner.toml"
    p.write_text(CONFIG.replace(old, new, 1))
    return p


def _err(p) -> TipqpError:
    with pytest.raises(TipqpError) as info:
        load_planner_config(p)
    return info.value


@pytest.mark.parametrize("name", BAD_NAMES, ids=repr)
def test_bad_robot_name_is_one_line(tmp_path, name):
    toml_name = name.replace("\n", "\\n")
    e = _err(_config(tmp_path, 'name = "omms"', f'name = "{toml_name}"'))
    assert e.field == "robot.name" and "\n" not in str(e), str(e)


def test_bad_robot_names_really_break_casadi_or_the_file_system(tmp_path):
    # The rule is not arbitrary: each of these fails in a tool tipqp feeds the name to.
    x = ca.SX.sym("x")
    for name in ("ömms", "omms_", "a__b", "_omms", "Omms "):
        with pytest.raises(RuntimeError, match="Function name is not valid"):
            ca.Function(f"tipqp_{name}_qp", [x], [x])
    with pytest.raises(OSError, match="too long"):
        (tmp_path / f"tipqp_{'a' * 300}_casadi.c").write_text("")


def test_accepted_names_pass_casadi_and_compile(tmp_path):
    """For names the rule accepts, CasADi builds and generates the functions as tipqp names
    them and the C compiles with the flags of the runtime build."""
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler is part of the set-up"
    x = ca.SX.sym("x", 2)
    for name in GOOD_NAMES:
        assert check_robot_name(name, "f") == name
        base = f"tipqp_{name}_casadi"
        cg = ca.CodeGenerator(
            base + ".c", {"with_header": True, "casadi_real": "double", "casadi_int": "long long int"}
        )
        for fn in ("qp", "monitor", "fk"):
            cg.add(ca.Function(f"tipqp_{name}_{fn}", [x], [ca.sin(x) * x[0]], ["q"], ["y"]))
        out = tmp_path / name
        out.mkdir()
        cg.generate(str(out) + "/")
        subprocess.run(
            [cc, "-std=c99", "-Wall", "-Werror", "-c", str(out / (base + ".c")), "-o", str(out / "f.o")],
            check=True,
            capture_output=True,
        )


def test_shipped_names_pass():
    for robot in ("omms", "mecanum6"):
        load_planner_config(repo_root() / "scenarios" / robot / "planner.toml")


def test_cli_bad_robot_name_exit_2_one_line(tmp_path):
    p = _config(tmp_path, 'name = "omms"', 'name = "ömms"')
    r = subprocess.run(
        [sys.executable, "-m", "tipqp", "generate", "--config", str(p), "--out", str(tmp_path / "g")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "field 'robot.name'" in r.stderr and "'ömms'" in r.stderr


J_SUFFIXES = '"w1", "w2", "w3", "l1", "l2", "l3", "l4", "l5", "l6", "l7", "r1", "r2", "r3", "r4", "r5", "r6", "r7"'
SUFFIX_CASES = [
    ("comma", ('"l2", "l3"', '"l2", "l,3"'), "joints.suffixes[5]", "a suffix of"),
    ("quote", ('"l2", "l3"', '"l2", "l\\"3"'), "joints.suffixes[5]", "a suffix of"),
    ("newline", ('"l2", "l3"', '"l2", "l\\n3"'), "joints.suffixes[5]", "a suffix of"),
    ("comment end", ('"l2", "l3"', '"l2", "l*/"'), "joints.suffixes[5]", "a suffix of"),
    ("mathtext", ('"l2", "l3"', '"l2", "$\\\\frac$"'), "joints.suffixes[5]", "a suffix of"),
    ("space", ('"l2", "l3"', '"l2", "l 3"'), "joints.suffixes[5]", "a suffix of"),
    ("empty", ('"l2", "l3"', '"l2", ""'), "joints.suffixes[5]", "a suffix of"),
    ("non-ASCII", ('"l2", "l3"', '"l2", "lé"'), "joints.suffixes[5]", "a suffix of"),
    ("too long", ('"l2", "l3"', f'"l2", "{"l" * 40}"'), "joints.suffixes[5]", "a suffix of"),
    ("duplicate joint suffix", ('"l2", "l3"', '"l2", "l2"'), "joints.suffixes[5]", "distinct from joints.suffixes[4]"),
    (
        "duplicate end-effector suffix",
        ('suffix = "r"\ntask = "pose"', 'suffix = "l"\ntask = "pose"'),
        "end_effector[1].suffix",
        "distinct from end_effector[0].suffix",
    ),
    (
        "bad end-effector suffix",
        ('suffix = "r"\ntask = "pose"', 'suffix = "r,x"\ntask = "pose"'),
        "end_effector[1].suffix",
        "a suffix of",
    ),
    (
        "duplicate load suffix",
        ('frame = "right_load"\nsuffix = "r"', 'frame = "right_load"\nsuffix = "l"'),
        "load[1].suffix",
        "distinct from load[0].suffix",
    ),
    (
        "bad load suffix",
        ('frame = "right_load"\nsuffix = "r"', 'frame = "right_load"\nsuffix = "r\\\\"'),
        "load[1].suffix",
        "a suffix of",
    ),
]


@pytest.mark.parametrize("case,edit,field,expected", SUFFIX_CASES, ids=[c[0] for c in SUFFIX_CASES])
def test_bad_suffix_is_refused(tmp_path, case, edit, field, expected):
    assert J_SUFFIXES in CONFIG
    e = _err(_config(tmp_path, *edit))
    assert e.field == field and expected in e.expected, str(e)
    assert "\n" not in str(e)


def test_suffix_rule_accepts_the_shipped_style():
    for s in ("w1", "l7", "wfl", "a6", "t", "left.arm-1", "R_2"):
        assert check_suffix(s, "f", "x") == s


@pytest.mark.parametrize(
    "value,ok",
    [
        ("4000", True),
        ("1000000", True),
        ("1000001", False),
        ("2147483648", False),
        ("10000000000", False),
        ("0", False),
        ("4000.0", False),
    ],
)
def test_max_iter_is_bounded_by_what_osqp_holds(tmp_path, value, ok):
    p = _config(tmp_path, "max_iter = 4000", f"max_iter = {value}")
    if ok:
        assert load_planner_config(p).solver["max_iter"] == int(value)
    else:
        e = _err(p)
        assert e.field == "solver.max_iter" and "an integer >= 1 and <= 1000000" == e.expected, str(e)


def test_no_end_effector_is_refused_at_load(tmp_path):
    # Generating it gave C that does not compile (empty initialiser, -Werror); refused instead.
    text = re.sub(r"\[\[end_effector\]\].*?(?=\[\[load\]\])", "", CONFIG, flags=re.S)
    assert "[[end_effector]]" not in text
    p = tmp_path / "planner.toml"
    p.write_text("end_effector = []\n" + text)
    e = _err(p)
    assert e.field == "end_effector" and "at least one [[end_effector]]" in e.expected, str(e)
    p.write_text(text)
    assert _err(p).field == "end_effector"
