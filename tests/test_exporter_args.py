"""Issue 12, item 4 (no argument injection) and item 6 (tool errors in one line): names reach
the exporter as data files, never as argv syntax; exporter and file-system failures end in one
line and a hint, not a dump."""

import resource
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from tipqp.errors import TipqpError
from tipqp.paths import repo_root
from tipqp.symbolic.exporter import ExporterError, export_rigid_body, exporter_binary

TRICKY = "j1=0.3,j3"  # with --lock NAME=VALUE,... this locked j1 at 0.3 and j3 at the value
TOOL = "tool,x=1"


def _link(name, mass=1.0):
    return (
        f'  <link name="{name}"><inertial><origin xyz="0.01 0.02 0.1" rpy="0 0 0"/><mass value="{mass}"/>'
        '<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.015"/></inertial></link>\n'
    )


def _joint(name, parent, child, axis, xyz="0 0 0.2", jtype="revolute"):
    return (
        f'  <joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="0.1 0 0.2"/><axis xyz="{axis}"/>'
        '<limit lower="-2" upper="2" effort="10" velocity="1"/></joint>\n'
    )


def _urdf(tmp_path, j3_origin="0 0 0.2"):
    text = (
        '<?xml version="1.0"?>\n<robot name="tricky">\n'
        + _link("base_link", 10.0)
        + _joint("j1", "base_link", "link_1", "0 0 1")
        + _link("link_1")
        + _joint(TRICKY, "link_1", "link_2", "0 1 0")
        + _link("link_2")
        + _joint("j3", "link_2", "link_3", "1 0 0", xyz=j3_origin)
        + _link("link_3")
        + f'  <joint name="tool_joint" type="fixed"><parent link="link_3"/><child link="{TOOL}"/>'
        '<origin xyz="0.1 0 0.05" rpy="0 0.3 0"/></joint>\n' + f'  <link name="{TOOL}"/>\n</robot>\n'
    )
    p = tmp_path / "tricky.urdf"
    p.write_text(text)
    return p


def test_a_joint_named_with_comma_and_equals_locks_exactly_that_joint(tmp_path):
    urdf = _urdf(tmp_path)
    value = 0.7000000000000001  # repr round-trip: not 0.7
    rb = export_rigid_body(urdf, [TOOL, "link_3"], tmp_path / "out", locked={TRICKY: value})
    info = rb["model_info"]
    assert [j["name"] for j in info["joints"]] == ["j1", "j3"]
    assert info["frames"] == [TOOL, "link_3"]

    full = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    jid = full.getJointId(TRICKY)
    q_ref = pin.neutral(full)
    q_ref[full.joints[jid].idx_q] = value
    red = pin.buildReducedModel(full, [jid], q_ref)
    data = red.createData()
    for q in ([0.0, 0.0], [0.4, -1.1], [-1.9, 1.3]):
        qp = pin.neutral(red)
        qp[7:] = q
        pin.framesForwardKinematics(red, data, qp)
        want = data.oMf[red.getFrameId(TOOL, pin.BODY)].translation
        got = np.array(rb["frames"](q)[0])[:, 0]
        assert np.allclose(got, want, rtol=0, atol=1e-14), (q, got, want)


