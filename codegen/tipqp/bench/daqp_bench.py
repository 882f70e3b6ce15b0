"""`python -m tipqp.bench.daqp_bench --docs docs/benchmarks.md`: the DAQP backend
(runtime/src/qp_daqp.c, not wired into step() yet) against OSQP on the QPs the Python reference
planner solves in experiments 2 and 4 (fig7, fig9: posture, stopping at its infeasible QP) and
in binding_static_tpc (a tip-over row active in most steps): instructions per QP under callgrind, which machine load does not move, and wall time,
warm-started and cold. Writes (or replaces) the section SECTION of the docs file.

OSQP is the reference planner's own solver (the osqp wheel, the manifest's settings, warm-started,
P, A, q, l, u updated every step as the runtime does); its instructions are those of
osqp_update_data_mat/vec and osqp_solve, DAQP's those of tipqp_daqp_solve (forming the LDP from
the data included; copying the data into the workspace is not)."""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from . import doc_sections

SECTION = "## DAQP backend alone, on the reference planner's QPs"
SCENARIOS = ("fig7", "fig9", "binding_static_tpc")
COMMAND = "python -m tipqp.bench.daqp_bench --docs docs/benchmarks.md"
OSQP_TOGGLES = ("osqp_update_data_vec", "osqp_update_data_mat", "osqp_solve")


def dump(work: Path) -> dict:
    """Each scenario's reference QPs: the DAQP driver's file and the OSQP replay's npz."""
    from ..model.planner_config import load_planner_config
    from ..paths import repo_root
    from ..runtime_build import generated_dir
    from ..scenario.qp_layout import QPLayout
    from ..scenario.scenario import load_scenario
    from ..symbolic.model import load_symbolic_model
    from .daqp_lib import write_qps
    from .daqp_qps import daqp_form, reference_qps

    cfg = load_planner_config(repo_root() / "scenarios" / "omms" / "planner.toml")
    sym = load_symbolic_model(cfg, work / "export")
    man = json.loads((generated_dir(cfg) / "manifest.json").read_text())
    settings = man["qp"]["osqp"]["settings"]
    out = {"settings": settings, "input_hash": man.get("input_hash", "")[:16], "scenarios": {}}
    for name in SCENARIOS:
        sc = load_scenario(repo_root() / "scenarios" / f"{name}.toml", fk=sym.fk)
        qps, status = reference_qps(sc, sym, settings)
        L = QPLayout.of(cfg)
        d = [daqp_form(q, L) for q in qps]
        write_qps(work / f"{name}.bin", d)
        np.savez(
            work / f"{name}.npz",
            layout=np.array([L.nq, L.ns, L.nt]),  # osqp_replay eliminates s (osqp_form.py)
            **{key: np.array([getattr(q, key) for q in qps]) for key in ("P", "q", "A", "l", "u", "x_ref")},
        )
        # a tip-over row active: the command's own u_j within 1e-7 of its (tightened) s bound
        active = sum(bool(np.any(np.abs(L.tpc_excess(q.A, q.l, q.u, q.x_ref[L.qd])) <= 1e-7)) for q in qps)
        out["scenarios"][name] = {"qps": len(qps), "status": status, "tpc_active_steps": active}
    return out


def osqp_replay(npz: Path, settings: dict) -> list[tuple[float, int, int]]:
    """The QPs in order through one OSQP object (update + warm-started solve, s eliminated, as the
    reference planner does: osqp_settings.replay); per QP (OSQP's update + solve time in us,
    iterations, status)."""
    from .osqp_settings import replay

    r = replay(npz, settings)
    return [(float(t), int(i), int(st)) for t, i, st in zip(r["us"], r["iter"], r["status"], strict=True)]


def callgrind(cmd: list[str], toggles: tuple[str, ...], out: Path) -> int:
    """Instructions executed inside the toggled functions (inclusive) over the whole command."""
    vg = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", *[f"--toggle-collect={t}" for t in toggles]]
    subprocess.run([*vg, *cmd], check=True, capture_output=True)
    m = re.search(r"^summary:\s+(\d+)", out.read_text(), re.M)
    if m is None:
        raise RuntimeError(f"{out}: no callgrind summary line")
    return int(m.group(1))


def _stats(v) -> dict:
    v = np.asarray(v, dtype=float)
    return {"median": float(np.median(v)), "p99": float(np.percentile(v, 99)), "max": float(v.max())}


