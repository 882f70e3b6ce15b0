"""The C bench program (runtime/bench/): build it, feed it scenarios, read its records."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np

from ..build import generated_sources, osqp_include_dirs
from ..cmake_build import cmake_build, parallel_jobs
from ..errors import TipqpError
from ..paths import repo_root
from .stats import summary

COLS = [
    "rep",
    "k",
    "status",
    "iter",
    "allocs",
    "step_ns",
    "fk_ns",
    "qp_ns",
    "monitor_ns",
    "update_ns",
    "solve_ns",
    "max_viol",
]


def build_bench(generated_dir: Path, build_dir: Path, casadi_object: Path | None = None) -> Path:
    """Configure + build runtime/bench against generated_dir; returns the tipqp_bench binary.
    casadi_object: an already compiled tipqp_<robot>_casadi.o to link instead of compiling it."""
    generated_dir, build_dir = Path(generated_dir).resolve(), Path(build_dir).resolve()
    src = repo_root() / "runtime" / "bench"
    obj = str(Path(casadi_object).resolve()) if casadi_object else ""
    casadi_sources, osqp_sources = generated_sources(generated_dir, generated_dir.name)
    cmake_build(
        src,
        build_dir,
        [
            f"-DTIPQP_GENERATED_DIR={generated_dir}",
            f"-DTIPQP_BENCH_CASADI_OBJECT={obj}",
            "-DTIPQP_CASADI_SOURCES=" + ";".join(casadi_sources),
            "-DTIPQP_OSQP_SOURCES=" + ";".join(osqp_sources),
            "-DTIPQP_OSQP_INCLUDE_DIRS=" + ";".join(osqp_include_dirs(generated_dir)),
        ],
        what="the bench",
        where=generated_dir,
        jobs=parallel_jobs(),
    )
    exe = build_dir / "tipqp_bench"
    if not exe.is_file():
        raise TipqpError(build_dir, expected="tipqp_bench after the build", found="no binary")
    return exe


def scenario_arrays(sc) -> list:
    """q0, base0, g_C, csp, lambda, load, ee_ref_p, ee_ref_R: the arrays of tipqp_scenario in its
    order, as bench.c and run_bench.c read them after their headers."""
    ref_R = np.asarray(sc.ee_ref_R, dtype=float).transpose(0, 1, 3, 2).reshape(-1)  # column-major blocks
    return [
        sc.q0,
        sc.base0,
        sc.g_C,
        np.asarray(sc.csp).reshape(-1),
        sc.lam,
        np.asarray(sc.load).reshape(-1),
        np.asarray(sc.ee_ref_p).reshape(-1),
        ref_R,
    ]


def scenario_doubles(sc) -> np.ndarray:
    """One scenario in the layout bench.c parses (header, then tipqp_scenario's arrays)."""
    cfg = sc.cfg
    head = [cfg.nq, cfg.ns, len(cfg.end_effectors), len(cfg.loads), sc.n_steps, 1.0 if sc.tpc_on else 0.0]
    parts = [head + [sc.task_gain], *scenario_arrays(sc)]
    return np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])


def run_bench(exe: Path, scenarios: list, workdir: Path, reps: int) -> dict:
    """Run tipqp_bench on the scenarios (interleaved per repetition); returns records and QP dumps."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    blob = np.concatenate([[float(len(scenarios))]] + [scenario_doubles(s) for s in scenarios])
    blob.astype("<f8").tofile(workdir / "input.bin")
    subprocess.run([str(exe), str(workdir / "input.bin"), str(workdir), str(reps)], check=True)
    meta = json.loads((workdir / "meta.json").read_text())
    out = {"meta": meta, "scenarios": []}
    n, m, pn, an = meta["qp_n"], meta["qp_m"], meta["p_nnz"], meta["a_nnz"]
    per = pn + n + an + 2 * m + n
    for i, sc in enumerate(scenarios):
        rec = np.fromfile(workdir / f"steps_{i}.bin", dtype="<f8").reshape(-1, len(COLS))
        qps = np.fromfile(workdir / f"qps_{i}.bin", dtype="<f8").reshape(-1, per)
        cuts = np.cumsum([pn, n, an, m, m])
        Px, qlin, Ax, l, u, x = np.split(qps, cuts, axis=1)
        out["scenarios"].append(
            {"name": sc.name, "rec": rec, "qps": {"Px": Px, "q": qlin, "Ax": Ax, "l": l, "u": u, "x": x}}
        )
    return out


def summarize(res: dict) -> dict:
    """Per scenario: step and part statistics, allocation count, QP status."""
    c = {name: i for i, name in enumerate(COLS)}
    meta = res["meta"]
    out = {
        "alloc_self_test": int(meta["alloc_self_test"]),
        "reps": int(meta["reps"]),
        "memory_size_bytes": int(meta["memory_size"]),
        # the backend step() ran; osqp_update/osqp_solve time OSQP alone on the same QPs either way
        "step_backend": str(meta["step_backend"]),
        "scenarios": {},
    }
    allrec = []
    for s in res["scenarios"]:
        r = s["rec"]
        allrec.append(r)
        us = lambda col, r=r: r[:, c[col]] / 1e3  # noqa: E731
        out["scenarios"][s["name"]] = {
            "steps": int(len(r)),
            "failed_steps": int(np.count_nonzero(r[:, c["status"]] != 0)),
            "heap_allocations_in_steps": int(r[:, c["allocs"]].sum()),
            "qp_iter_median": float(np.median(r[:, c["iter"]])),
            "qp_iter_max": int(r[:, c["iter"]].max()),
            "max_row_violation": float(r[:, c["max_viol"]].max()),
            "step": summary(us("step_ns")),
            "fk": summary(us("fk_ns")),
            "qp_function": summary(us("qp_ns")),
            "monitor": summary(us("monitor_ns")),
            "generated_functions": summary(us("fk_ns") + us("qp_ns") + us("monitor_ns")),
            "osqp_update": summary(us("update_ns")),
            "osqp_solve": summary(us("solve_ns")),
        }
        # the step time has discrete levels by iteration count (OSQP also checks termination every
        # few iterations); the spread at the most common count is what the machine adds on top
        it = r[:, c["iter"]]
        vals, counts = np.unique(it, return_counts=True)
        modal = vals[np.argmax(counts)]
        out["scenarios"][s["name"]]["step_at_modal_iter"] = dict(summary(us("step_ns")[it == modal]), iter=float(modal))
        out["scenarios"][s["name"]]["iter_histogram"] = {str(int(v)): int(n) for v, n in zip(vals, counts)}
    r = np.vstack(allrec)
    out["all"] = {
        "steps": int(len(r)),
        "step": summary(r[:, c["step_ns"]] / 1e3),
        "heap_allocations_in_steps": int(r[:, c["allocs"]].sum()),
    }
    return out
