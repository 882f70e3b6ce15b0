"""The paper's four experiments (section 5) and our centre-seeking scenario with the compiled
planner: the claims of docs/experiments.md asserted on the logs, full length (each run < 1 s)."""

import io

import numpy as np
import pytest

from tipqp.paths import repo_root
from tipqp.scenario import claims as cl
from tipqp.scenario.log_view import centre, margin
from tipqp.scenario.report import all_claims, binding_claims, load_point_x, run_all, static_zmp


@pytest.fixture(scope="module")
def runs(omms_sym, omms_runtime_lib):
    return run_all(repo_root() / "scenarios", omms_sym, omms_runtime_lib)


@pytest.fixture(scope="module")
def claims(runs, omms_sym):
    return {(c.experiment, c.claim): c for c in all_claims(runs, omms_sym)}


def _claim(claims, exp, start):
    hits = [c for (e, text), c in claims.items() if e == exp and text.startswith(start)]
    assert len(hits) == 1, (exp, start, list(claims))
    return hits[0]


def test_scenarios_carry_the_papers_settings(runs):
    for key in ("fig6", "fig7", "fig8", "fig9", "center_seeking"):
        sc = runs[key].sc
        assert sc.n_steps == 400 and sc.cfg.dt == 0.025
        assert np.degrees(sc.q0) == pytest.approx([0, 0, 0, 5, 0, 0, -90, 0, 0, -45, -5, 0, 0, 90, 0, 0, 45])
    assert not runs["fig6"].sc.tpc_on and not runs["fig8"].sc.tpc_on
    assert runs["fig7"].sc.tpc_on and runs["fig9"].sc.tpc_on
    assert np.all(runs["fig6"].sc.lam == 0) and np.all(runs["fig8"].sc.lam == 0)
    t = runs["fig9"].sc.t
    assert runs["fig9"].sc.lam == pytest.approx(0.005 * t / 10.0)
    assert runs["fig8"].sc.load == pytest.approx(np.outer(200.0 * t, [1.0, 1.0]))
    assert runs["fig8"].sc.csp[0] == pytest.approx([0.294, 0.0, -0.06])
    assert runs["fig6"].sc.csp[0] == pytest.approx([0.15, 0.0, -0.06])


def test_experiment_1_arms_stop_and_u_flattens(runs, claims):
    c1 = _claim(claims, "1 (fig. 6)", "the arms stop")
    c2 = _claim(claims, "1 (fig. 6)", "after that")
    assert c1.holds and c2.holds
    r = runs["fig6"]
    arm = np.abs(r.qd("arm")).max(axis=1)
    k = int(np.flatnonzero(arm >= cl.STILL)[-1]) + 1
    assert 5.0 < r.t[k] < 9.0  # the arms stop well before T
    assert np.abs(r.qd("wheel")[k:]).max() > 1.0  # while the base still drives
    tail = r.col("u_norm")[k:]
    assert (tail.max() - tail.min()) / tail.mean() < 0.05


def test_experiment_2_beats_experiment_1(runs, claims):
    for start in ("the norm of u is smaller", "the ZMP stays closer", "u <= 0"):
        assert _claim(claims, "2 vs 1 (fig. 7 vs 6)" if not start.startswith("u") else "2 (fig. 7)", start).holds
    r1, r2 = runs["fig6"], runs["fig7"]
    assert r2.completed and r2.u.max() <= 1e-6
    assert r2.col("u_norm").max() < r1.col("u_norm").max()
    assert margin(r2.zmp_xy, r2.sc.csp).min() > margin(r1.zmp_xy, r1.sc.csp).min() + 0.01


def test_experiment_3_static_robot_zmp_tends_to_the_load(runs, claims, omms_sym):
    r = runs["fig8"]
    assert r.completed
    assert np.abs(r.cols_of([f"qd_{s}" for s in r.sc.cfg.suffixes])).max() < 1e-9
    zx = r.col("zmp_x")
    assert np.diff(zx).min() >= 0.0
    x7 = load_point_x(omms_sym, r.sc.q0)
    assert x7 == pytest.approx(0.2903, abs=1.5e-3)  # section 5's link-7 mass centres
    # The paper's "approaches 0.2903 at t = 10 s" does not hold: the static balance puts it at 0.245.
    c = _claim(claims, "3 (fig. 8)", "at t = 10 s")
    assert not c.holds and "asymptote" in c.note
    m = float(omms_sym.info["total_mass"]) * 9.81
    F = 2 * 200.0 * r.t[-1]
    assert zx[-1] == pytest.approx((m * zx[0] + F * x7) / (m + F), abs=1e-9)
    assert zx[-1] == pytest.approx(0.2450, abs=5e-4)
    assert _claim(claims, "3 (fig. 8)", "the ZMP moves monotonically").holds
    assert _claim(claims, "3 (fig. 8)", "the norm of u grows").holds
    assert np.diff(r.col("u_norm")).min() > 0


