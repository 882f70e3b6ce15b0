"""The compiled planner against the Python reference planner over a whole scenario, every QP
solution checked without the solver, and the paper's left invariance on the compiled planner."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from ..interface import is_solved
from ..scenario.frames import rz
from ..scenario.joint_units import is_linear
from ..scenario.run import run_compiled, run_reference
from ..scenario.scenario import load_scenario
from .checks import CheckResult
from .qp_solutions import check_qp_solutions


def _cols(cols, prefix):
    return [i for i, c in enumerate(cols) if c.startswith(prefix)]


def compiled_vs_reference(
    scenario: Path,
    lib: Path,
    sym,
    man: dict | None = None,
    steps: int | None = None,
    tol: float = 1e-6,
    check_solutions: bool = True,
    backend: str | None = None,
) -> list[CheckResult]:
    """steps None: the whole scenario. man: the manifest of the generated code lib was built from
    (default: generated/<robot>/manifest.json, refused when stale). backend: the QP solver both
    planners run ("osqp" | "daqp"; None: planner.toml's), named in every row."""
    sc = load_scenario(scenario, fk=sym.fk, n_steps=steps)
    if man is None:
        from ..runtime_build import require_fresh

        man = require_fresh(sc.cfg)
    backend = backend or sc.cfg.solver.get("backend", "osqp")
    label = f"{sc.name} [{backend}]"
    st_c, log_c, cols = run_compiled(sc, lib, backend=backend)
    st_r, log_r, cols_r = run_reference(sc, sym, man, backend)
    n = min(len(log_c), len(log_r))
    missing = sorted(set(cols_r) - set(cols))
    if missing:
        return [
            CheckResult(f"closed loop {label}: compiled vs reference", n, np.inf, tol, f"log columns missing {missing}")
        ]
    # Compare every step both planners logged: warnings included (MARGIN_LOW, TASK_RELAXED,
    # TASK_SCALED: the steps at the edge of stability are the ones that matter), and the fault
    # steps too, whose safe or least-tip commands both planners compute the same way (with
    # continue_on_fault both go on; without it both stop at the fault). What must hold is that they
    # agree, step by step, on the status as well.
    stat_c, stat_r = log_c[:, cols.index("qp_status")], log_r[:, cols_r.index("qp_status")]
    ok_c = is_solved(stat_c)
    n_ok = n
    differ = int(np.sum(stat_c[:n] != stat_r[:n])) + abs(len(log_c) - len(log_r))
    unsolved = int(np.sum(~ok_c[:n]))

    def dev(prefix):
        # Columns matched by name: the runtime's log may carry extra columns.
        names = [cols_r[i] for i in _cols(cols_r, prefix)]
        a = log_c[:n_ok, [cols.index(m) for m in names]]
        b = log_r[:n_ok, [cols_r.index(m) for m in names]]
        return float(np.max(np.abs(a - b), initial=0.0))

    out = [
        CheckResult(
            f"closed loop {label}: steps whose status differs between the planners",
            sc.n_steps,
            float(differ),
            0.0,
            f"run status compiled {st_c} after {len(log_c)} steps, reference {st_r} after {len(log_r)} steps; "
            f"{unsolved} of the {n} compared steps not solved (fault commands compared too)",
        ),
        CheckResult(
            f"closed loop {label}: compiled vs reference, max |qd| deviation "
            f"({'rad/s, m/s' if any(map(is_linear, sc.cfg.joint_types)) else 'rad/s'})",
            n_ok,
            dev("qd_"),
            tol,
        ),
        CheckResult(f"closed loop {label}: compiled vs reference, max |u| deviation (N m s)", n_ok, dev("u_"), tol),
        CheckResult(f"closed loop {label}: compiled vs reference, max |ZMP| deviation (m)", n_ok, dev("zmp_"), tol),
    ]
    if check_solutions:
        n_sol = next((k for k in range(len(log_c)) if not ok_c[k]), len(log_c))
        out += check_qp_solutions(sc, sym, man["qp"]["osqp"]["settings"], log_c[:n_sol], cols, label=label)
    return out


def moved_world(sc, yaw: float, offset) -> object:
    """The same scenario seen from a world frame rotated by yaw about the vertical and shifted:
    the start pose and the task reference are transformed, nothing else."""
    Rz = rz(yaw)
    t = np.array([offset[0], offset[1], 0.0])
    b = sc.base0
    xy = Rz @ np.array([b[0], b[1], 0.0]) + t
    base0 = np.array([xy[0], xy[1], b[2] + yaw])
    ref_p = np.einsum("ij,nej->nei", Rz, sc.ee_ref_p) + t
    ref_R = np.einsum("ij,nejk->neik", Rz, sc.ee_ref_R)
    return replace(sc, base0=base0, ee_ref_p=ref_p, ee_ref_R=ref_R)


def left_invariance(
    scenario: Path, lib: Path, sym, steps: int | None = 100, yaw: float = 2.1, offset=(3.0, -1.5), tol: float = 1e-6
) -> CheckResult:
    """Run the compiled planner in the original and in the moved world: joint rates, u and ZMP
    (all in C) must agree; the base pose must be the moved one."""
    sc = load_scenario(scenario, fk=sym.fk, n_steps=steps)
    st_a, log_a, cols = run_compiled(sc, lib)
    sc_b = moved_world(sc, yaw, offset)
    st_b, log_b, _ = run_compiled(sc_b, lib)
    n = min(len(log_a), len(log_b))
    if st_a != st_b or len(log_a) != len(log_b):
        return CheckResult(
            f"left invariance {sc.name}", n, np.inf, tol, f"run status {st_a} vs {st_b} in the moved world"
        )
    sel = _cols(cols, "qd_") + _cols(cols, "q_") + _cols(cols, "u_") + _cols(cols, "zmp_")
    worst = float(np.max(np.abs(log_a[:n, sel] - log_b[:n, sel])))
    c = {k: i for i, k in enumerate(cols)}
    pa = log_a[:n, [c["base_x"], c["base_y"]]]
    pb = log_b[:n, [c["base_x"], c["base_y"]]]
    moved = pa @ rz(yaw)[:2, :2].T + np.asarray(offset)
    worst = max(worst, float(np.max(np.abs(moved - pb))))
    yaw_err = np.angle(np.exp(1j * (log_b[:n, c["base_yaw"]] - log_a[:n, c["base_yaw"]] - yaw)))
    worst = max(worst, float(np.max(np.abs(yaw_err))))
    return CheckResult(
        f"left invariance {sc.name}: world rotated {np.degrees(yaw):.0f} deg + shifted, compiled planner",
        n,
        worst,
        tol,
        "q, qd, u, ZMP in C and the moved base pose",
    )
