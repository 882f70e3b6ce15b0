"""`tipqp run`: a scenario through the compiled planner (or the Python reference), log + figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import TipqpError
from ..interface import STATUS, is_solved
from ..runtime_build import require_fresh
from .figure import draw_figure, joint_groups, joint_limits, write_csv
from .output_dir import check_output, fresh_output
from .progress import ProgressBar, run_scenario_with_progress
from .scenario import Scenario, anchor_scenario, check_steps, parse_scenario
from .snapshots import Skeleton


def load_scenario_config(path: Path):
    from ..model.fields import Table, load_toml
    from ..model.planner_config import load_planner_config

    path = Path(path).resolve()
    sc = Table(load_toml(path), path).table("scenario")
    return load_planner_config((path.parent / sc.string("model")).resolve())


def run_compiled(
    sc: Scenario,
    lib: Path,
    input_hash: str | None = None,
    no_timing: bool = False,
    progress: bool | None = None,
    backend: str | None = None,
):
    """input_hash: the manifest's; a library compiled from other generated code is refused.
    backend: the QP solver ("osqp" | "daqp"); None keeps the library's default (planner.toml's)."""
    from ..runtime.binding import Planner, PlannerError, StaleLibraryError

    try:
        planner = Planner(lib)
    except PlannerError as exc:
        if exc.status is not None:
            raise
        # a library that does not match the binding (ABI, struct sizes): the user's build is stale
        raise TipqpError(lib, None, found=str(exc), hint=f"run `tipqp build --config {sc.cfg.file}`") from None
    with planner:  # frees the library's one planner slot however the run ends
        if input_hash is not None:
            try:
                planner.check_hash(input_hash)
            except StaleLibraryError as exc:
                raise TipqpError(
                    lib,
                    "TIPQP_MANIFEST_HASH",
                    f"{exc.expected[:16]} (input_hash of generated/{sc.cfg.robot}/manifest.json)",
                    f"{exc.found[:16]} (a library built from older generated code)",
                    hint=f"run `tipqp build --config {sc.cfg.file}`",
                ) from None
        if backend is not None:
            planner.set_backend(backend)
        # progress: None = a bar on stderr only when it is a TTY (progress.py); the log is unchanged.
        bar = ProgressBar(sc.n_steps, sc.name, enabled=progress)
        return run_scenario_with_progress(planner, sc, bar, no_timing=no_timing)


def run_reference(sc: Scenario, sym, man: dict, backend: str | None = None):
    """backend None: planner.toml's [solver] backend."""
    # imported here: it pulls in CasADi (2 s on a loaded 2-core VM), which a compiled run never needs
    from .reference_planner import ReferencePlanner

    settings = man["qp"]["osqp"]["settings"]
    return ReferencePlanner(sym.functions, sc.cfg, settings, backend=backend).run(sc)


def summarize(sc: Scenario, status, log: np.ndarray, cols: list[str], backend: str | None = None) -> dict:
    c = {n: i for i, n in enumerate(cols)}
    us = log[:, [c[f"u_{i + 1}"] for i in range(sc.cfg.ns)]]
    pos = log[:, [c[f"ee_pos_err_{e.suffix}"] for e in sc.cfg.end_effectors]]
    return {
        "status": "ok" if is_solved(status) else f"failed (status {int(status)})",
        # the QP solver the run used (tipqp run --backend, else planner.toml's [solver] backend)
        "backend": backend or sc.cfg.solver.get("backend", "osqp"),
        "task_relaxed_steps": int(np.sum(log[:, c["qp_status"]] == STATUS["TASK_RELAXED"])),
        "margin_low_steps": int(np.sum(log[:, c["qp_status"]] == STATUS["MARGIN_LOW"])),
        "task_scaled_steps": int(np.sum(log[:, c["qp_status"]] == STATUS["TASK_SCALED"])),
        "tip_unavoidable_steps": int(np.sum(log[:, c["qp_status"]] == STATUS["TIP_UNAVOIDABLE"])),
        "steps": int(len(log)),
        "max_u": float(us.max()),
        "max_ee_pos_err_m": float(pos.max()),
        "median_step_us": float(np.median(log[:, c["step_us"]])),
        "zmp_x_range": [float(log[:, c["zmp_x"]].min()), float(log[:, c["zmp_x"]].max())],
    }


def check_labels(cfg) -> None:
    """The joint suffixes label the figure's legends: refuse one matplotlib cannot typeset
    before anything is computed or written (it would fail after log.csv)."""
    from matplotlib.cbook import is_math_text
    from matplotlib.font_manager import FontProperties
    from matplotlib.mathtext import MathTextParser

    parser = MathTextParser("path")
    for i, s in enumerate(cfg.suffixes):
        if not is_math_text(s):
            continue
        try:
            parser.parse(s, 72, FontProperties())
        except ValueError:
            raise TipqpError(
                cfg.file,
                f"joints.suffixes[{i}]",
                "a suffix usable as a figure label (matplotlib mathtext between $ signs must parse)",
                repr(s),
            ) from None


def run_scenario(
    path: Path,
    out: Path,
    force: bool = False,
    steps: int | None = None,
    planner: str = "compiled",
    no_timing: bool = False,
    progress: bool | None = None,
    backend: str | None = None,
) -> dict:
    """backend: the QP solver of this run ("osqp" | "daqp"), over planner.toml's [solver] backend."""
    # Checked first: a refused --out must cost nothing and touch nothing.
    target = check_output(out, force)
    check_steps(steps)
    cfg = load_scenario_config(path)
    backend = backend or cfg.solver.get("backend", "osqp")
    check_labels(cfg)
    # the whole file checked before a build or the exporter: a typo in it costs no CMake run
    parsed = parse_scenario(path, n_steps=steps)
    man = require_fresh(cfg)
    if planner == "compiled":
        # only generated/<robot>/ and its library: the task anchor and the figure's end-effector
        # points from the generated fk in the library, never the symbolic model (the exporter)
        from ..runtime.library_fk import LibraryFk
        from ..runtime_build import build_for_config

        lib = build_for_config(cfg.file)
        fk = LibraryFk(lib, cfg.robot, cfg.nq, len(cfg.end_effectors))
        sc = anchor_scenario(parsed, fk)
        status, log, cols = run_compiled(sc, lib, man["input_hash"], no_timing, progress, backend)
    else:
        from ..symbolic.model import load_symbolic_model

        sym = load_symbolic_model(cfg)
        fk = sym.fk
        sc = anchor_scenario(parsed, fk)
        status, log, cols = run_reference(sc, sym, man, backend)
        if no_timing:
            log[:, cols.index("step_us")] = 0.0
    summary = summarize(sc, status, log, cols, backend)
    with fresh_output(out, target, force) as tmp:
        write_csv(log, cols, tmp / "log.csv")
        draw_figure(
            log,
            cols,
            sc.csp,
            tmp / "figure.png",
            sc.title or sc.name,
            skeleton=Skeleton(sc.cfg, fk),
            suffixes=sc.cfg.suffixes,
            groups=joint_groups(sc.cfg),
            limits=joint_limits(sc.cfg),
        )
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