def test_experiment_4_suppresses_u_but_stops_at_a_joint_limit(runs, claims):
    r3, r4 = runs["fig8"], runs["fig9"]
    for start in ("the norm of u is suppressed", "the ZMP ends farther"):
        assert _claim(claims, "4 vs 3 (fig. 9 vs 8)", start).holds
    assert _claim(claims, "4 (fig. 9)", "the end-effectors stay still").holds
    assert _claim(claims, "4 (fig. 9)", "u <= 0").holds
    n = r4.ok_rows
    assert r4.u[:n].max() <= 1e-6
    assert np.all(r4.col("u_norm")[:n] <= r3.col("u_norm")[:n] + 1e-9)
    # Finding: the stability term drives both shoulders to their scaled range limit; braking
    # them there within the acceleration limits leaves no joint rates that hold the
    # end-effectors still (an LP solver confirms it); reported, not tuned away.
    whole = _claim(claims, "4 (fig. 9)", "the planner keeps the robot safe")
    assert not whole.holds and not r4.completed
    assert 300 < n < 400 and int(r4.col("qp_status")[n]) == 6
    assert "task cannot be met within the joint-rate bounds" in r4.failure_reason, r4.failure_reason
    assert "l1" in r4.failure_reason and "r1" in r4.failure_reason


def test_experiment_4_with_the_posture_term_completes_with_the_task_hard(runs, claims):
    """The same hold under the growing load with the posture term (docs/model.md M13): every QP
    solved with the task as an equality, and the stability term still beats experiment 3."""
    rp, r4 = runs["fig9_posture"], runs["fig9"]
    assert rp.sc.posture_weight == 100.0 and rp.sc.task_relax_weight == 0.0
    for start in ("with the posture term", "the stability term still suppresses u"):
        assert _claim(claims, "4 + posture term (own addition)", start).holds
    assert rp.completed and np.all(rp.col("qp_status") == 0)
    cfg = rp.sc.cfg
    q = rp.cols_of([f"q_{s}" for s in cfg.suffixes])
    j = cfg.suffixes.index("l1")
    assert cfg.q_hi[j] - q[:, j].max() > np.radians(2.0)  # the shoulder stays off its limit
    # without the term the same shoulder is within half a degree of it when experiment 4 stops
    assert np.max(r4.cols_of([f"q_{s}" for s in cfg.suffixes])[: r4.ok_rows + 1, j]) > cfg.q_hi[j] - np.radians(0.5)
    # the term costs part of lambda's effect: less margin than the paper's run had when it stopped
    n = r4.ok_rows
    assert margin(rp.zmp_xy[:n], rp.sc.csp)[-1] < margin(r4.zmp_xy[:n], r4.sc.csp)[-1]


def test_minimising_u_seeks_the_csp_centre(runs, claims, omms_sym):
    c = _claim(claims, "section 4 (own scenario)", "minimising u^T u")
    assert c.holds
    r = runs["center_seeking"]
    assert r.completed and r.u.max() <= 1e-6
    c = centre(r.sc.csp)
    rest = static_zmp(omms_sym, r.sc.q0)
    assert rest == pytest.approx([0.0433, 0.0], abs=2e-4)
    d_end = np.linalg.norm(r.zmp_xy[-1] - c)
    assert np.linalg.norm(rest - c) - d_end > 0.005
    # Without the stability term the held robot does not move at all: the shift is lambda's doing.
    assert np.abs(r.cols_of([f"qd_{s}" for s in r.sc.cfg.suffixes])).max() > 0.05


def test_progress_bar_does_not_change_the_log(omms_sym, omms_runtime_lib):
    from tipqp.runtime.binding import Planner
    from tipqp.scenario.progress import ProgressBar, run_scenario_with_progress
    from tipqp.scenario.scenario import load_scenario

    sc = load_scenario(repo_root() / "scenarios" / "fig9.toml", fk=omms_sym.fk, n_steps=200)
    p = Planner(omms_runtime_lib)
    st1, log1, cols = p.run_scenario(sc)
    p.init()
    buf = io.StringIO()
    st2, log2, cols2 = run_scenario_with_progress(p, sc, ProgressBar(sc.n_steps, "fig9", stream=buf, enabled=True))
    assert st1 == st2 == 0 and cols == cols2
    keep = [i for i, c in enumerate(cols) if c != "step_us"]
    assert np.array_equal(log1[:, keep], log2[:, keep])
    assert buf.getvalue().rstrip().endswith("200/200")
    # Not a TTY and no explicit flag: silent.
    quiet = io.StringIO()
    ProgressBar(10, stream=quiet).update(5)
    assert quiet.getvalue() == ""


