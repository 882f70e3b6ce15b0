"""`tipqp verify`: run every cross-check, print a table, optionally write JSON; non-zero if any fails."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import TipqpError
from ..generate.freshness import FRESH, MISSING, MODIFIED, STALE, TOOLS, check_generated, describe, file_problems
from ..generate.manifest import read_manifest
from ..model.planner_config import load_planner_config
from ..paths import repo_root, work_dir
from ..runtime_build import generated_dir
from ..symbolic.exporter import export_rigid_body
from ..symbolic.model import load_symbolic_model
from . import checks
from .c_functions import compile_generated
from .skip import check_skip_names

C_SAMPLES = 1000  # random states per generated function (check 1), on top of the corners


def config_of_model(model_dir: Path) -> Path:
    """The planner config a generated/<robot>/ folder was made from (named in its manifest)."""
    model_dir = Path(model_dir)
    man = read_manifest(model_dir / "manifest.json")
    if man is None:
        raise TipqpError(
            model_dir / "manifest.json",
            None,
            "the manifest of a generated robot folder",
            "no readable manifest.json",
            hint="pass a folder written by `tipqp generate`, e.g. generated/omms",
        )
    rel = (man.get("planner_config") or {}).get("path")
    if not rel:
        raise TipqpError(
            model_dir / "manifest.json", "planner_config.path", "the config the code was generated from", "none"
        )
    path = Path(rel) if Path(rel).is_absolute() else repo_root() / rel
    if not path.is_file():
        raise TipqpError(model_dir / "manifest.json", "planner_config.path", "an existing planner config", str(path))
    return path


def freshness(cfg, gdir: Path) -> checks.CheckResult:
    """The manifest's input hash vs the model files now (other tool versions only: holds, noted)."""
    f = check_generated(cfg, gdir)
    ok = f.state in (FRESH, TOOLS, MODIFIED)  # MODIFIED is file_integrity's row
    regen = f"tipqp generate --config {cfg.file}" + (
        "" if gdir.parent == repo_root() / "generated" else f" --out {gdir.parent}"
    )
    if f.state in (MISSING, STALE):
        detail = (
            f"STALE: {describe(f)}; run `{regen}`" if f.state == STALE else f"MISSING: {describe(f)}; run `{regen}`"
        )
    elif f.state == TOOLS:
        detail = f"model files match; {describe(f)}"
    else:
        detail = "manifest hash matches the model files"
    return checks.CheckResult(f"freshness: manifest hash of {gdir} vs model files", 1, 0.0 if ok else 1.0, 0.0, detail)


def file_integrity(gdir: Path, man: dict) -> checks.CheckResult:
    """Every generated file still has the sha256 the manifest recorded, and no file was added."""
    modified, extra = file_problems(gdir, man)
    files = man.get("files", {})
    bad = modified + extra
    detail = (
        f"{len(files)} files as generated"
        if not bad
        else (
            (
                f"MODIFIED since generation: {', '.join(modified[:3])}{' ...' if len(modified) > 3 else ''}; "
                if modified
                else ""
            )
            + (f"NOT GENERATED: {', '.join(extra[:3])}{' ...' if len(extra) > 3 else ''}; " if extra else "")
            + "regenerate with `tipqp generate --force`"
        )
    )
    return checks.CheckResult(
        "freshness: generated files vs their manifest sha256 (files modified or added)",
        len(files),
        float(len(bad)),
        0.0,
        detail,
    )


def skipped_row(name: str) -> checks.CheckResult:
    return checks.CheckResult(f"{name}: not run", 0, float("nan"), 0.0, "skipped: --skip " + name, skipped=True)