def measure(work: Path, reps: int) -> dict:
    from .daqp_lib import build_driver, run_driver

    res = dump(work)
    exe = build_driver(work / "driver")
    for name, r in res["scenarios"].items():
        qfile = work / f"{name}.bin"
        n = r["qps"]
        for mode in ("warm", "cold"):
            d = run_driver(exe, qfile, mode, reps)
            ins = callgrind([str(exe), str(qfile), mode, "1"], ("tipqp_daqp_solve",), work / f"cg-{name}-{mode}.out")
            r[f"daqp_{mode}"] = {
                "instructions_per_qp": ins / n,
                "time_us": _stats(d.median_ns / 1e3),
                "iter": {"median": float(np.median(d.iter)), "max": int(d.iter.max())},
                "failed": int(np.sum(d.status != 0)),
                "allocs": d.allocs,
            }
        runs = [osqp_replay(work / f"{name}.npz", res["settings"]) for _ in range(max(1, reps // 4))]
        t = np.median(np.array([[x[0] for x in run] for run in runs]), axis=0)
        it = np.array([x[1] for x in runs[0]])
        cmd = [sys.executable, "-m", "tipqp.bench.daqp_bench", "--osqp-replay", str(work / f"{name}.npz")]
        cmd += ["--settings", json.dumps(res["settings"])]
        ins = callgrind(cmd, OSQP_TOGGLES, work / f"cg-{name}-osqp.out")
        r["osqp_warm"] = {
            "instructions_per_qp": ins / n,
            "time_us": _stats(t),
            "iter": {"median": float(np.median(it)), "max": int(it.max())},
            "failed": int(sum(x[2] != 1 for x in runs[0])),
        }
    res["reps"] = reps
    res["machine"] = {
        "cpu": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "load_average_1_5_15": list(os.getloadavg()),
    }
    return res


def _f(x: float) -> str:
    return f"{x:.3g}" if x < 1000 else f"{x / 1000:.1f}k"


def markdown(res: dict) -> str:
    lines = [
        SECTION,
        "",
        f"Measured with `{COMMAND}` (replaces this section only; about 12 min on the shared VM). The QPs are those the Python "
        f"reference planner solves, all steps (generated code `{res['input_hash']}`): the backend's C "
        "(`runtime/src/qp_daqp.c`, DAQP 0.11.0 built by `.ci/build-daqp`, both -O2) driven by "
        "`runtime/bench/daqp_driver.c`, against the reference planner's OSQP (the osqp wheel at the "
        "manifest's settings: eps 1e-10, termination check every 25 iterations; P, A, q, l, u updated each "
        "step, warm-started, with s substituted as the runtime's OSQP). The QP is the diagonal form as the "
        "generated function gives it (x = [qd; s], n = nq + ns; the task and coupling rows DAQP's equalities, "
        "the rate and s bounds its simple bounds), at every lambda: where lambda = 0 (binding_static_tpc) the "
        "runtime's glue hands DAQP the form with s substituted instead (whole runs above), while here DAQP "
        "meets the zero s block with its semi-proximal iterations. "
        "Instructions: callgrind, inclusive, of `tipqp_daqp_solve` (forming DAQP's LDP from the data "
        "included) and of `osqp_update_data_mat/vec` + `osqp_solve`. Times: median over "
        f"{res['reps']} passes per QP (OSQP: its update and solve clocks), then the median, p99 and max over "
        "the QPs. Heap calls of DAQP and the backend after assign (malloc, calloc, realloc, free wrapped with "
        "ld --wrap) in parentheses; failed: QPs without a solution (fig9's last one, primal infeasible for "
        "both solvers, where the runtime stops too).",
        "",
        "| scenario | solver | instructions / QP | median us | p99 us | max us | iterations median / max | failed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, r in res["scenarios"].items():
        for key, label in (("daqp_warm", "DAQP warm"), ("daqp_cold", "DAQP cold"), ("osqp_warm", "OSQP warm")):
            s = r[key]
            alloc = f" ({s['allocs']} heap calls)" if "allocs" in s else ""
            lines.append(
                f"| {name} ({r['qps']} QPs, TPC active in {r['tpc_active_steps']}) | {label}{alloc} | "
                f"{_f(s['instructions_per_qp'])} | {s['time_us']['median']:.2f} | {s['time_us']['p99']:.2f} | "
                f"{s['time_us']['max']:.2f} | {s['iter']['median']:g} / {s['iter']['max']} | {s['failed']} |"
            )
    la = res["machine"]["load_average_1_5_15"]
    ratio = ", ".join(
        f"{r['osqp_warm']['instructions_per_qp'] / r['daqp_warm']['instructions_per_qp']:.1f}x ({name})"
        for name, r in res["scenarios"].items()
    )
    lines += [
        "",
        f"OSQP's instructions over warm DAQP's: {ratio}. H is diagonal in every QP, so DAQP forms its "
        "least-distance problem without a Cholesky factorisation (before the diagonal form, fig7's dense H "
        "took 70.4k instructions per QP in this bench); at lambda = 0 the proximal iterations cost the "
        "difference between binding_static_tpc's and fig7's count.",
        "",
        f"Machine: {res['machine']['cpu']}, {res['machine']['cores']} logical cores, load average "
        f"{la[0]:.1f}, {la[1]:.1f}, {la[2]:.1f} at the end (the wall times move with it, the instruction "
        "counts do not). Accuracy on the same QPs is a test, not a measurement here "
        "(`tests/test_daqp_backend.py`: task residual <= 1e-9, u_j <= 0 and the bounds exact, KKT).",
        "",
    ]
    return "\n".join(lines)


def replace_section(path: Path, text: str) -> None:
    """SECTION of the Markdown file replaced by text (appended when absent); the rest kept."""
    doc_sections.replace_section(path, SECTION, text)


def kept_section(path: Path) -> str:
    """The file's SECTION as it is ('' when absent): `tipqp bench --docs` rewrites the rest."""
    return doc_sections.kept_section(path, SECTION)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tipqp.bench.daqp_bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--docs", help="Markdown file whose DAQP section is written (docs/benchmarks.md)")
    ap.add_argument("--json", help="write the measurements as JSON")
    ap.add_argument("--reps", type=int, default=40, help="passes over the QPs for the wall times")
    ap.add_argument("--work", help="scratch folder (default: a temporary one under .build/)")
    ap.add_argument("--osqp-replay", help=argparse.SUPPRESS)
    ap.add_argument("--settings", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.osqp_replay:  # the OSQP side under callgrind
        osqp_replay(Path(a.osqp_replay), json.loads(a.settings))
        return 0
    from ..paths import repo_root

    work = Path(a.work) if a.work else repo_root() / ".build" / "daqp-bench"
    if not a.work and work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True, exist_ok=True)
    res = measure(work, a.reps)
    text = markdown(res)
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1) + "\n")
    if a.docs:
        replace_section(Path(a.docs), text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
