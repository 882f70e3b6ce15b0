"""verify never crashes on a valid URDF (issue 15, item 4): adam-robotics' defects give a skipped
row with a one-line reason or are worked around, its parser's noise is swallowed, and
`tipqp verify --skip NAME` leaves a row group out. Robots are written into tmp_path
(tests/second_robot.py)."""

from __future__ import annotations

import json
import re
from dataclasses import replace

import pytest
from second_robot import write_second_robot

from tipqp.cli import main
from tipqp.model.planner_config import load_planner_config
from tipqp.symbolic.model import load_symbolic_model
from tipqp.verify import adam_voice
from tipqp.verify.adam_voice import adam_checks


@pytest.fixture(scope="module")
def quad_sym(tmp_path_factory):
    root = tmp_path_factory.mktemp("quad_adam")
    config, _ = write_second_robot(root / "model")
    urdf = root / "model" / "quad.urdf"
    text = urdf.read_text()
    # the wheels' mass centres are at their joint: an <inertial> without <origin> (URDF's
    # default, identity) is the same robot; adam 0.5.0 dereferenced the missing origin
    bare, count = re.subn(r'<inertial><origin xyz="0\.0 0\.0 0\.0" rpy="0 0 0"/>', "<inertial>", text)
    assert count == 4
    # and tags adam's parser does not know, which it printed a line for each
    bare = bare.replace(
        "</robot>",
        '  <transmission name="t1"><type>simple</type><actuator name="m1"><mechanicalReduction>1</mechanicalReduction>'
        '</actuator><joint name="arm_1"><hardwareInterface>effort</hardwareInterface>'
        "<saturationUpper>1</saturationUpper></joint></transmission>\n</robot>",
    )
    urdf.write_text(bare)
    cfg = load_planner_config(config)
    return load_symbolic_model(cfg, root / "export"), root


@pytest.fixture(scope="module")
def quad_generated(quad_sym):
    from tipqp.generate.pipeline import generate

    sym, root = quad_sym
    return generate(sym.cfg.file, out_root=root / "generated").outdir


def test_inertial_without_origin_is_checked_not_a_crash(quad_sym, capfd):
    sym, _ = quad_sym
    rows = adam_checks(sym, n=30)
    err = capfd.readouterr().err
    assert "Unknown tag" not in err
    assert [r.skipped for r in rows] == [False, False], [r.detail for r in rows]
    # the rows compare numbers: F^S and the frame placements agree with tipqp's model
    assert all(r.samples == 30 and r.max_error < 1e-9 for r in rows), [(r.name, r.max_error) for r in rows]


def test_prismatic_joint_is_a_skipped_row_with_the_reason(quad_sym, capfd):
    sym, root = quad_sym
    urdf = root / "prismatic.urdf"
    # a welded (unplanned) prismatic joint is enough to break adam 0.5.0's CRBA
    urdf.write_text(
        sym.cfg.urdf.read_text().replace(
            "</robot>",
            '  <link name="slider"/>\n  <joint name="slide" type="prismatic"><parent link="trunk"/>'
            '<child link="slider"/><axis xyz="0 0 1"/><limit lower="0" upper="0.2" effort="1" velocity="1"/>'
            "</joint>\n</robot>",
        )
    )
    rows = adam_checks(replace(sym, cfg=replace(sym.cfg, urdf=urdf)), n=5)
    assert len(rows) == 1 and rows[0].skipped and rows[0].holds
    assert "12x1" in rows[0].detail and "slide" in rows[0].detail and "\n" not in rows[0].detail
    assert "Traceback" not in capfd.readouterr().err


def test_any_other_adam_failure_is_a_skipped_row(quad_sym, monkeypatch):
    sym, _ = quad_sym

    def broken(cfg, urdf):
        raise RuntimeError("Matrix product with incompatible dimensions.\nLhs is 1x6 and rhs is 12x1.")

    monkeypatch.setattr(adam_voice, "_adam_functions", broken)
    rows = adam_checks(sym, n=5)
    assert len(rows) == 1 and rows[0].skipped
    assert rows[0].detail == (
        "skipped: adam-robotics failed on this robot: RuntimeError: "
        "Matrix product with incompatible dimensions. Lhs is 1x6 and rhs is 12x1."
    )


SKIP_ALL_BUT_STATIC = [
    "c-functions",
    "kinematics",
    "support-wrench",
    "adam",
    "finite-difference",
    "convergence",
    "static-tpc",
    "tilted-zmp",
]


def test_verify_skip_leaves_rows_out(quad_generated, tmp_path, capsys):
    out = tmp_path / "verify.json"
    argv = ["verify", "--model", str(quad_generated), "--samples", "20", "--json", str(out)]
    argv += ["--work", str(tmp_path / "work")]
    for name in SKIP_ALL_BUT_STATIC:
        argv += ["--skip", name]
    rc = main(argv)
    text = capsys.readouterr().out
    assert rc == 0, text
    rows = json.loads(out.read_text())
    by = {r["name"]: r for r in rows}
    for name in SKIP_ALL_BUT_STATIC:
        assert by[f"{name}: not run"]["skipped"] is True
        assert by[f"{name}: not run"]["detail"] == f"skipped: --skip {name}"
    # the one group left runs and measures: at rest, ZMP = projected CoM
    zmp = by["static ZMP = ground projection of the centre of mass (m)"]
    assert zmp["samples"] == 20 and not zmp["skipped"] and zmp["max_error"] < 1e-10
    assert not any(n.startswith(("support wrench", "frame placements", "generated C")) for n in by)
    assert f"{len(SKIP_ALL_BUT_STATIC)} skipped" in text


def test_verify_skip_unknown_name_is_one_line(quad_generated, capsys):
    rc = main(["verify", "--model", str(quad_generated), "--skip", "adamm"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "--skip" in err and "adamm" in err and "physical" in err


def test_docs_list_every_skip_name():
    from tipqp.paths import repo_root
    from tipqp.verify.skip import SKIPPABLE

    doc = (repo_root() / "docs" / "verify.md").read_text()
    listed = re.findall(r"^\| `([a-z-]+)` \|", doc, re.M)
    assert listed == list(SKIPPABLE)
