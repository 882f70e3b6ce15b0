"""`tipqp bench --quick`: proves the bench runs and its numbers are sane (never a timing test)."""

import json
import math

import pytest


@pytest.fixture(scope="module")
def quick_bench(tmp_path_factory):
    from tipqp.bench.driver import run

    d = tmp_path_factory.mktemp("bench")
    res = run(quick=True, json_path=d / "bench.json", docs=d / "benchmarks.md", work=d / "work", builds=d / "builds")
    return res, d


def _stat_ok(s, n):
    assert s["n"] == n
    assert 0.0 < s["median_us"] <= s["p99_us"] <= s["max_us"]
    assert all(math.isfinite(v) for v in s.values())


def test_compiled_step_records_and_allocations(quick_bench):
    res, _ = quick_bench
    c = res["compiled"]
    # the counter saw the deliberate malloc, so its zero inside the steps is a measurement
    assert c["alloc_self_test"] == 1
    assert c["all"]["heap_allocations_in_steps"] == 0
    assert set(c["scenarios"]) == {"fig7", "fig9"}
    for s in c["scenarios"].values():
        n = 2 * 30  # two passes of the first 30 steps (--quick)
        assert s["steps"] == n and s["failed_steps"] == 0
        for part in ("step", "fk", "qp_function", "monitor", "generated_functions", "osqp_update", "osqp_solve"):
            _stat_ok(s[part], n)
        assert s["qp_iter_median"] >= 1 and s["max_row_violation"] < 1e-6
        assert sum(s["iter_histogram"].values()) == n
    for r in res["reference_python"].values():
        _stat_ok(r, 30)


def test_machine_tail_is_measured_at_each_goal_steps_length(quick_bench):
    """The p99 goals' yardstick: the loop was calibrated to each goal step's median and timed."""
    res, d = quick_bench
    tails, runs = res["machine_tail"], res["runs"]["runs"]
    targets = {
        f"{n}_{b}": per[n]["classes"]["all"]["wall_us"]["median"]
        for b, per in runs.items()
        for n in ("fig7", "fig9_posture")
        if n in per
    }
    targets.update({n: s["step"]["median_us"] for n, s in res["compiled"]["scenarios"].items()})
    assert len(targets) == 6 and set(targets) == set(tails)
    for key, t in tails.items():
        target = targets[key]
        assert t["target_us"] == pytest.approx(target, rel=1e-12)
        assert t["n"] == 1000 and t["loop_iterations"] > 0
        # the calibration ends within 2 % of the target; a later median on a busy machine may drift
        assert 0.5 * target < t["median_us"] < 2.0 * target
        assert t["median_us"] <= t["p99_us"] <= t["max_us"]
    text = (d / "benchmarks.md").read_text()
    assert "timing tail of the machine itself" in text
    assert "a fixed arithmetic loop of the same median" in text


def test_dumped_qps_agree_across_solvers(quick_bench):
    res, _ = quick_bench
    for q in res["qp_solvers"].values():
        assert q["qps"] == 30
        for solver in ("osqp", "osqp_polish", "daqp"):
            v = q[solver]
            assert v["failures"] == 0
            assert v["max_violation"]["tpc"] < 1e-6 and v["max_violation"]["bounds"] < 1e-6
            assert v["max_abs_dx_vs_active_set"] < 1e-6
        # the runtime's embedded OSQP solution is the active-set solution of the same dumped QP
        assert q["embedded_osqp_c"]["dx"] < 1e-6


def test_regeneration_measures_the_committed_code(quick_bench, omms_sym):
    from tipqp.paths import repo_root

    g = quick_bench[0]["regeneration"]
    for fn, v in g["functions"].items():
        assert v["n_instructions"] == omms_sym.functions[fn].n_instructions()
    committed = repo_root() / "generated" / "omms" / "tipqp_omms_casadi.c"
    assert g["files"]["tipqp_omms_casadi.c"]["bytes"] == committed.stat().st_size  # deterministic
    for key in ("export_s", "compose_s", "write_c_s"):
        assert 0.0 < g[key] < g["total_s"]
    assert g["compile"]["casadi_c_s"] > 0.0 and g["peak_rss_mib"]["exporter_process"] > 0.0


