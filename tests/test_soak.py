"""A CI-sized soak with real motion (docs/reliability.md, section 6; the recorded run has 1e6 steps):
scenarios/soak/reach_back.toml (experiment 2's reach to x = 2 m and back) repeated for three
cycles by the C scenario driver, each cycle starting where the last ended. Asserts the statuses,
that the heap does not grow, and the base pose against an independent long-double integration."""

import json
import subprocess
import sys

import numpy as np
import pytest

from tipqp.paths import repo_root
from tipqp.runtime.scenario_dump import write_scenario_dump
from tipqp.scenario.scenario import load_scenario

ROOT = repo_root()
SOAK = ROOT / "scenarios" / "soak"


def _stats(path):
    return dict(line.split(" ", 1) for line in path.read_text().splitlines())


@pytest.fixture(scope="module")
def short_soak(omms_sym, omms_runtime_lib, tmp_path_factory):
    d = tmp_path_factory.mktemp("soak")
    sc = load_scenario(SOAK / "reach_back.toml", fk=omms_sym.fk)
    dump = write_scenario_dump(sc, d / "reach_back.bin")
    driver = omms_runtime_lib.parent / "tipqp_scenario_driver"
    steps = 3 * (sc.n_steps - 1)  # three out-and-back cycles
    subprocess.run(
        [str(driver), str(dump), "--soak", str(steps), str(d / "stats.txt"), str(d / "trace.bin")], check=True
    )
    subprocess.run(
        [
            sys.executable,
            str(ROOT / "runtime" / "tools" / "soak_drift.py"),
            str(sc.cfg.file),
            str(d / "trace.bin"),
            str(d / "stats.txt"),
            "--json",
            str(d / "drift.json"),
        ],
        check=True,
        capture_output=True,
    )
    return sc, steps, _stats(d / "stats.txt"), json.loads((d / "drift.json").read_text())


def test_short_soak_solves_every_step_without_growing_the_heap(short_soak):
    sc, steps, st, _ = short_soak
    assert int(st["steps"]) == steps and int(st["chunks"]) == 3
    assert st["status_histogram"] == f"0:{steps}"  # every QP solved
    assert int(st["fault_steps"]) == 0 and int(st["exit"]) == 0
    # the runtime allocates nothing after init: the heap in use is the same after every chunk
    assert int(st["heap_bytes_in_use_after_first_chunk"]) == int(st["heap_bytes_in_use_at_end"]) > 0
    # resident memory: pages of code and libm touched late may add a few; never per-step growth
    assert 0 < int(st["rss_kb_at_end"]) <= int(st["rss_kb_after_first_chunk"]) + 256
    # ... and those pages are touched in the first two chunks (measured: after chunk 1 or 2 in every
    # million-step soak of docs/reliability.md section 6), so the third chunk adds none
    assert int(st["rss_last_growth_after_chunk"]) in (1, 2)
    # real motion: the base drives out ~1.55 m and back, the end-effectors follow the path
    assert float(st["max_base_xy_offset_m"]) > 1.5
    assert float(st["max_ee_pos_err_m"]) < 1e-4


def test_short_soak_base_pose_matches_an_exact_reintegration(short_soak):
    _, steps, st, drift = short_soak
    assert drift["steps"] == steps
    assert drift["path_length_m"] > 9.0  # three cycles of ~3.1 m
    assert drift["max_position_error_m"] < 1e-12
    assert drift["max_yaw_error_rad"] < 1e-12
    final = [float(v) for v in st["final_base"].split()]
    np.testing.assert_allclose(final, drift["final_pose_exact"], rtol=0, atol=1e-12)


def test_periodic_task_and_lambda_are_bounded_and_close_the_path(omms_sym):
    """reach_plane_x_and_back returns exactly to its start; lambda repeat restarts every period."""
    sc = load_scenario(SOAK / "reach_back_lambda.toml", fk=omms_sym.fk)
    n = sc.n_steps
    assert n == 801
    np.testing.assert_array_equal(sc.ee_ref_p[0], sc.ee_ref_p[800])  # closed path
    np.testing.assert_allclose(sc.ee_ref_p[400][:, 0], 2.0, rtol=0, atol=1e-15)  # the plane x = 2 at T
    np.testing.assert_allclose(sc.ee_ref_p[:401], sc.ee_ref_p[800:399:-1], rtol=0, atol=1e-14)  # same path back
    np.testing.assert_allclose(sc.lam[:400], sc.lam[400:800], rtol=0, atol=1e-12)  # t mod T rounds
    assert sc.lam.max() == pytest.approx(0.36) and sc.lam.min() == 0.0
