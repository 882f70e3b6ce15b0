"""`tipqp bench`: every measurement of issue 5 in one process, C and Python rounds interleaved."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..errors import TipqpError
from ..model.planner_config import load_planner_config
from ..paths import build_dir, repo_root
from ..runtime_build import generated_dir, require_fresh
from ..scenario.reference_planner import ReferencePlanner
from ..scenario.scenario import load_scenario
from ..symbolic.model import load_symbolic_model
from . import c_bench, noise_probe, qp_compare, run_bench, run_report
from .machine import machine
from .stats import summary

SCENARIOS = ("fig7", "fig9")  # experiments 2 and 4 of the paper
REFERENCE_SCENARIOS = SCENARIOS + ("fig9_posture",)  # the Python reference is timed on these
FULL = {"rounds": 5, "c_reps_per_round": 5, "steps": None, "pin_samples": 20000}  # 25 x 400 = 10,000 steps each
QUICK = {"rounds": 1, "c_reps_per_round": 2, "steps": 30, "pin_samples": 0}


DECISION_SECTION = "## Default QP backend"


def kept_text(path: Path, title: str) -> str:
    """The section `title` of the file as it is ('' when absent), up to the next '## ' heading."""
    import re

    old = path.read_text() if path.exists() else ""
    start = old.find(title + "\n")
    if start < 0:
        return ""
    nxt = re.search(r"^## ", old[start + len(title) :], re.M)
    return old[start:] if nxt is None else old[start : start + len(title) + nxt.start()]


def _log(msg: str) -> None:
    print(f"tipqp bench: {msg}", file=sys.stderr, flush=True)


def reference_steps(sym, cfg, settings: dict, sc) -> tuple[np.ndarray, int]:
    """Step times (us) of the Python reference planner on the scenario, and its step count."""
    _status, log, cols = ReferencePlanner(sym.functions, cfg, settings).run(sc)
    return log[:, cols.index("step_us")], len(log)


def callgrind_per_step(exe: Path, scenarios, work: Path, robot: str) -> dict | None:
    """Instructions per step() under valgrind's callgrind: a figure that machine load does not move."""
    if shutil.which("valgrind") is None:
        return None
    work.mkdir(parents=True, exist_ok=True)
    blob = np.concatenate([[float(len(scenarios))]] + [c_bench.scenario_doubles(s) for s in scenarios])
    blob.astype("<f8").tofile(work / "input.bin")
    out = work / "callgrind.out"
    subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            f"--callgrind-out-file={out}",
            f"--toggle-collect=tipqp_{robot}_step",
            str(exe),
            str(work / "input.bin"),
            str(work),
            "1",
        ],
        check=True,
        capture_output=True,
    )
    total = None
    for line in out.read_text().splitlines():
        if line.startswith(("summary:", "totals:")):
            total = int(line.split()[1])
    steps = sum(s.n_steps for s in scenarios)
    return {"instructions_per_step": total / steps if total else None, "steps": steps}


def run(
    quick: bool = False,
    json_path: Path | None = None,
    docs: Path | None = None,
    work: Path | None = None,
    builds: Path | None = None,
    growth: bool | None = None,
    pinocchio: bool | None = None,
) -> dict:
    """work: scratch folder (default: a temporary one); builds: where the bench binaries are
    compiled and cached (default .build/). growth/pinocchio default to on except with --quick."""
    for opt, path in (("--json", json_path), ("--docs", docs)):
        if path is not None and not Path(path).resolve().parent.is_dir():
            raise TipqpError(path, opt, "a file in an existing folder", f"no folder {Path(path).resolve().parent}")
    p = QUICK if quick else FULL
    growth = (not quick) if growth is None else growth
    pinocchio = (not quick) if pinocchio is None else pinocchio
    own_tmp = work is None
    work = Path(tempfile.mkdtemp(prefix="tipqp-bench-")) if own_tmp else Path(work)
    builds = Path(builds) if builds else build_dir()
    try:
        return _run(quick, p, json_path, docs, work, builds, growth, pinocchio)
    finally:
        if own_tmp:
            shutil.rmtree(work, ignore_errors=True)


