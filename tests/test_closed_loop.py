"""The compiled planner against the Python reference planner on experiment 2's first 100 steps,
every QP solution checked without the solver, and the left invariance of the compiled planner."""

import pytest

from tipqp.paths import repo_root
from tipqp.verify.closed_loop import compiled_vs_reference, left_invariance


def test_compiled_matches_reference_on_fig7(omms_sym, omms_runtime_lib):
    results = compiled_vs_reference(repo_root() / "scenarios" / "fig7.toml", omms_runtime_lib, omms_sym, steps=100)
    assert len(results) == 8
    for r in results:
        assert r.samples == 100, r
        assert r.holds, r
    dev = [r for r in results if "compiled vs reference" in r.name]
    assert len(dev) == 3 and all(r.max_error < 1e-6 for r in dev)
    kkt = next(r for r in results if "KKT" in r.name)
    assert kkt.max_error < 1e-8 and kkt.detail.startswith("0 multipliers of the wrong sign"), kkt


def test_left_invariance_of_the_compiled_planner(omms_sym, omms_runtime_lib):
    r = left_invariance(
        repo_root() / "scenarios" / "fig7.toml", omms_runtime_lib, omms_sym, steps=60, yaw=-0.7, offset=(-4.0, 2.5)
    )
    assert r.samples == 60 and r.max_error < 1e-8, r


def test_both_planners_fail_at_the_same_step_of_fig9_and_stay_upright(omms_sym, omms_runtime_lib):
    """Experiment 4 becomes infeasible: both planners report it at the same step, same status, and
    output the same safe command (planner.h: tip-over rows and rate bounds hard, no task)."""
    import json

    import numpy as np

    from tipqp.runtime_build import generated_dir
    from tipqp.scenario.reference_planner import ReferencePlanner
    from tipqp.scenario.run import run_compiled
    from tipqp.scenario.scenario import load_scenario

    sc = load_scenario(repo_root() / "scenarios" / "fig9.toml", fk=omms_sym.fk)
    st_c, log_c, cols = run_compiled(sc, omms_runtime_lib)
    man = json.loads((generated_dir(omms_sym.cfg) / "manifest.json").read_text())
    st_r, log_r, cols_r = ReferencePlanner(omms_sym.functions, sc.cfg, man["qp"]["osqp"]["settings"]).run(sc)
    assert st_c == st_r == 6
    assert len(log_c) == len(log_r) < sc.n_steps
    c, r = cols.index, cols_r.index
    qd_c = log_c[:, [c(f"qd_{s}") for s in sc.cfg.suffixes]]
    qd_r = log_r[:, [r(f"qd_{s}") for s in sc.cfg.suffixes]]
    assert np.max(np.abs(qd_c - qd_r)) < 1e-6
    # The failing step's command meets that step's rate bounds (rebuilt from CasADi) and keeps u <= 0.
    from tipqp.scenario import diagnose
    from tipqp.scenario.log_view import Run

    k = len(log_c) - 1
    _, _, lo, hi = diagnose._step_data(omms_sym, Run("fig9", sc, int(st_c), log_c, cols), k)
    b0 = sc.cfg.ntask + sc.cfg.ns  # the rate rows on qd: [b0, b0 + nq); the s bounds follow
    rate = slice(b0, b0 + sc.cfg.nq)
    assert np.all(qd_c[-1] >= lo[rate]) and np.all(qd_c[-1] <= hi[rate])
    assert log_c[k, [c(f"u_{j + 1}") for j in range(sc.cfg.ns)]].max() <= 0.0


def _binding_static(tmp_path, extra_scenario_keys: str = ""):
    """scenarios/binding_static_tpc.toml under tmp_path (model path absolute), keys added to [scenario]."""
    scen = repo_root() / "scenarios"
    text = (scen / "binding_static_tpc.toml").read_text()
    text = text.replace('model = "omms/planner.toml"', f'model = "{scen / "omms" / "planner.toml"}"')
    text = text.replace("[scenario]\n", "[scenario]\n" + extra_scenario_keys)
    path = tmp_path / "binding_static_tpc.toml"
    path.write_text(text)
    return path


