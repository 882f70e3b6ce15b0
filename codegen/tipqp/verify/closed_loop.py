"""The compiled planner against the Python reference planner over a whole scenario."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..scenario.run import load_scenario_config, run_compiled, run_reference
from ..runtime_build import require_fresh
from ..scenario.scenario import load_scenario
from ..symbolic.model import load_symbolic_model
from .checks import CheckResult


def compiled_vs_reference(scenario: Path, lib: Path, sym=None, steps: int = 100, tol: float = 1e-6) -> list[CheckResult]:
    cfg = load_scenario_config(scenario)
    man = require_fresh(cfg)
    sym = sym or load_symbolic_model(cfg)
    sc = load_scenario(scenario, fk=sym.fk, n_steps=steps)
    st_c, log_c, cols = run_compiled(sc, lib)
    st_r, log_r, cols_r = run_reference(sc, sym, man)
    n = min(len(log_c), len(log_r))
    if st_c != 0 or st_r != 0 or cols != cols_r or n < steps:
        return [CheckResult(f"closed loop {sc.name}: compiled vs reference", n, np.inf, tol, f"status compiled {st_c}, reference {st_r}")]
    idx = {c: i for i, c in enumerate(cols)}

    def dev(prefix):
        sel = [i for c, i in idx.items() if c.startswith(prefix)]
        return float(np.max(np.abs(log_c[:n, sel] - log_r[:n, sel])))

    return [
        CheckResult(f"closed loop {sc.name}: max |qd| deviation (rad/s)", n, dev("qd_"), tol),
        CheckResult(f"closed loop {sc.name}: max |u| deviation", n, dev("u_"), tol),
        CheckResult(f"closed loop {sc.name}: max |ZMP| deviation (m)", n, dev("zmp_"), tol),
    ]
