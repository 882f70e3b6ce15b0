"""The second shipped robot (scenarios/mecanum6): mecanum base, one 6-joint arm.

It generates byte-identically to generated/mecanum6/, builds, runs its scenario within the
tip-over constraint and the task, and passes the verify checks."""

from __future__ import annotations

import filecmp

import numpy as np
import pytest

from tipqp.generate import pipeline
from tipqp.paths import repo_root
from tipqp.runtime_build import generated_dir
from tipqp.scenario.run import run_compiled
from tipqp.scenario.scenario import load_scenario

SCENARIO = repo_root() / "scenarios" / "mecanum6_reach.toml"


def test_config_is_derived_from_geometry(mecanum6_cfg):
    cfg = mecanum6_cfg
    assert cfg.base["type"] == "mecanum" and cfg.nq == 10 and len(cfg.wheel_joints) == 4
    # all four wheels at the same rate: straight ahead at r * rate
    np.testing.assert_allclose(cfg.P @ np.ones(4), [0.05, 0, 0, 0, 0, 0], atol=1e-15)
    # CSP = wheel contacts (x +-0.22, y +-0.19, z -0.05) moved 3 cm inwards, counter-clockwise
    np.testing.assert_allclose(np.abs(cfg.csp), [[0.19, 0.16, 0.05]] * 4, atol=1e-15)
    assert cfg.ntask == 6 and [e.frame for e in cfg.end_effectors] == ["tool"]


def test_generates_identically_to_committed(mecanum6_cfg, tmp_path):
    res = pipeline.generate(mecanum6_cfg.file, tmp_path, force=True)
    committed = generated_dir(mecanum6_cfg)
    fresh = sorted(p.relative_to(res.outdir).as_posix() for p in res.outdir.rglob("*") if p.is_file())
    assert fresh == sorted(p.relative_to(committed).as_posix() for p in committed.rglob("*") if p.is_file())
    assert [n for n in fresh if not filecmp.cmp(res.outdir / n, committed / n, shallow=False)] == []


@pytest.fixture(scope="module")
def reach_log(mecanum6_sym, mecanum6_runtime_lib):
    sc = load_scenario(SCENARIO, fk=mecanum6_sym.fk)
    status, log, cols = run_compiled(sc, mecanum6_runtime_lib)
    return sc, status, log, {c: i for i, c in enumerate(cols)}


def test_scenario_runs_safely_and_tracks(reach_log):
    sc, status, log, c = reach_log
    assert status == 0 and len(log) == sc.n_steps == 320
    assert np.all(log[:, c["qp_status"]] == 0)
    u = log[:, [c[f"u_{i + 1}"] for i in range(sc.cfg.ns)]]
    assert u.max() <= 1e-6
    assert log[:, c["ee_pos_err_t"]].max() < 1e-3
    assert log[:, c["ee_rot_err_t"]].max() < 1e-3
    # The tool ends at x = 1.35 m; the arm reaches at most ~1.1 m ahead of C (0.15 m mount +
    # 0.95 m of links), so the base must have driven at least 0.25 m (measured: 0.42 m).
    assert log[-1, c["base_x"]] > 0.25
    cfg = sc.cfg
    qd = log[:, [c[f"qd_{s}"] for s in cfg.suffixes]]
    assert np.all(np.abs(qd) <= cfg.beta * cfg.qd_max + 1e-7)


def test_verify_checks_pass(mecanum6_cfg, mecanum6_runtime_lib, tmp_path):
    from tipqp.verify.report import all_checks

    results = all_checks(
        mecanum6_cfg, 40, scenarios=[SCENARIO], work=tmp_path, c_samples=20, runtime_lib=mecanum6_runtime_lib, steps=60
    )
    failed = [(r.name, r.max_error, r.detail) for r in results if not r.holds]
    assert failed == []
    assert len(results) > 15


def test_one_arm_figure_shows_range_use_in_panel_c(reach_log, tmp_path):
    """A one-arm robot has no right-arm panel: panel (c) shows each arm joint's angle as a
    fraction of its scaled range (the quantity that ends runs at a limit), from the log's q."""
    from tipqp.scenario.figure import draw_figure, joint_groups, joint_limits, range_fractions

    sc, _, log, c = reach_log
    cfg = sc.cfg
    cols = sorted(c, key=c.get)
    limits = joint_limits(cfg)
    assert set(limits) == set(cfg.suffixes[len(cfg.wheel_joints) :])  # the wheels have no range
    fr = range_fractions(log, cols, limits)
    for s, (lo, hi) in limits.items():
        j = cfg.suffixes.index(s)
        assert (lo, hi) == (cfg.q_lo[j], cfg.q_hi[j])
        np.testing.assert_allclose(fr[s] * (hi - lo) + lo, log[:, c[f"q_{s}"]], rtol=0, atol=1e-12)
        assert np.all((fr[s] >= -1e-9) & (fr[s] <= 1 + 1e-9))  # the planner kept every joint in range
    assert len(joint_groups(cfg)) == 2
    draw_figure(log, cols, sc.csp, tmp_path / "f.png", groups=joint_groups(cfg), limits=limits)
    assert (tmp_path / "f.png").stat().st_size > 20000
