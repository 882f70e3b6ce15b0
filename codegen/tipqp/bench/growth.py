"""Growth study: synthetic robots (synthetic.py) with more joints per arm and more CSP edges,
each generated, compiled and stepped; power-law exponents fitted on log-log axes."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ..model.planner_config import load_planner_config
from ..scenario.profiles import quintic
from ..scenario.scenario import Scenario
from ..symbolic.model import load_symbolic_model
from . import c_bench, run_bench, synthetic

JOINTS = (7, 14, 28, 56)
EDGES = (3, 4, 8, 16)
STEPS, REPS = 200, 10  # 5 s of motion, 2000 timed steps per robot


def motion_scenario(cfg, sym, q0, n_steps: int) -> Scenario:
    """Both end-effectors 0.15 m forward along x (quintic, 5 s), orientation held, TPC on."""
    p_C, R_C = sym.fk(q0)
    tk = np.arange(n_steps + 1) * cfg.dt
    goal = p_C.copy()
    goal[:, 0] += 0.15
    ref_p = p_C[None] + quintic(tk / (n_steps * cfg.dt))[:, None, None] * (goal - p_C)[None]
    return Scenario(
        file=cfg.file,
        name=cfg.robot,
        cfg=cfg,
        n_steps=n_steps,
        q0=q0,
        base0=np.zeros(3),
        g_C=np.array([0.0, 0.0, -9.81]),
        tpc_on=True,
        task_gain=1.0,
        csp=cfg.csp,
        lam=np.full(n_steps, 0.05),
        load=np.zeros((n_steps, len(cfg.loads))),
        ee_ref_p=ref_p,
        ee_ref_R=np.repeat(R_C[None], n_steps + 1, axis=0),
        title="growth: reach 0.15 m",
    )


def _py(*args) -> None:
    subprocess.run([sys.executable, "-m", "tipqp.bench.regen", *map(str, args)], check=True)


def one_robot(work: Path, n: int, k: int, steps: int, reps: int) -> dict:
    folder = work / f"n{n}_k{k}"
    config = synthetic.write_robot(folder / "model", n, k)
    _py("generate", config, folder / "gen", folder / "regen.json")
    regen = json.loads((folder / "regen.json").read_text())
    gendir = Path(regen["outdir"])
    _py("compile", gendir, folder / "obj", folder / "compile.json")
    comp = json.loads((folder / "compile.json").read_text())
    obj = next((folder / "obj").glob("*_casadi.o"))
    t = time.perf_counter()
    exe = c_bench.build_bench(gendir, folder / "bench", casadi_object=obj)
    build_s = time.perf_counter() - t
    cfg = load_planner_config(config)
    sym = load_symbolic_model(cfg, folder / "export")
    sc = motion_scenario(cfg, sym, synthetic.q0(n), steps)
    raw = c_bench.run_bench(exe, [sc], folder / "run", reps)
    summ = c_bench.summarize(raw)
    s = summ["scenarios"][cfg.robot]
    # the whole step per QP backend (run()), its instructions counted under callgrind
    run_exe = exe.with_name("tipqp_bench_run")
    runs = run_bench.summarize(
        run_bench.run_logs(run_exe, [sc], folder / "runs", reps),
        run_bench.callgrind_steps(run_exe, [sc], folder / "callgrind", cfg.robot),
    )
    backends = {}
    for b, per in runs["runs"].items():
        a = per[cfg.robot]["classes"]["all"]
        backends[b] = {
            "step": a["wall_us"],
            "instructions": a["instructions"],
            "iter_max": a["iterations"]["max"],
            # steps whose command did not come from a solved QP (scaled and relaxed ones did)
            "failed_steps": sum(
                c["steps"] for k, c in per[cfg.robot]["classes"].items() if k in ("safe", "least_tip", "other")
            ),
            "heap_calls": per[cfg.robot]["heap_calls_in_run"],
        }
    return {
        "joints_per_arm": n,
        "edges": k,
        "nq": cfg.nq,
        "ns": cfg.ns,
        "regen": regen,
        "compile": comp,
        "bench_link_s": build_s,
        "step": s["step"],
        "qp_function": s["qp_function"],
        "generated_functions": s["generated_functions"],
        "osqp_update": s["osqp_update"],
        "osqp_solve": s["osqp_solve"],
        "failed_steps": s["failed_steps"],
        "qp_iter_median": s["qp_iter_median"],
        "step_backend": summ["step_backend"],
        "casadi_c_bytes": sum(v["bytes"] for f, v in regen["files"].items() if f.endswith("_casadi.c")),
        "heap_allocations_in_steps": s["heap_allocations_in_steps"],
        "backends": backends,
        "qp_m": raw["meta"]["qp_m"],
        "p_nnz": raw["meta"]["p_nnz"],
        "a_nnz": raw["meta"]["a_nnz"],
    }


def fit_exponent(x, y) -> float:
    """Slope of log y against log x (least squares): y ~ x^slope."""
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])


def run_growth(work: Path, joints=JOINTS, edges=EDGES, steps: int = STEPS, reps: int = REPS, log=print) -> dict:
    work = Path(work)
    rows_j, rows_e = [], []
    for n in joints:
        log(f"growth: {n} joints per arm, {edges[0]} CSP edges")
        rows_j.append(one_robot(work, n, edges[0], steps, reps))
    for k in edges[1:]:
        log(f"growth: {joints[0]} joints per arm, {k} CSP edges")
        rows_e.append(one_robot(work, joints[0], k, steps, reps))
    rows_e = [r for r in rows_j if r["joints_per_arm"] == joints[0]] + rows_e

    def fits(rows, key):
        x = [r[key] for r in rows]
        metrics = {
            "step_median_us": [r["step"]["median_us"] for r in rows],
            "qp_function_median_us": [r["qp_function"]["median_us"] for r in rows],
            "osqp_update_median_us": [r["osqp_update"]["median_us"] for r in rows],
            "osqp_solve_median_us": [r["osqp_solve"]["median_us"] for r in rows],
            "qp_instructions": [r["regen"]["functions"]["qp"]["n_instructions"] for r in rows],
            "p_nnz": [r["p_nnz"] for r in rows],
            "a_nnz": [r["a_nnz"] for r in rows],
            "casadi_c_bytes": [r["casadi_c_bytes"] for r in rows],
            "generate_s": [r["regen"]["total_s"] for r in rows],
            "export_s": [r["regen"]["export_s"] for r in rows],
            "compose_s": [r["regen"]["compose_s"] for r in rows],
            "write_c_s": [r["regen"]["write_c_s"] for r in rows],
            "compile_casadi_s": [r["compile"]["casadi_c_s"] for r in rows],
        }
        for b in rows[0]["backends"]:
            metrics[f"step_median_us_{b}"] = [r["backends"][b]["step"]["median"] for r in rows]
            if rows[0]["backends"][b]["instructions"]:
                metrics[f"step_instructions_{b}"] = [r["backends"][b]["instructions"]["median"] for r in rows]
        return {"x": x, "metrics": metrics, "exponents": {m: fit_exponent(x, v) for m, v in metrics.items()}}

    return {"by_joints": {"rows": rows_j, **fits(rows_j, "nq")}, "by_edges": {"rows": rows_e, **fits(rows_e, "ns")}}


def plot(growth: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
    panels = [
        ("step_median_us", "step (us)"),
        ("casadi_c_bytes", "generated CasADi C (bytes)"),
        ("generate_s", "tipqp generate (s)"),
    ]
    for row, (key, xlabel) in enumerate((("by_joints", "nq (joints of the planner)"), ("by_edges", "CSP edges ns"))):
        g = growth[key]
        for col, (m, title) in enumerate(panels):
            ax = axes[row][col]
            ax.loglog(g["x"], g["metrics"][m], "o-", label=f"{m} (exp {g['exponents'][m]:.2f})")
            if m == "step_median_us":
                per_backend = tuple(k for k in g["metrics"] if k.startswith("step_median_us_"))
                for extra in ("qp_function_median_us", "osqp_update_median_us", "osqp_solve_median_us", *per_backend):
                    ax.loglog(g["x"], g["metrics"][extra], ".--", label=f"{extra} ({g['exponents'][extra]:.2f})")
            if m == "generate_s":
                ax.loglog(
                    g["x"],
                    g["metrics"]["compile_casadi_s"],
                    ".--",
                    label=f"compile_casadi_s ({g['exponents']['compile_casadi_s']:.2f})",
                )
            ax.set_xlabel(xlabel)
            ax.set_title(title)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
