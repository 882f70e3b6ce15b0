"""`tipqp report`: the paper's four experiments and our centre-seeking scenario, run with the
compiled planner, their figures, and docs/experiments.md with the table of claims (claims.py).

The document is written from scratch on every call; its numbers come from this run only.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..paths import repo_root
from . import claims as cl
from .diagnose import infeasibility_reason, path_motion_exists
from .figure import draw_figure, write_csv
from .log_view import Run
from .progress import ProgressBar, run_scenario_with_progress
from .scenario import load_scenario
from .sweep import table_rows

# (key, scenario file, what the paper calls it)
EXPERIMENTS = [
    ("fig6", "fig6.toml", "Experiment 1 (fig. 6): reach x = 2 m, no TPC, no stability term"),
    ("fig7", "fig7.toml", "Experiment 2 (fig. 7): reach x = 2 m, TPC, lambda bell profile (lambda_m = 0.36)"),
    ("fig8", "fig8.toml", "Experiment 3 (fig. 8): end-effectors held, load m g + 200 t N, no TPC, no stability term"),
    ("fig9", "fig9.toml", "Experiment 4 (fig. 9): end-effectors held, load m g + 200 t N, TPC, lambda = 0.005 t/T"),
    ("center_seeking", "center_seeking.toml", "Section 4 (own scenario): end-effectors held, lambda = 0.02, TPC"),
    (
        "fig9_relaxed",
        "fig9_relaxed.toml",
        "Experiment 4 with tipqp's task-relaxing fallback (task.relax_weight = 1000)",
    ),
    ("fig9_posture", "fig9_posture.toml", "Experiment 4 with tipqp's posture term (posture.weight = 100), task hard"),
    # issue 14: where the TPC binds (own scenarios, not the paper's)
    ("static_no_tpc", "fig8_small_csp_no_tpc.toml", "Experiment 3's load on the small CSP (p1 x = 0.15 m), no TPC"),
    ("static_tpc", "binding_static_tpc.toml", "Experiment 3's load on the small CSP, with the TPC (lambda = 0)"),
    ("reach_no_tpc", "binding_reach_no_tpc.toml", "Reach x = 2 m in 7 s with 17 t N on each hand, no TPC"),
    ("reach_tpc", "binding_reach_tpc.toml", "Reach x = 2 m in 7 s with 17 t N on each hand, with the TPC"),
]

#: The crossing time of the static binding scenario without the TPC, from an independent model
#: (issue 14: the ZMP of the robot at rest under m g + 200 t N per hand reaches p1 at t = 1.702 s).
STATIC_CROSSING_S = 1.702


def run_all(scenario_dir: Path, sym, lib: Path, steps: int | None = None, progress: bool | None = None) -> dict:
    """Every scenario of EXPERIMENTS through one compiled planner (re-initialised per run)."""
    from ..runtime.binding import Planner

    planner = Planner(lib)
    runs = {}
    for key, fname, _ in EXPERIMENTS:
        sc = load_scenario(Path(scenario_dir) / fname, fk=sym.fk, n_steps=steps)
        planner.init()
        bar = ProgressBar(sc.n_steps, f"{key:>14}", enabled=progress)
        st, log, cols = run_scenario_with_progress(planner, sc, bar)
        run = Run(key, sc, int(st), log, cols)
        if not run.completed and run.ok_rows < len(run.log):
            run.failure_reason = infeasibility_reason(sym, run, run.ok_rows)
            run.no_path_motion = not path_motion_exists(sym, run, run.ok_rows)
        runs[key] = run
    return runs


def load_point_x(sym, q) -> float:
    """Mean x in C of the load frames (the seventh links' mass centres) at configuration q."""
    from .snapshots import to_pinocchio_q

    cfg = sym.cfg
    p, _ = sym.rigid_body["frames"](to_pinocchio_q(sym)(q))
    p = np.array(p)
    idx = [cfg.frames.index(ld.frame) for ld in cfg.loads]
    return float(p[0, idx].mean())


def static_zmp(sym, q) -> np.ndarray:
    """The ZMP of the robot at rest in configuration q: the ground projection of its mass centre."""
    from .snapshots import to_pinocchio_q

    return np.array(sym.rigid_body["com"](to_pinocchio_q(sym)(q))).reshape(-1)[:2]


def static_u(sym, run) -> np.ndarray:
    """Per logged step, max_j u_j of its configuration at rest (qd_prev = qd = 0) with its load:
    what the load alone does, without the motion's acceleration."""
    sc = run.sc
    q = run.cols_of([f"q_{s}" for s in sc.cfg.suffixes])
    z, csp = np.zeros(sc.cfg.nq), sc.csp.reshape(-1)
    mon = sym.functions["monitor"]
    return np.array([float(np.max(np.array(mon(q[k], z, z, sc.g_C, sc.load[k], csp)[0]))) for k in range(len(q))])


def binding_claims(runs: dict, sym) -> list[cl.Claim]:
    """Issue 14's claims of tipqp's own on the scenarios where the TPC binds."""
    r = runs
    return (
        cl.binding_no_tpc("static binding, no TPC (own)", r["static_no_tpc"], t_expected=STATIC_CROSSING_S)
        + cl.binding_tpc("static binding, TPC (own)", r["static_tpc"])
        + cl.binding_no_tpc(
            "dynamic binding, no TPC (own)", r["reach_no_tpc"], static_u=static_u(sym, r["reach_no_tpc"])
        )
        + cl.binding_tpc("dynamic binding, TPC (own)", r["reach_tpc"])
    )


def all_claims(runs: dict, sym) -> list[cl.Claim]:
    r = runs
    x7 = load_point_x(sym, r["fig8"].sc.q0)
    rc = r["center_seeking"]
    return (
        cl.exp1(r["fig6"])
        + cl.exp2_vs_1(r["fig7"], r["fig6"])
        + cl.exp3(r["fig8"], x7, float(sym.info["total_mass"]), g=-float(r["fig8"].sc.g_C[2]))
        + cl.exp4_vs_3(r["fig9"], r["fig8"])
        + cl.centre_seeking(rc, static_zmp(sym, rc.sc.q0))
        + cl.exp4_relaxed(r["fig9_relaxed"])
        + cl.exp4_posture(r["fig9_posture"], r["fig8"], r["fig9"])
        + binding_claims(r, sym)
    )


def write_report(
    md: Path,
    fig_dir: Path,
    runs: dict,
    claims: list,
    sym,
    log_dir: Path | None = None,
    sweep_points: list | None = None,
) -> None:
    """Figures into fig_dir, docs markdown into md (links relative to md's folder)."""
    from .snapshots import Skeleton

    fig_dir.mkdir(parents=True, exist_ok=True)
    skel = Skeleton(sym.cfg, sym.fk)
    for key, _, _ in EXPERIMENTS:
        run = runs[key]
        draw_figure(
            run.log,
            run.cols,
            run.sc.csp,
            fig_dir / f"{key}.png",
            run.sc.title or key,
            skeleton=skel,
            suffixes=run.sc.cfg.suffixes,
        )
        if log_dir is not None:
            (log_dir / key).mkdir(parents=True, exist_ok=True)
            write_csv(run.log, run.cols, log_dir / key / "log.csv")
    if log_dir is not None:
        (log_dir / "claims.json").write_text(json.dumps([asdict(c) for c in claims], indent=2) + "\n")
    md.write_text(render(md, fig_dir, runs, claims, sweep_points))


def _cell(text: str) -> str:
    """A markdown table cell: a bare | (as in |u|) would end the cell."""
    return text.replace("|", "\\|")


def _rel(path: Path, md: Path) -> str:
    return os.path.relpath(path, md.parent).replace(os.sep, "/")


def render(md: Path, fig_dir: Path, runs: dict, claims: list, sweep_points: list | None = None) -> str:
    held = sum(c.holds for c in claims)
    out = [
        "# The paper's experiments, reproduced with the compiled planner",
        "",
        "Written by `tipqp report` (do not edit by hand: it is regenerated from scratch). Every number",
        "below is measured on this run's logs by `codegen/tipqp/scenario/claims.py`; the criteria are",
        "stated next to each claim. A claim that does not hold is reported with the reason found, not",
        "tuned away. The settings are section 5's (initial configuration, l = h = 0.95, beta = gamma = 0.9,",
        "W, dt = 25 ms, the CSPs); the readings of its misprinted path law and lambda profile are",
        "docs/model.md's E4 and E5. Loads: m g + 200 t N on each seventh link, i.e. 200 t N on top of",
        "the link's own weight, at the link-7 mass centres.",
        "",
        "| key | scenario | steps solved | outcome |",
        "|---|---|---|---|",
    ]
    for key, fname, what in EXPERIMENTS:
        r = runs[key]
        outcome = (
            "all steps solved"
            if r.completed
            else f"stopped at t = {r.t[r.ok_rows]:.3f} s (status {int(r.col('qp_status')[r.ok_rows])})"
        )
        out.append(f"| {key} | `scenarios/{fname}`: {what} | {r.ok_rows} / {r.sc.n_steps} | {outcome} |")
    out += [
        "",
        f"## Claims ({held} of {len(claims)} hold)",
        "",
        "| experiment | the paper's claim | criterion | measured | holds |",
        "|---|---|---|---|---|",
    ]
    for c in claims:
        cells = [_cell(x) for x in (c.experiment, c.claim, c.criterion, c.measured)]
        out.append("| " + " | ".join(cells) + f" | {'**holds**' if c.holds else '**does not hold**'} |")
    notes = [c for c in claims if c.note]
    if notes:
        out += ["", "### Notes on the claims", ""]
        for c in notes:
            out.append(f"* **{c.experiment}, {c.claim}** ({'holds' if c.holds else 'does not hold'}): {c.note}.")
    out += [
        "",
        "## Figures",
        "",
        "Each figure has the paper's panels (a) wheel rates, (b) left and (c) right arm joint rates,",
        "(d) the norm of u, (e) the ZMP's x in C with the CSP's extent, (f) stick-figure snapshots from",
        "forward kinematics (trunk, arms, wheel spokes, CSP), plus a top view of the ZMP path in the CSP.",
        "",
    ]
    for key, fname, what in EXPERIMENTS:
        out += [
            f"### {what}",
            "",
            f"`tipqp run scenarios/{fname} --out out/{key}`",
            "",
            f"![{key}]({_rel(fig_dir / f'{key}.png', md)})",
            "",
        ]
    if sweep_points:
        out += [
            "## Lambda sweep (experiment 2)",
            "",
            "`tipqp sweep scenarios/fig7.toml --out DIR`: experiment 2 with its bell-shaped lambda profile",
            "rescaled to each peak value (0 = no stability term; the paper's lambda_m is 0.36), run in",
            "parallel, one planner per process. Rate norm = mean over the solved steps of sqrt(qd' W qd);",
            "margin = smallest distance of the ZMP to the CSP boundary.",
            "",
            "| lambda_m | steps solved | mean weighted rate norm | mean \\|u\\| (N m s) | max \\|u\\| (N m s) | min margin (mm) |",
            "|---|---|---|---|---|---|",
        ]
        out += table_rows(sweep_points)
        done = [p.lam for p in sweep_points if p.steps_solved == p.steps]
        out += [
            "",
            (
                f"Largest lambda_m of the grid that completes the 10 s: {max(done):g}. Larger values stop "
                "for the reason experiment 4 stops (see its note): a shoulder joint reaches its range limit "
                "faster than the acceleration limit can brake."
            )
            if done
            else "",
            "",
            f"![sweep]({_rel(fig_dir / 'sweep.png', md)})",
            "",
        ]
    return "\n".join(out) + "\n"


def report(
    md: Path | None = None,
    steps: int | None = None,
    progress: bool | None = None,
    work: Path | None = None,
    extra_claims=None,
) -> list:
    """extra_claims(runs, lib, input_hash) -> [Claim]: claims of a layer above this one on these
    runs (cli passes tipqp.sim.claims.report_claims, the MuJoCo replays, when MuJoCo is installed)."""
    from ..runtime_build import build_for_config, require_fresh
    from ..symbolic.model import load_symbolic_model
    from .run import load_scenario_config

    root = repo_root()
    md = Path(md) if md else root / "docs" / "experiments.md"
    cfg = load_scenario_config(root / "scenarios" / "fig6.toml")
    man = require_fresh(cfg)
    sym = load_symbolic_model(cfg)
    lib = build_for_config(cfg.file)
    runs = run_all(root / "scenarios", sym, lib, steps=steps, progress=progress)
    claims = all_claims(runs, sym)
    if extra_claims is not None:
        claims += extra_claims(runs, lib, man["input_hash"])
    from .sweep import DEFAULT_LAMBDAS
    from .sweep import sweep as run_lambda_sweep

    fig_dir = md.parent / "experiments"
    pts = run_lambda_sweep(root / "scenarios" / "fig7.toml", fig_dir, DEFAULT_LAMBDAS, steps=steps, progress=progress)
    write_report(md, fig_dir, runs, claims, sym, log_dir=Path(work) if work else None, sweep_points=pts)
    return claims