def test_names_the_data_files_cannot_carry_are_refused_before_the_exporter_runs(tmp_path):
    urdf = _urdf(tmp_path)
    for frames, locked in ((["a\tb"], None), (["a\nb"], None), ([""], None), ([], {"j1\tx": 0.1})):
        with pytest.raises(ExporterError) as info:
            export_rigid_body(urdf, frames, tmp_path / "out", locked=locked)
        assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "content,message",
    [
        ("j1 0.5\n", "expected JOINT<TAB>VALUE"),
        ("j1\t0.5\textra\n", "expected JOINT<TAB>VALUE"),
        ("\t0.5\n", "expected JOINT<TAB>VALUE"),
        ("j1\tnan\n", "is not a finite number"),
        ("j1\t1e999\n", "is not a finite number"),
        ("j1\t0.5 \n", "is not a finite number"),
        ("j1\t\n", "is not a finite number"),
        ("j1\t0.5", "does not end with a newline"),
        ("j1\t0.5\n\n", "empty"),
        ("j1\t0.5\r\n", "carriage return"),
        ("j1\t0.5\nj1\t0.6\n", "locked twice"),
    ],
)
def test_exporter_refuses_malformed_lock_files(tmp_path, content, message):
    urdf = _urdf(tmp_path)
    lock = tmp_path / "lock.tsv"
    lock.write_bytes(content.encode())
    r = subprocess.run(
        [str(exporter_binary()), str(urdf), str(tmp_path / "out"), "--lock-file", str(lock)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 1 and r.stderr.startswith("tipqp_exporter: error: --lock-file"), r.stderr
    assert message in r.stderr.splitlines()[0]


def test_exporter_has_no_list_syntax_on_the_command_line(tmp_path):
    urdf = _urdf(tmp_path)
    for args in (["--lock", "j1=0.5"], ["--frames", "link_1"], ["--frames-file"]):
        r = subprocess.run(
            [str(exporter_binary()), str(urdf), str(tmp_path / "out"), *args], capture_output=True, text=True
        )
        assert r.returncode == 1, args
    r = subprocess.run(
        [str(exporter_binary()), str(urdf), str(tmp_path / "out"), "--frames-file", str(tmp_path / "nope")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 1 and "cannot be read" in r.stderr


def test_exporter_failure_is_one_line_and_a_hint_to_the_full_output(tmp_path, monkeypatch):
    # urdfdom prints several "Error: ... at line ..." lines for a malformed joint origin.
    monkeypatch.setenv("TIPQP_LOG_DIR", str(tmp_path / "logs"))
    urdf = _urdf(tmp_path, j3_origin="0 0")
    with pytest.raises(ExporterError) as info:
        export_rigid_body(urdf, [TOOL], tmp_path / "out")
    lines = str(info.value).splitlines()
    assert len(lines) == 2 and "exporter failed (exit 1)" in lines[0], lines
    assert lines[1].startswith("  hint: full exporter output in ")
    log = lines[1].removeprefix("  hint: full exporter output in ")
    text = open(log).read()
    assert str(urdf) in text.splitlines()[0] and len(text.splitlines()) > 2


@pytest.mark.parametrize("kib", [100, 200])  # OMMS casadi.c: 296 KiB in the diagonal form (321 KiB before)
def test_generate_under_a_file_size_limit_is_one_line(tmp_path, monkeypatch, kib):
    """`ulimit -f` during generate: one line, exit 2, nothing swapped in. The limit stops either
    the exporter (killed by SIGXFSZ) or Python's own writes (OSError EFBIG, the folder named)."""
    config = repo_root() / "scenarios" / "omms" / "planner.toml"
    out = tmp_path / "gen"
    monkeypatch.setenv("TIPQP_LOG_DIR", str(tmp_path / "logs"))

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (kib * 1024, resource.RLIM_INFINITY))

    r = subprocess.run(
        [sys.executable, "-m", "tipqp", "generate", "--config", str(config), "--out", str(out), "--force"],
        capture_output=True,
        text=True,
        preexec_fn=limit,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    err = [ln for ln in r.stderr.splitlines() if ln.startswith("tipqp: error:")]
    assert len(err) == 1, r.stderr
    assert ("File too large" in err[0] and str(out) in err[0]) or "exporter killed by SIGXFSZ" in err[0], r.stderr
    assert not (out / "omms").exists()
    if "SIGXFSZ" in err[0]:
        assert r.stderr.splitlines()[1].startswith(f"  hint: full exporter output in {tmp_path / 'logs'}")


def test_tipqp_error_stays_one_line_for_names_with_newlines():
    e = TipqpError("dir/a\nb.urdf", "robot.urdf", "a URDF file", "x\ny")
    assert "\n" not in str(e) and "'x\\ny'" in str(e)