def all_checks(
    cfg,
    samples: int,
    scenarios=(),
    gdir: Path | None = None,
    work: Path | None = None,
    c_samples: int = C_SAMPLES,
    runtime_lib: Path | None = None,
    steps: int | None = None,
    skip=(),
) -> list[checks.CheckResult]:
    """work: where compiled libraries and exports go (default .build/verify-<robot>).
    skip: names from SKIPPABLE whose rows are not run (one skipped row each instead)."""
    from .adam_voice import adam_checks
    from .discretisation import convergence_check, finite_difference_check
    from .support_plane import support_plane_check

    skip = set(check_skip_names(skip))
    gdir = Path(gdir) if gdir else generated_dir(cfg)
    work = Path(work) if work else work_dir() / f"verify-{cfg.robot}"
    results = [freshness(cfg, gdir)]
    if not results[0].holds:
        return results
    man = read_manifest(gdir / "manifest.json")
    results.append(file_integrity(gdir, man))
    sym = load_symbolic_model(cfg, work / "export")

    def group(name, run):
        if name in skip:
            results.append(skipped_row(name))
            return
        rows = run()
        results.extend(rows if isinstance(rows, list) else [rows])

    group("c-functions", lambda: checks.generated_vs_casadi(sym, compile_generated(gdir, work, cfg.robot), c_samples))
    group("kinematics", lambda: checks.kinematics_checks(sym, samples, rb_all=_rb_all_frames(cfg, sym, work)))
    group("support-wrench", lambda: checks.support_wrench_checks(sym, samples))
    group("adam", lambda: adam_checks(sym, samples))
    group("finite-difference", lambda: finite_difference_check(sym, samples))
    group("convergence", lambda: convergence_check(sym))
    group("static-zmp", lambda: checks.static_zmp_check(sym, samples))
    group("support-plane", lambda: support_plane_check(sym, samples))
    group("static-tpc", lambda: checks.static_tpc_sign_check(sym, samples))
    group("tilted-zmp", lambda: checks.tilted_zmp_on_plane_check(sym, samples))
    if scenarios:
        from ..build import build_runtime
        from .closed_loop import compiled_vs_reference, left_invariance

        if runtime_lib is None and not {"closed-loop", "left-invariance", "physical"} <= skip:
            runtime_lib = build_runtime(gdir, work / f"runtime-{man['input_hash'][:12]}", cfg.robot)
        from ..scenario.qp_backends import BACKENDS

        for sc in scenarios:
            # check 6 on each QP backend the runtime is built with, both planners on the same one
            group(
                "closed-loop",
                lambda sc=sc: [
                    r
                    for b in BACKENDS
                    for r in compiled_vs_reference(Path(sc), runtime_lib, sym, man, steps, backend=b)
                ],
            )
            group(
                "left-invariance",
                lambda sc=sc: left_invariance(Path(sc), runtime_lib, sym, steps=min(steps or 100, 100)),
            )
            group("physical", lambda sc=sc: physical_row(Path(sc), runtime_lib, steps))
    return results


def _rb_all_frames(cfg, sym, work: Path):
    """(functions, info) of an export with every body frame, for the kinematics rows."""
    rb_all = export_rigid_body(cfg.urdf, _all_frames(cfg, sym), work / "export-all-frames", locked=cfg.locked)
    info = rb_all.pop("model_info")
    return rb_all, info


PHYSICAL_TOL_M = 1e-4  # docs/simulation.md: the replayed CoP within 0.1 mm of the ZMP


def physical_row(scenario: Path, runtime_lib: Path, steps: int | None) -> checks.CheckResult:
    """The physics' voice: MuJoCo replays the scenario (tipqp.sim, a separate layer run as its own
    process); the centre of pressure of the contact normal forces vs the planner's ZMP."""
    import importlib.util
    import subprocess

    name = "physical: MuJoCo replay, centre of pressure of the contact forces vs the planner's ZMP (m), rows with every contact loaded"
    if importlib.util.find_spec("mujoco") is None:
        return checks.CheckResult(
            name, 0, 0.0, PHYSICAL_TOL_M, "skipped: MuJoCo is not installed (pip install -e '.[sim]')", skipped=True
        )
    cmd = [sys.executable, "-m", "tipqp.sim.physical_check", str(scenario), "--lib", str(runtime_lib)]
    cmd += ["--steps", str(steps)] if steps else []
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode == 2:
        # the simulator's one-line user error: it cannot model this robot or scenario (a planner
        # config it does not support); the row is skipped with that reason, never failed
        why = next((ln for ln in proc.stderr.splitlines() if ln.strip()), "no reason given").strip()
        return checks.CheckResult(
            name, 0, 0.0, PHYSICAL_TOL_M, f"skipped: the simulator cannot model it: {why}", skipped=True
        )
    if proc.returncode != 0 or not proc.stdout.strip():
        return checks.CheckResult(
            name,
            0,
            float("inf"),
            PHYSICAL_TOL_M,
            f"the MuJoCo replay failed (exit {proc.returncode}): {proc.stderr.strip()[-300:]}",
        )
    s = json.loads(proc.stdout.splitlines()[-1])
    if s["rows_compared"] == 0:
        return checks.CheckResult(
            name,
            0,
            float("inf"),
            PHYSICAL_TOL_M,
            f"a contact unloads at t = {s['first_unload_t']} s, before the first row",
        )
    # a scenario that tips the robot (a ZMP outside or on the CSP's edge) is the planner's
    # margin, not a disagreement: the rows before the unload are compared, the unload is reported
    standing = s["rows_standing"]
    tipped = (
        (
            f"; {s['rows'] - standing} rows not compared: a contact unloads at t = {s['first_unload_t']} s "
            "(the robot does not stay on its wheels, docs/simulation.md)"
        )
        if standing < s["rows"]
        else ""
    )
    if s["rows_after_load_step"]:
        # the soft contacts take up a load step within a few time constants; the rigid-body ZMP
        # has no such lag, so those rows compare the contact model, not the planner
        n = s["rows_after_load_step"]
        tipped += (
            f"; {n} row{'s' if n != 1 else ''} within {s['lag_window_s'] * 1e3:g} ms after a load step "
            f"(t = {', '.join(f'{x:g}' for x in s['load_steps_t'])} s) not compared"
        )
    return checks.CheckResult(
        name,
        s["rows_compared"],
        s["max_cop_zmp_mm"] * 1e-3,
        PHYSICAL_TOL_M,
        f"median {s['median_cop_zmp_mm'] * 1e-3:.1e} m; contacts {s['contact_time_constant_s'] * 1e3:g} ms, "
        f"timestep {s['timestep_s'] * 1e3:g} ms{tipped}",
    )