def test_skeleton_matches_the_papers_wrist_centres(omms_sym):
    from tipqp.scenario.snapshots import Skeleton

    sk = Skeleton(omms_sym.cfg, omms_sym.fk)
    q0 = np.radians([0, 0, 0, 5, 0, 0, -90, 0, 0, -45, -5, 0, 0, 90, 0, 0, 45])
    P = sk.origins(q0)
    names = sk.names
    # reading-the-paper: the wrist centres (joints 6-7 origins) at (0.2889, +/-0.1276, 0.5534) in C.
    assert P[names.index("left_link_7")] == pytest.approx([0.2889, 0.1276, 0.5534], abs=2e-4)
    assert P[names.index("right_link_7")] == pytest.approx([0.2889, -0.1276, 0.5534], abs=2e-4)
    lines = sk.lines(q0, [1.0, 0.5, np.pi / 2], omms_sym.cfg.csp)
    arm = [p for k, p in lines if k == "arm"][0]
    ee, _ = omms_sym.fk(q0)
    # Base at (1, 0.5), yaw 90 deg: C's x axis points along the world's y.
    assert arm[-1] == pytest.approx([1.0 - ee[0, 1], 0.5 + ee[0, 0], ee[0, 2]], abs=1e-12)


def test_report_writes_figures_and_claims(runs, omms_sym, tmp_path):
    from tipqp.scenario.report import write_report

    cs = all_claims(runs, omms_sym)
    md = tmp_path / "experiments.md"
    write_report(md, tmp_path / "experiments", runs, cs, omms_sym)
    text = md.read_text()
    for key in ("fig6", "fig7", "fig8", "fig9", "center_seeking", "fig9_relaxed", "fig9_posture"):
        png = tmp_path / "experiments" / f"{key}.png"
        assert png.stat().st_size > 20000 and f"](experiments/{key}.png)" in text
    failing = sum(not c.holds for c in cs)
    assert text.count("| **does not hold** |") == failing
    # the paper's experiments and tipqp's additions before issue 14: two claims do not hold;
    # issue 14's binding claims are asserted one by one in tests/test_binding_scenarios.py
    bind = {c.experiment for c in binding_claims(runs, omms_sym)}
    assert sum(not c.holds for c in cs if c.experiment not in bind) == 2
    assert f"## Claims ({len(cs) - failing} of {len(cs)} hold)" in text
    for key in ("static_tpc", "reach_tpc"):
        assert f"](experiments/{key}.png)" in text


def test_sweep_in_parallel_equals_serial(omms_sym, omms_runtime_lib):
    from tipqp.runtime.binding import Planner
    from tipqp.scenario.scenario import load_scenario
    from tipqp.scenario.sweep import measure, run_sweep, scaled

    sc = load_scenario(repo_root() / "scenarios" / "fig7.toml", fk=omms_sym.fk, n_steps=160)
    lams = [0.0, 0.36, 2.0]
    par = run_sweep(sc, omms_runtime_lib, lams, processes=2)
    p = Planner(omms_runtime_lib)
    for v, got in zip(lams, par):
        p.init()
        s = scaled(sc, v)
        assert np.max(s.lam) == pytest.approx(v)
        assert got == measure(s, *p.run_scenario(s), v)
    assert par[1].u_mean < par[0].u_mean and par[1].margin_min_mm > par[0].margin_min_mm


def test_sweep_cli_rejects_bad_lambdas(capsys):
    from tipqp.cli import main

    assert main(["sweep", "scenarios/fig7.toml", "--out", "unused", "--lambdas", "0.1,-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--lambdas" in err[0]


def test_run_cli_progress_bar_and_six_panel_figure(tmp_path, capsys):
    from tipqp.cli import main

    out = tmp_path / "fig8"
    assert (
        main(["run", str(repo_root() / "scenarios" / "fig8.toml"), "--out", str(out), "--steps", "40", "--progress"])
        == 0
    )
    err = capsys.readouterr().err
    assert err.rstrip().endswith("40/40") and "[" in err
    from tipqp.scenario.figure import read_csv

    log, cols = read_csv(out / "log.csv")
    assert len(log) == 40 and (out / "figure.png").stat().st_size > 20000
