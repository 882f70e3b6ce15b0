"""The `tipqp` command: generate, build, run, report, sweep, verify."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from .errors import TipqpError
from .interface import BACKENDS
from .paths import repo_root
from .verify.skip import SKIPPABLE as SKIPPABLE_CHECKS

DEFAULT_CONFIG = "scenarios/omms/planner.toml"


def _config_path(arg: str | None) -> Path:
    return Path(arg) if arg else repo_root() / DEFAULT_CONFIG


def all_robot_configs() -> list[Path]:
    """Every shipped robot: scenarios/<name>/planner.toml."""
    return sorted((repo_root() / "scenarios").glob("*/planner.toml"))


def cmd_generate(args) -> int:
    from .generate.pipeline import check, generate

    # --check without --config covers every shipped robot (CI); --all does the same for generate.
    if args.config:
        configs = [Path(args.config)]
    elif args.all or args.check:
        configs = all_robot_configs()
    else:
        configs = [_config_path(None)]
    if args.check:
        status = 0
        for config in configs:
            diffs = check(config)
            if diffs:
                print(f"{config}: generated code differs from a fresh generation in:", file=sys.stderr)
                for name, why in diffs:
                    print(f"  {name}: {why}", file=sys.stderr)
                print(f"run `tipqp generate --force --config {config}` and commit generated/", file=sys.stderr)
                status = 1
            else:
                print(f"{config}: generated code is identical to a fresh generation")
        return status
    for config in configs:
        res = _generate_one(generate, config, Path(args.out) if args.out else None, args.force)
        what = "generated" if res.regenerated else "up to date (input hash unchanged), nothing written"
        print(f"{res.robot}: {what}: {res.outdir} [{res.input_hash[:16]}]")
    return 0


def _generate_one(generate, config: Path, out: Path | None, force: bool):
    """generate(), with a full disk or a file-size limit (ulimit -f) as one line, not a traceback.

    generate() writes into a temporary folder and swaps it in only at the end, so the previous
    generated code is intact when this fails."""
    try:
        return generate(config, out, force=force)
    except OSError as exc:
        where = exc.filename or out or repo_root() / "generated"
        raise TipqpError(
            where,
            None,
            "room to write the generated code (disk space, `ulimit -f`, permissions)",
            exc.strerror or str(exc),
            hint="the previous generated code was left as it was",
        ) from None


def cmd_build_exporter(args) -> int:
    from .symbolic.exporter import exporter_binary

    print(f"exporter: {exporter_binary()}")
    return 0


def cmd_build(args) -> int:
    from .runtime_build import build_for_config

    lib = build_for_config(_config_path(args.config), sanitize=args.sanitize)
    print(f"built {lib}")
    return 0


def cmd_run(args) -> int:
    from .scenario.run import run_scenario

    summary = run_scenario(
        Path(args.scenario),
        Path(args.out),
        force=args.force,
        steps=args.steps,
        planner=args.planner,
        no_timing=args.no_timing,
        progress=args.progress,
        backend=args.backend,
    )
    for k, v in summary.items():
        print(f"{k}: {v}")
    return 0 if summary["status"] == "ok" else 3


def cmd_report(args) -> int:
    import importlib.util

    from .scenario.report import report

    physical = None
    if importlib.util.find_spec("mujoco") is not None:
        from .sim.claims import report_claims as physical
    else:
        print("tipqp: note: the physical claims need MuJoCo (pip install -e '.[sim]'); left out", file=sys.stderr)
    claims = report(
        Path(args.md) if args.md else None,
        steps=args.steps,
        progress=args.progress,
        work=Path(args.logs) if args.logs else None,
        extra_claims=physical,
    )
    for c in claims:
        print(f"{'holds' if c.holds else 'DOES NOT HOLD'}: {c.experiment}: {c.claim}: {c.measured}")
    print(f"{sum(c.holds for c in claims)} of {len(claims)} claims hold; wrote {args.md or 'docs/experiments.md'}")
    return 0


def _lambdas(text: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        vals = []
    if not vals or any(not (v >= 0.0) or v == float("inf") for v in vals):
        raise TipqpError(None, "--lambdas", "a comma-separated list of finite numbers >= 0", text)
    return vals


def cmd_sweep(args) -> int:
    from .scenario.sweep import DEFAULT_LAMBDAS, sweep

    lambdas = _lambdas(args.lambdas) if args.lambdas else list(DEFAULT_LAMBDAS)
    if args.processes is not None and args.processes < 1:
        raise TipqpError(None, "--processes", "an integer >= 1", args.processes)
    for flag, w in (("--posture-weight", args.posture_weight), ("--limit-weight", args.limit_weight)):
        if w is not None and not (0.0 <= w < float("inf")):
            raise TipqpError(None, flag, "a finite number >= 0", w)
    pts = sweep(
        Path(args.scenario),
        Path(args.out),
        lambdas,
        processes=args.processes,
        steps=args.steps,
        progress=args.progress,
        posture_weight=args.posture_weight,
        limit_weight=args.limit_weight,
    )
    for p in pts:
        print(
            f"lambda {p.lam:g}: {p.steps_solved}/{p.steps} steps, rate norm {p.rate_norm:.4f}, "
            f"mean |u| {p.u_mean:.4f}, min margin {p.margin_min_mm:.2f} mm"
        )
    print(f"wrote {args.out}/sweep.png, sweep.md, sweep.csv")
    return 0


def cmd_verify(args) -> int:
    from .verify.report import run_verify

    scenario = Path(args.scenario) if args.scenario else None
    config = None if args.model and not args.config else _config_path(args.config)
    return run_verify(
        config,
        samples=args.samples,
        json_path=args.json,
        scenario=scenario,
        model=Path(args.model) if args.model else None,
        c_samples=args.c_samples,
        steps=args.steps,
        work=Path(args.work) if args.work else None,
        skip=args.skip,
    )


def cmd_init(args) -> int:
    from .tools.init_config import init_config

    out = Path(args.out)
    s, problem = init_config(Path(args.urdf), out, force=args.force)
    arms = "; ".join(f"{a.side}: {a.joints[0]} .. {a.joints[-1]} -> {a.ee_candidates[0]}" for a in s.arms)
    print(f"wrote {out}: {len(s.wheels)} wheels, {len(s.arms)} arms ({arms or 'none'})")
    todo = sum("TODO" in line for line in out.read_text().splitlines())
    if problem:
        print(f"{todo} TODO lines; it does not load yet: {problem}")
        return 1
    print(f"{todo} TODO lines; it loads (tipqp generate --config {out})")
    return 0


def cmd_inspect(args) -> int:
    from .tools.inspect_report import inspect

    if (args.ee is None) != (args.pose is None):
        raise TipqpError(None, "--ee/--pose", "both (a frame and its target pose) or neither", "one of them")
    return inspect(_config_path(args.config), q_text=args.q, ee=args.ee, pose_text=args.pose)


def cmd_simulate(args) -> int:
    from .sim.simulate import simulate

    summary = simulate(
        Path(args.scenario), Path(args.out), mode=args.mode, steps=args.steps, force=args.force, support=args.support
    )
    for k, v in summary.items():
        print(f"{k}: {v}")
    return 0


def cmd_bench(args) -> int:
    from .bench.driver import run

    res = run(
        quick=args.quick, json_path=Path(args.json) if args.json else None, docs=Path(args.docs) if args.docs else None
    )
    for part in res["skipped"]:
        print(f"skipped: {part}" + (" (--quick)" if res["quick"] else ""))
    for key, g in res["goals"].items():
        met = {True: "met", False: "NOT met", None: "not measured"}[g["met"]]
        val = "n/a" if g["measured"] is None else f"{g['measured']:.3g}"
        print(f"{key}: {val} {g['unit']} (goal {g['goal']}): {met}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="tipqp", description="Tip-over-aware QP planning for mobile manipulators: URDF in, C out."
    )
    sub = p.add_subparsers(dest="command", required=True)

    g = sub.add_parser("generate", help="model files -> generated/<robot>/ (C code, OSQP solver, manifest)")
    g.add_argument("--config", help=f"planner config TOML (default {DEFAULT_CONFIG})")
    g.add_argument("--out", help="folder that receives <robot>/ (default generated/)")
    g.add_argument("--force", action="store_true", help="regenerate even when the input hash is unchanged")
    g.add_argument(
        "--check",
        action="store_true",
        help="regenerate into a temporary folder and fail on any difference with generated/ (every robot under scenarios/ unless --config)",
    )
    g.add_argument("--all", action="store_true", help="every robot under scenarios/*/planner.toml")
    g.set_defaults(func=cmd_generate)

    x = sub.add_parser(
        "build-exporter", help="compile the C++ Pinocchio-on-casadi::SX exporter once per install (minutes)"
    )
    x.set_defaults(func=cmd_build_exporter)

    b = sub.add_parser("build", help="compile the C runtime against generated/<robot>/ (CMake)")
    b.add_argument("--config", help=f"planner config TOML (default {DEFAULT_CONFIG})")
    b.add_argument("--sanitize", action="store_true", help="build with AddressSanitizer and UndefinedBehaviorSanitizer")
    b.set_defaults(func=cmd_build)

    r = sub.add_parser(
        "run", help="run a scenario with the compiled planner; writes DIR/log.csv, DIR/summary.json and DIR/figure.png"
    )
    r.add_argument("scenario", help="scenario TOML, e.g. scenarios/fig7.toml")
    r.add_argument("--out", required=True, help="output folder (must not exist unless --force)")
    r.add_argument("--force", action="store_true", help="overwrite an existing output folder")
    r.add_argument("--steps", type=int, help="run only the first N control steps")
    r.add_argument(
        "--planner",
        choices=["compiled", "reference"],
        default="compiled",
        help="compiled C runtime (default) or the Python reference planner",
    )
    r.add_argument(
        "--backend",
        choices=BACKENDS,
        help="the QP solver of this run (default: planner.toml's [solver] backend)",
    )
    r.add_argument(
        "--no-timing",
        action="store_true",
        help="write 0 in the step_us column, so that two runs give byte-identical logs",
    )
    r.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: only when stderr is a terminal)",
    )
    r.set_defaults(func=cmd_run)

    rp = sub.add_parser(
        "report",
        help="run the paper's four experiments (+ our centre-seeking one); writes docs/experiments.md, its figures and the table of claims",
    )
    rp.add_argument(
        "--md", help="markdown file to write (default docs/experiments.md; figures go to its folder's experiments/)"
    )
    rp.add_argument("--steps", type=int, help="run only the first N control steps of each scenario")
    rp.add_argument("--logs", help="also write each run's log.csv and claims.json into this folder")
    rp.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bars on stderr (default: only when stderr is a terminal)",
    )
    rp.set_defaults(func=cmd_report)

    sw = sub.add_parser(
        "sweep",
        help="lambda trade-off curve (weighted joint-rate norm vs |u| and ZMP margin), in parallel over the cores",
    )
    sw.add_argument(
        "scenario", help="scenario TOML whose lambda profile is rescaled to each value, e.g. scenarios/fig7.toml"
    )
    sw.add_argument("--out", required=True, help="folder for sweep.png, sweep.md, sweep.csv")
    sw.add_argument("--lambdas", help="comma-separated peak lambda values (default 0,0.02,...,1)")
    sw.add_argument("--processes", type=int, help="worker processes (default: the number of cores)")
    sw.add_argument("--steps", type=int, help="run only the first N control steps")
    sw.add_argument(
        "--posture-weight",
        type=float,
        help="posture term weight for every run (docs/model.md M13; default: the scenario's)",
    )
    sw.add_argument(
        "--limit-weight", type=float, help="limit weighting for every run (docs/model.md M14; default: the scenario's)"
    )
    sw.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: only when stderr is a terminal)",
    )
    sw.set_defaults(func=cmd_sweep)

    v = sub.add_parser("verify", help="cross-check generated C vs CasADi vs Pinocchio vs the paper's formulas")
    v.add_argument("--config", help=f"planner config TOML (default {DEFAULT_CONFIG})")
    v.add_argument("--samples", type=int, default=200, help="random states per check (default 200)")
    v.add_argument("--json", help="also write the results as JSON to this file")
    v.add_argument("--model", help="a generated/<robot> folder to verify (its manifest names the config it came from)")
    v.add_argument(
        "--c-samples",
        type=int,
        default=1000,
        help="random inputs per generated C function, besides the corners (default 1000)",
    )
    v.add_argument(
        "--scenario", help="also run this scenario: compiled vs reference planner, every QP solution, left invariance"
    )
    v.add_argument("--steps", type=int, help="with --scenario: only the first N steps (default: the whole scenario)")
    v.add_argument("--work", help="folder for the compiled libraries and exports (default .build/verify-<robot>)")
    v.add_argument(
        "--skip",
        action="append",
        metavar="NAME",
        help="do not run these rows (repeatable): " + ", ".join(SKIPPABLE_CHECKS),
    )
    v.set_defaults(func=cmd_verify)

    it = sub.add_parser("init", help="write a commented starter planner.toml for a URDF (wheels, arms, locks, CSP)")
    it.add_argument("urdf", help="the robot's URDF")
    it.add_argument("--out", default="planner.toml", help="config to write (default planner.toml)")
    it.add_argument("--force", action="store_true", help="overwrite an existing file")
    it.set_defaults(func=cmd_init)

    ins = sub.add_parser(
        "inspect", help="joints, masses, centre of mass, frames and static ZMP at a configuration; a small IK"
    )
    ins.add_argument("--config", help=f"planner config TOML (default {DEFAULT_CONFIG})")
    ins.add_argument("--q", help="configuration: nq comma-separated values, deg (m for prismatic joints); default 0")
    ins.add_argument("--ee", help="with --pose: the frame the IK moves (e.g. an end-effector)")
    ins.add_argument("--pose", help="x,y,z (m, in C) or x,y,z,roll,pitch,yaw (deg): the IK target of --ee")
    ins.set_defaults(func=cmd_inspect)

    bn = sub.add_parser(
        "bench", help="time the compiled step, its parts, the references and regeneration (docs/benchmarks.md)"
    )
    bn.add_argument(
        "--quick", action="store_true", help="30 steps, one round; skips Pinocchio C++, growth and callgrind (CI)"
    )
    bn.add_argument("--json", help="write every measurement as JSON to this file")
    bn.add_argument("--docs", help="write the Markdown report to this file (docs/benchmarks.md)")
    bn.set_defaults(func=cmd_bench)

    sm = sub.add_parser(
        "simulate",
        help="the planner's motion in a MuJoCo contact simulation: CoP vs ZMP, contact forces, tilt (docs/simulation.md; needs pip install -e '.[sim]')",
    )
    sm.add_argument("scenario", help="scenario TOML, e.g. scenarios/fig7.toml")
    sm.add_argument("--out", required=True, help="output folder (must not exist unless --force)")
    sm.add_argument(
        "--mode",
        choices=["replay", "closed-loop"],
        default="replay",
        help="replay the planner's log (default) or run the compiled planner in the loop on the simulated state",
    )
    sm.add_argument("--steps", type=int, help="only the first N control steps")
    sm.add_argument(
        "--support",
        choices=["wheels", "csp"],
        help="contacts at the wheels' contact points (default for a wheeled base) or at the CSP's vertices",
    )
    sm.add_argument("--force", action="store_true", help="overwrite an existing output folder")
    sm.set_defaults(func=cmd_simulate)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except TipqpError as exc:
        print(f"tipqp: error: {exc}", file=sys.stderr)
        return 2
    except subprocess.CalledProcessError as exc:
        cmd = " ".join(map(str, exc.cmd)) if isinstance(exc.cmd, (list, tuple)) else str(exc.cmd)
        print(f"tipqp: error: command failed with exit status {exc.returncode}: {cmd}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
