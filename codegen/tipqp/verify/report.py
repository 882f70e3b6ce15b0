"""`tipqp verify`: run every cross-check, print a table, optionally write JSON; non-zero if any fails."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..generate.manifest import input_record, read_manifest
from ..model.planner_config import load_planner_config
from ..paths import build_dir
from ..runtime_build import generated_dir
from ..symbolic.model import load_symbolic_model
from . import checks
from .c_functions import compile_generated


def freshness(cfg) -> checks.CheckResult:
    man = read_manifest(generated_dir(cfg) / "manifest.json") or {}
    want = input_record(cfg)["input_hash"]
    ok = man.get("input_hash") == want
    detail = "manifest hash matches the model files" if ok else f"STALE: run `tipqp generate --config {cfg.file}`"
    return checks.CheckResult("freshness: manifest hash vs model files", 1, 0.0 if ok else 1.0, 0.0, detail)


def all_checks(cfg, samples: int, closed_loop_scenario: Path | None = None) -> list[checks.CheckResult]:
    results = [freshness(cfg)]
    if not results[0].holds:
        return results
    sym = load_symbolic_model(cfg)
    lib = compile_generated(generated_dir(cfg), build_dir() / f"verify-{cfg.robot}", cfg.robot)
    results += checks.generated_vs_casadi(sym, lib, samples)
    results += checks.kinematics_checks(sym, samples)
    results += checks.support_wrench_checks(sym, samples)
    results.append(checks.static_zmp_check(sym, samples))
    results.append(checks.static_tpc_sign_check(sym, samples))
    if closed_loop_scenario is not None:
        from ..runtime_build import build_for_config
        from .closed_loop import compiled_vs_reference

        results += compiled_vs_reference(closed_loop_scenario, build_for_config(cfg.file), sym, steps=100)
    return results


def print_table(results, out=sys.stdout) -> None:
    w = max(len(r.name) for r in results)
    print(f"{'check':<{w}}  {'samples':>7}  {'max error':>10}  {'tolerance':>9}  holds", file=out)
    for r in results:
        print(f"{r.name:<{w}}  {r.samples:>7}  {r.max_error:>10.3e}  {r.tolerance:>9.1e}  {'yes' if r.holds else 'NO'}"
              + (f"  ({r.detail})" if r.detail else ""), file=out)


def run_verify(config: Path, samples: int = 200, json_path: str | None = None, scenario: Path | None = None) -> int:
    cfg = load_planner_config(config)
    results = all_checks(cfg, samples, scenario)
    print_table(results)
    if json_path:
        Path(json_path).write_text(json.dumps([r.as_dict() for r in results], indent=2) + "\n")
    failed = [r for r in results if not r.holds]
    print(f"{len(results) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0