def test_outputs_and_skips_are_reported(quick_bench):
    res, d = quick_bench
    data = json.loads((d / "bench.json").read_text())
    assert set(data["goals"]) == set(res["goals"])
    assert set(data["skipped"]) == {"pinocchio_cpp", "growth", "callgrind"}
    assert data["goals"]["generated_vs_pinocchio"]["met"] is None
    assert data["goals"]["heap_allocations_in_step"]["met"] is True
    md = (d / "benchmarks.md").read_text()
    assert "## Goals" in md and "Skipped in this run." in md


def test_bench_cli_rejects_a_missing_output_folder(tmp_path):
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "tipqp", "bench", "--quick", "--json", str(tmp_path / "no" / "x.json")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "--json" in proc.stderr and "Traceback" not in proc.stderr


RUN_NAMES = {"fig7", "fig9", "fig9_posture", "binding_static_tpc", "binding_reach_tpc", "heavy_hold"}


def test_whole_runs_per_backend_and_status_class(quick_bench):
    """The run()-based bench (run_bench.c): every scenario on every backend, steps split into status
    classes that add up, no heap call, and the counted steps' instructions repeat exactly."""
    runs = quick_bench[0]["runs"]
    assert runs["alloc_self_test"] == 2  # one deliberate malloc + free seen by the counter
    assert runs["backends"] == ["osqp", "daqp"]  # tipqp_backend order (planner.h)
    for per in runs["runs"].values():
        assert set(per) == RUN_NAMES
        for r in per.values():
            assert r["heap_calls_in_run"] == 0
            assert r["steps"] == 30  # --quick: the first 30 steps
            classes = {k: c for k, c in r["classes"].items() if k != "all"}
            assert sum(c["steps"] for c in classes.values()) == r["classes"]["all"]["steps"] == r["steps"]
            for c in r["classes"].values():
                assert 0.0 < c["wall_us"]["median"] <= c["wall_us"]["p99"] <= c["wall_us"]["max"]
        for name in ("fig7", "fig9"):  # counted twice under callgrind in --quick
            ins = per[name]["classes"]["all"]["instructions"]
            assert per[name]["instructions_equal_across_passes"] is True
            assert 0 < ins["median"] <= ins["max"]
        hh = per["heavy_hold"]["classes"]
        # from step ~16 of the heavy hold no command keeps u <= 0: the least-tip bisection's re-solves
        assert hh["least_tip"]["steps"] >= 5
        assert hh["least_tip"]["iterations"]["median"] > hh["solved"]["iterations"]["max"]


def test_run_bench_replays_tipqp_run(quick_bench, omms_sym, omms_runtime_lib, tmp_path):
    """The bench's serialised scenarios give run() what `tipqp run` gives it: on each backend the logs
    agree bit for bit except the timing column, also on the failing steps of the heavy hold (brake,
    continue_on_fault, the fallback's re-solves)."""
    import numpy as np

    from tipqp.bench import run_bench
    from tipqp.runtime.binding import Planner

    exe = quick_bench[1] / "builds" / "bench-omms" / "tipqp_bench_run"
    scs = run_bench.load_scenarios(tmp_path / "scn", n_steps=30, fk=omms_sym.fk, names={"heavy_hold", "fig9_posture"})
    res = run_bench.run_logs(exe, scs, tmp_path / "run", 1)
    keep = [i for i, c in enumerate(res["cols"]) if c != "step_us"]
    assert list(res["logs"]) == ["osqp", "daqp"]
    for backend, logs in res["logs"].items():
        for sc in scs:
            with Planner(omms_runtime_lib) as planner:
                planner.set_backend(backend)
                _st, log, cols = planner.run_scenario(sc, no_timing=True)
            assert cols == res["cols"]
            got = logs[sc.name]["log"][0]
            assert got.shape == log.shape
            assert np.array_equal(got[:, keep], log[:, keep]), (backend, sc.name)
