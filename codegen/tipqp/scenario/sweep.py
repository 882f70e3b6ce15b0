"""`tipqp sweep`: the trade-off that the paper tuned lambda for by trial and error.

For each lambda value the scenario runs with its lambda profile rescaled to that peak (a
scenario without a stability term gets a constant lambda), and three figures are measured:
the mean weighted joint-rate norm sqrt(qd' W qd), the mean and largest norm of u, and the
smallest distance of the ZMP to the CSP boundary. The runs are spread over the machine's
cores with processes: OSQP's embedded workspace is static per loaded library, so each worker
process loads its own planner.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .log_view import Run, margin

DEFAULT_LAMBDAS = (0.0, 0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.36, 0.5, 0.75, 1.0)


@dataclass
class SweepPoint:
    lam: float
    steps_solved: int
    steps: int
    rate_norm: float  # mean over solved steps of sqrt(qd' W qd) (rad/s, weighted)
    u_mean: float  # N m s
    u_max: float
    margin_min_mm: float  # smallest ZMP distance to the CSP boundary
    stop_status: int = 0  # qp_status of the first failing step (0: none failed)
    stop_joints: str = ""  # joints whose eq. 31-33 rate bounds contradict each other at that step


def scaled(sc, lam_value: float):
    """The scenario with its lambda profile rescaled to peak lam_value (constant if it has none)."""
    peak = float(np.max(sc.lam)) if len(sc.lam) else 0.0
    lam = sc.lam * (lam_value / peak) if peak > 0 else np.full(sc.n_steps, lam_value)
    return replace(sc, lam=np.asarray(lam, dtype=float))


def joints_at_limit(r: Run, row: int, tol: float = 1e-3) -> list[str]:
    """Joints within tol rad of their scaled range limit at `row` (where a stopped run stands)."""
    cfg = r.sc.cfg
    q = r.cols_of([f"q_{s}" for s in cfg.suffixes])[row]
    near = (np.abs(q - cfg.q_lo) < tol) | (np.abs(cfg.q_hi - q) < tol)
    return [s for s, hit in zip(cfg.suffixes, near) if hit]


def measure(sc, status, log, cols, lam_value: float) -> SweepPoint:
    r = Run(sc.name, sc, int(status), log, cols)
    n = r.ok_rows
    qd = r.cols_of([f"qd_{s}" for s in sc.cfg.suffixes])[:n]
    W = np.asarray(sc.cfg.W, dtype=float).reshape(-1)
    rate = np.sqrt(np.einsum("kj,j,kj->k", qd, W, qd)) if n else np.zeros(1)
    un = r.col("u_norm")[:n] if n else np.zeros(1)
    m = margin(r.zmp_xy[:n], sc.csp) if n else np.zeros(1)
    stop = int(r.col("qp_status")[n]) if n < len(log) else 0
    joints = " ".join(joints_at_limit(r, n)) if n < len(log) else ""
    return SweepPoint(
        lam_value,
        n,
        sc.n_steps,
        float(rate.mean()),
        float(un.mean()),
        float(un.max()),
        float(m.min() * 1e3),
        stop,
        joints,
    )


_worker = {}


def _init(lib: str) -> None:
    from ..runtime.binding import Planner

    _worker["planner"] = Planner(Path(lib))


def _one(job) -> SweepPoint:
    value, sc = job
    p = _worker["planner"]
    p.init()
    status, log, cols = p.run_scenario(sc)
    return measure(sc, status, log, cols, value)


def run_sweep(sc, lib: Path, lambdas, processes: int | None = None, progress=None) -> list[SweepPoint]:
    """One process per core (default os.cpu_count()); results in the order of `lambdas`."""
    jobs = [(float(v), scaled(sc, float(v))) for v in lambdas]
    procs = max(1, min(processes or os.cpu_count() or 1, len(jobs)))
    out = []
    with mp.get_context("fork").Pool(procs, initializer=_init, initargs=(str(lib),)) as pool:
        for i, pt in enumerate(pool.imap(_one, jobs)):
            out.append(pt)
            if progress is not None:
                progress.update(i + 1)
    if progress is not None:
        progress.close()
    return out


def write_table(
    points: list[SweepPoint], path: Path, title: str, posture_weight: float = 0.0, limit_weight: float = 0.0
) -> None:
    lines = [
        f"# Lambda sweep: {title}",
        "",
        "Written by `tipqp sweep`. lambda = peak of the scenario's lambda profile (rescaled); "
        "rate norm = mean of sqrt(qd' W qd) over the solved steps; margin = smallest distance of the "
        f"ZMP to the CSP boundary. Posture weight (docs/model.md M13): {posture_weight:g}; "
        f"limit weight (M14): {limit_weight:g}.",
        "",
        "| lambda | steps solved (status of the failing step) | mean weighted rate norm | mean \\|u\\| (N m s) | max \\|u\\| (N m s) | min margin (mm) |",
        "|---|---|---|---|---|---|",
    ]
    path.write_text("\n".join(lines + table_rows(points)) + "\n")


def table_rows(points: list[SweepPoint]) -> list[str]:
    """The markdown rows of the sweep table (sweep.md and the report's lambda-sweep section)."""
    return [
        f"| {p.lam:g} | {p.steps_solved} / {p.steps}{_stop(p)} | {p.rate_norm:.4f} | {p.u_mean:.4f} | "
        f"{p.u_max:.4f} | {p.margin_min_mm:.2f} |"
        for p in points
    ]


def _stop(p: SweepPoint) -> str:
    if not p.stop_status:
        return ""
    return f" (status {p.stop_status}" + (f"; rate bounds of {p.stop_joints} contradict" if p.stop_joints else "") + ")"


def write_csv(points: list[SweepPoint], path: Path) -> None:
    with open(path, "w") as fh:
        fh.write("lambda,steps_solved,steps,rate_norm,u_mean,u_max,margin_min_mm,stop_status\n")
        for p in points:
            fh.write(
                f"{p.lam!r},{p.steps_solved},{p.steps},{p.rate_norm!r},{p.u_mean!r},{p.u_max!r},{p.margin_min_mm!r},{p.stop_status}\n"
            )


def plot(
    points: list[SweepPoint], path: Path, title: str, posture_weight: float = 0.0, limit_weight: float = 0.0
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [p.rate_norm for p in points]
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    for ax, y, lab in (
        (a, [p.u_mean for p in points], "mean |u| (N m s)"),
        (b, [p.margin_min_mm for p in points], "min ZMP distance to the CSP boundary (mm)"),
    ):
        ax.plot(x, y, "o-", color="tab:blue")
        for p, xi, yi in zip(points, x, y):
            ax.annotate(
                f"{p.lam:g}" + ("" if p.steps_solved == p.steps else " (stopped)"),
                (xi, yi),
                fontsize=7,
                xytext=(3, 3),
                textcoords="offset points",
            )
        ax.set_xlabel("mean weighted joint-rate norm sqrt(qd' W qd)")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    extra = (f", posture weight {posture_weight:g}" if posture_weight else "") + (
        f", limit weight {limit_weight:g}" if limit_weight else ""
    )
    fig.suptitle(f"lambda trade-off: {title} (labels: lambda{extra})")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def sweep(
    scenario: Path,
    out: Path,
    lambdas,
    processes: int | None = None,
    steps: int | None = None,
    progress: bool | None = None,
    posture_weight: float | None = None,
    limit_weight: float | None = None,
) -> list[SweepPoint]:
    """posture_weight, limit_weight: override the scenario's [posture] / [limit_avoidance] weight in
    every run (None: keep it)."""
    from ..runtime.library_fk import LibraryFk
    from ..runtime_build import build_for_config, require_fresh
    from .progress import ProgressBar
    from .run import load_scenario_config
    from .scenario import anchor_scenario, parse_scenario

    cfg = load_scenario_config(scenario)
    # the whole file is checked before the library is built; the sweep needs only generated/<robot>/
    # and its library (the anchor comes from the generated fk, as in `tipqp run`)
    parsed = parse_scenario(scenario, n_steps=steps)
    require_fresh(cfg)
    lib = build_for_config(cfg.file)
    sc = anchor_scenario(parsed, LibraryFk(lib, cfg.robot, cfg.nq, len(cfg.end_effectors)))
    if posture_weight is not None:
        sc = replace(sc, posture_weight=float(posture_weight))
    if limit_weight is not None:
        sc = replace(sc, limit_weight=float(limit_weight))
    pts = run_sweep(sc, lib, lambdas, processes, ProgressBar(len(lambdas), "sweep", enabled=progress))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    title = sc.title or sc.name
    write_csv(pts, out / "sweep.csv")
    write_table(pts, out / "sweep.md", title, sc.posture_weight, sc.limit_weight)
    plot(pts, out / "sweep.png", title, sc.posture_weight, sc.limit_weight)
    return pts