def _all_frames(cfg, sym) -> list[str]:
    from .checks import all_frame_names
    from .numeric_model import NumericModel

    return all_frame_names(NumericModel(cfg, sym.info))


def print_table(results, out=None) -> None:
    out = out or sys.stdout
    w = max(len(r.name) for r in results)
    print(f"{'check':<{w}}  {'samples':>7}  {'max error':>10}  {'tolerance':>9}  holds", file=out)
    for r in results:
        holds = "skipped" if r.skipped else "yes" if r.holds else "NO"
        print(
            f"{r.name:<{w}}  {r.samples:>7}  {r.max_error:>10.3e}  {r.tolerance:>9.1e}  {holds}"
            + (f"  ({r.detail})" if r.detail else ""),
            file=out,
        )


def _scenario_model_matches(cfg, scenario: Path) -> None:
    from ..scenario.run import load_scenario_config

    sc_cfg = load_scenario_config(scenario)
    if sc_cfg.file != cfg.file:
        raise TipqpError(scenario, "scenario.model", f"the verified robot's config {cfg.file}", str(sc_cfg.file))


def run_verify(
    config: Path | None = None,
    samples: int = 200,
    json_path: str | None = None,
    scenario=None,
    model: Path | None = None,
    c_samples: int = C_SAMPLES,
    work: Path | None = None,
    steps: int | None = None,
    skip=(),
) -> int:
    """scenario: one path or a list. model: a generated/<robot> folder (its manifest names the config).
    skip: --skip names (SKIPPABLE)."""
    skip = check_skip_names(skip)
    if model is not None:
        model = Path(model).resolve()
        cfg_path = config_of_model(model)
        if config is not None and Path(config).resolve() != cfg_path.resolve():
            raise TipqpError(
                model / "manifest.json", "planner_config.path", f"the --config given ({config})", str(cfg_path)
            )
        config = cfg_path
    cfg = load_planner_config(config)
    scenarios = [] if scenario is None else [scenario] if isinstance(scenario, (str, Path)) else list(scenario)
    for s in scenarios:
        _scenario_model_matches(cfg, Path(s))
    if samples < 1:
        raise TipqpError(None, "--samples", "a positive number of states", samples)
    if c_samples < 0:
        raise TipqpError(None, "--c-samples", "a number of random inputs >= 0 (the corners are always run)", c_samples)
    if steps is not None and steps < 1:
        raise TipqpError(None, "--steps", "a positive number of steps", steps)
    results = all_checks(cfg, samples, scenarios, gdir=model, work=work, c_samples=c_samples, steps=steps, skip=skip)
    print_table(results)
    if json_path:
        Path(json_path).write_text(json.dumps([r.as_dict() for r in results], indent=2) + "\n")
    failed = [r for r in results if not r.holds]
    skipped = [r for r in results if r.skipped]
    print(
        f"{len(results) - len(failed) - len(skipped)} passed, {len(failed)} failed"
        + (f", {len(skipped)} skipped (reason in the row)" if skipped else "")
    )
    return 1 if failed else 0