def _run(quick, p, json_path, docs, work, builds, growth, pinocchio) -> dict:
    t_start = time.perf_counter()
    load_start = os.getloadavg()
    config = repo_root() / "scenarios" / "omms" / "planner.toml"
    cfg = load_planner_config(config)
    man = require_fresh(cfg)
    settings = man["qp"]["osqp"]["settings"]
    sym = load_symbolic_model(cfg, work / "export")
    scs = [load_scenario(repo_root() / "scenarios" / f"{n}.toml", fk=sym.fk, n_steps=p["steps"]) for n in SCENARIOS]
    ref_scs = scs + [
        load_scenario(repo_root() / "scenarios" / f"{n}.toml", fk=sym.fk, n_steps=p["steps"])
        for n in REFERENCE_SCENARIOS
        if n not in SCENARIOS
    ]
    run_scs = run_bench.load_scenarios(work / "run-scenarios", n_steps=p["steps"], fk=sym.fk)
    _log("building the C bench (runtime + generated code + OSQP, static, malloc counted)")
    exe = c_bench.build_bench(generated_dir(cfg), builds / f"bench-{cfg.robot}")

    # Rounds: C bench (all scenarios, interleaved inside), then the Python reference on each
    # scenario; so slow drift of the machine hits both sides alike.
    c_results, run_results, ref_us, ref_steps = [], [], {s.name: [] for s in ref_scs}, {}
    exe_run = exe.with_name("tipqp_bench_run")
    for r in range(p["rounds"]):
        _log(
            f"round {r + 1}/{p['rounds']}: compiled step x {p['c_reps_per_round']} passes, whole runs per backend, "
            "then the Python reference"
        )
        c_results.append(c_bench.run_bench(exe, scs, work / f"c{r}", p["c_reps_per_round"]))
        run_results.append(run_bench.run_logs(exe_run, run_scs, work / f"r{r}", p["c_reps_per_round"]))
        for sc in ref_scs:
            us, n = reference_steps(sym, cfg, settings, sc)
            ref_us[sc.name].append(us)
            ref_steps[sc.name] = n
    merged = {"meta": dict(c_results[0]["meta"], reps=p["rounds"] * p["c_reps_per_round"]), "scenarios": []}
    for i, sc in enumerate(scs):
        rec = np.vstack([c["scenarios"][i]["rec"] for c in c_results])
        merged["scenarios"].append({"name": sc.name, "rec": rec, "qps": c_results[0]["scenarios"][i]["qps"]})
    compiled = c_bench.summarize(merged)
    reference = {n: dict(summary(np.concatenate(v)), steps_per_pass=ref_steps[n]) for n, v in ref_us.items()}

    _log("QP solvers on the dumped QPs")
    qps = {}
    for i, sc in enumerate(scs):
        n = sc.n_steps
        rec0 = c_results[0]["scenarios"][i]["rec"][:n]  # the pass whose QPs were dumped
        failed = {int(k) for k in np.nonzero(rec0[:, c_bench.COLS.index("status")] != 0)[0]}
        qps[sc.name] = qp_compare.compare(
            merged["meta"], merged["scenarios"][i]["qps"], settings, cfg.ntask, cfg.ns, range(n), runtime_failed=failed
        )

    pin = None
    if pinocchio:
        from .pinocchio_bench import pin_bench_binary, run_pin_bench

        _log("Pinocchio C++ reference")
        frames = [e.frame for e in cfg.end_effectors] + [ld.frame for ld in cfg.loads]
        pin = run_pin_bench(pin_bench_binary(builds / "bench-pinocchio"), cfg.urdf, frames, p["pin_samples"])

    cg = None
    if not quick:
        _log("callgrind instruction count of step()")
        cg = callgrind_per_step(exe, scs, work / "callgrind", cfg.robot)
    # Instructions of every step of the whole runs: all scenarios in one pass (about 2 min under
    # callgrind); --quick counts the solved experiments' 30 steps twice, to show the count repeats.
    _log("callgrind instructions of every step of the whole runs")
    cg_scs = run_scs if not quick else [s for s in run_scs if s.name in SCENARIOS]
    cg_runs = run_bench.callgrind_steps(exe_run, cg_scs, work / "callgrind-runs", cfg.robot, reps=2 if quick else 1)
    runs = run_bench.summarize(run_bench.merge(run_results), cg_runs)

    # what the machine adds to a computation of each goal step's length: the p99 goals' yardstick
    _log("the machine's timing tail (a fixed loop of each goal step's median)")
    noise_exe = exe.with_name("tipqp_bench_noise")
    n_tail = 1000 if quick else 10000
    tails = {
        f"{name}_{b}": noise_probe.machine_tail(noise_exe, per[name]["classes"]["all"]["wall_us"]["median"], n_tail)
        for b, per in runs["runs"].items()
        for name in run_report.GOAL_SCENARIOS
        if name in per
    }
    tails.update(
        {
            name: noise_probe.machine_tail(noise_exe, s["step"]["median_us"], n_tail)
            for name, s in compiled["scenarios"].items()
        }
    )

    _log("regeneration cost (fresh processes)")
    py = [sys.executable, "-m", "tipqp.bench.regen"]
    subprocess.run(py + ["generate", str(config), str(work / "regen"), str(work / "regen.json")], check=True)
    regen = json.loads((work / "regen.json").read_text())
    subprocess.run(py + ["compile", regen["outdir"], str(work / "regen-obj"), str(work / "compile.json")], check=True)
    regen["compile"] = json.loads((work / "compile.json").read_text())

    grow = None
    if growth:
        from .growth import plot, run_growth

        grow = run_growth(work / "growth", log=_log)
        if docs:
            plot(grow, Path(docs).with_name("benchmarks-growth.png"))

    result = {
        "quick": quick,
        "machine": machine(),
        "config": str(config.relative_to(repo_root())),
        "manifest_hash": man.get("input_hash"),
        "osqp_settings": settings,
        "compiled": compiled,
        "reference_python": reference,
        "qp_solvers": qps,
        "pinocchio_cpp": pin,
        "callgrind": cg,
        "runs": runs,
        "machine_tail": tails,
        "regeneration": regen,
        "growth": grow,
        "skipped": [
            s for s, on in (("pinocchio_cpp", pinocchio), ("growth", growth), ("callgrind", not quick)) if not on
        ],
    }
    from .report import goals, markdown

    result["goals"] = goals(result)
    result["goals"].update(run_report.goals(runs, reference, tails))
    result["wall_s"] = time.perf_counter() - t_start
    # other work on the machine shows in the tails (p99, max), not much in the medians
    result["machine"]["load_average_1_5_15"] = {"start": list(load_start), "end": list(os.getloadavg())}
    if json_path:
        Path(json_path).write_text(json.dumps(result, indent=1, default=float) + "\n")
    if docs:
        from . import daqp_bench, osqp_settings

        # sections with their own commands (daqp_bench.py, osqp_settings.py) and the default-backend
        # decision written from these numbers are kept as they are; the rest is rewritten
        kept = [
            k
            for k in (
                daqp_bench.kept_section(Path(docs)),
                osqp_settings.kept_section(Path(docs)),
                kept_text(Path(docs), DECISION_SECTION),
            )
            if k
        ]
        Path(docs).write_text(markdown(result) + "".join("\n" + k.rstrip("\n") + "\n" for k in kept))
    return result