def test_verify_counts_the_active_tpc_rows_of_the_static_binding_scenario(tmp_path, omms_sym, omms_runtime_lib):
    """Issue 14 item 5 through the CLI: check 6 on the shipped scenario where the TPC binds."""
    import json
    import subprocess
    import sys

    import numpy as np

    from tipqp.scenario.run import run_compiled
    from tipqp.scenario.scenario import load_scenario

    out = tmp_path / "verify.json"
    # The model's own groups (5 samples here) are tests/test_verify_omms.py's, on the same generated
    # code with 120 samples; this test runs the scenario's groups: check 6, left invariance, physical.
    from tipqp.verify.skip import SKIPPABLE

    scenario_groups = ("closed-loop", "left-invariance", "physical")
    assert set(scenario_groups) <= set(SKIPPABLE)
    model_groups = [g for g in SKIPPABLE if g not in scenario_groups]
    # exit 1 is verify's verdict "a check does not hold", not a tool failure: which one is asserted below
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "tipqp",
            "verify",
            "--samples",
            "5",
            "--c-samples",
            "5",
            "--scenario",
            str(repo_root() / "scenarios" / "binding_static_tpc.toml"),
            "--steps",
            "120",
            "--json",
            str(out),
            "--work",
            str(tmp_path / "work"),
            *[a for g in model_groups for a in ("--skip", g)],
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode in (0, 1), proc.stdout + proc.stderr
    rows = json.loads(out.read_text())
    rows = rows["results"] if isinstance(rows, dict) else rows
    assert proc.returncode == (0 if all(r["holds"] or r.get("skipped") for r in rows) else 1)
    by = {r["name"]: r for r in rows}
    check6 = [
        r for r in rows if r["name"].startswith(("closed loop binding_static_tpc", "QP solutions binding_static_tpc"))
    ]
    # one set of nine rows per QP backend (issue 16)
    assert len(check6) == 18 and all(r["holds"] for r in check6), [r for r in check6 if not r["holds"]]
    tpc = by["QP solutions binding_static_tpc [osqp]: TPC rows, max(A_T qd - B_T, 0)"]
    active = int(tpc["detail"].split("active in ")[1].split()[0])
    assert by["QP solutions binding_static_tpc [daqp]: TPC rows, max(A_T qd - B_T, 0)"]["detail"] == tpc["detail"]
    sc = load_scenario(repo_root() / "scenarios" / "binding_static_tpc.toml", fk=omms_sym.fk, n_steps=120)
    _, log, cols = run_compiled(sc, omms_runtime_lib)
    u = log[:, [cols.index(f"u_{j + 1}") for j in range(sc.cfg.ns)]]
    # from step 69 (t = 1.725 s) the ZMP sits on p1, apart from a withdrawal of up to 8.5 mm around t = 2.7 s
    # a binding row sits at -delta (the tightening of docs/model.md M15, up to ~1e-8 N m s), not at 0
    assert active == int(np.sum(u.max(axis=1) >= -1e-6)) >= 30  # measured 36 of the first 120 steps
    for b in ("osqp", "daqp"):
        signed = by[f"QP solutions binding_static_tpc [{b}]: active TPC rows, KKT with y >= 0 imposed (relative)"]
        assert signed["holds"] and signed["samples"] == active and signed["max_error"] < 1e-9, signed
        kkt = by[f"QP solutions binding_static_tpc [{b}]: KKT stationarity |Px + q + A'y| (relative, y fitted)"]
        assert "0 multipliers of the wrong sign" in kkt["detail"]


def test_check_6_compares_margin_low_steps(omms_sym, omms_runtime_lib, tmp_path):
    """With a margin threshold every binding step is MARGIN_LOW: still compared, still counted."""
    from tipqp.verify.closed_loop import compiled_vs_reference

    path = _binding_static(tmp_path, "margin_threshold = 0.01\n")
    results = compiled_vs_reference(path, omms_runtime_lib, omms_sym, steps=100)
    for r in results:
        assert r.holds, r
        assert r.samples > 0, r
    by = {r.name.split(": ", 1)[1]: r for r in results}
    assert by["steps whose status differs between the planners"].max_error == 0
    assert all(
        by[f"compiled vs reference, max |{q}| deviation ({u})"].samples == 100
        for q, u in (("qd", "rad/s"), ("u", "N m s"), ("ZMP", "m"))
    )
    task = by["task equality residual |J qd - xdot|"]
    n_low = int(task.detail.split(" MARGIN_LOW")[0].split()[-1])
    assert n_low >= 31  # the 31 binding steps and those approaching p1
    assert "a TPC row active in 31 steps" in by["TPC rows, max(A_T qd - B_T, 0)"].detail
    signed = by["active TPC rows, KKT with y >= 0 imposed (relative)"]
    assert signed.samples == 31 and "62 positive" in signed.detail  # both edges through p1, y > 0


def test_signed_multiplier_fit_catches_a_wrong_sign():
    """A point held at x <= 0 while the cost pulls it below: KKT fails once y >= 0 is imposed."""
    import numpy as np

    from tipqp.verify.qp_solutions import signed_multipliers

    P, A, l, u = np.array([[2.0]]), np.array([[1.0]]), np.array([-1e30]), np.array([0.0])
    res_ok, y_ok, _ = signed_multipliers(P, np.array([-2.0]), A, l, u, np.array([0.0]))  # min (x-1)^2: pushes on x <= 0
    assert res_ok < 1e-12 and y_ok[0] == pytest.approx(2.0)
    res_bad, y_bad, act = signed_multipliers(
        P, np.array([2.0]), A, l, u, np.array([0.0])
    )  # min (x+1)^2: x = 0 is wrong
    assert act[0] and y_bad[0] == 0.0 and res_bad == pytest.approx(1.0)
