"""Issue 16: `tipqp run --backend osqp|daqp` overrides planner.toml's [solver] backend for one run,
for the compiled planner (Planner.set_backend) and the reference planner alike, and the run's
summary (printed and summary.json) records the backend."""

import json
import subprocess
import sys

import numpy as np

from tipqp.paths import repo_root
from tipqp.scenario.figure import read_csv

FIG7 = repo_root() / "scenarios" / "fig7.toml"


def _run(tmp_path, name, *extra):
    out = tmp_path / name
    r = subprocess.run(
        [sys.executable, "-m", "tipqp", "run", str(FIG7), "--out", str(out), "--steps", "30", "--no-timing", *extra],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    log, cols = read_csv(out / "log.csv")
    return r.stdout, json.loads((out / "summary.json").read_text()), log, cols


def test_backend_flag_reaches_both_planners_and_the_summary(tmp_path):
    runs = {
        "default": _run(tmp_path, "default"),
        "osqp": _run(tmp_path, "osqp", "--backend", "osqp"),
        "ref_osqp": _run(tmp_path, "ref_osqp", "--backend", "osqp", "--planner", "reference"),
        "ref_daqp": _run(tmp_path, "ref_daqp", "--backend", "daqp", "--planner", "reference"),
    }
    for name, (stdout, summary, _, _) in runs.items():
        want = "osqp" if "osqp" in name else "daqp"  # scenarios/omms/planner.toml names daqp
        assert summary["backend"] == want and f"backend: {want}\n" in stdout, (name, stdout)
        assert summary["status"] == "ok" and summary["steps"] == 30
    it = {k: v[2][:, v[3].index("qp_iter")] for k, v in runs.items()}
    # warm-started DAQP: one active-set iteration per step after the first; OSQP: 25 at least, on
    # both planners (the flag reaches the reference too)
    assert np.all(it["default"][1:] == 1) and np.all(it["osqp"] >= 25) and np.all(it["ref_osqp"] >= 25)
    runs["daqp"] = runs["default"]
    # compiled and reference on DAQP agree
    log_c, cols = runs["daqp"][2], runs["daqp"][3]
    log_r = runs["ref_daqp"][2]
    qd = [i for i, c in enumerate(cols) if c.startswith("qd_")]
    assert np.max(np.abs(log_c[:, qd] - log_r[:, qd])) < 1e-7


def test_unknown_backend_is_refused_before_anything_runs(tmp_path):
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "tipqp", "run", str(FIG7), "--out", str(out), "--backend", "qpoases"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--backend: invalid choice: 'qpoases' (choose from 'osqp', 'daqp')" in r.stderr, r.stderr
    assert not out.exists()
