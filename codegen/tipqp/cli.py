"""The `tipqp` command: generate, build, run, verify."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from .errors import TipqpError
from .paths import repo_root

DEFAULT_CONFIG = "scenarios/omms/planner.toml"


def _config_path(arg: str | None) -> Path:
    return Path(arg) if arg else repo_root() / DEFAULT_CONFIG


def cmd_generate(args) -> int:
    from .generate.pipeline import check, generate

    if args.check:
        diffs = check(_config_path(args.config))
        if diffs:
            print("generated code differs from a fresh generation in:", file=sys.stderr)
            for d in diffs:
                print(f"  {d}", file=sys.stderr)
            print("run `tipqp generate --force` and commit generated/", file=sys.stderr)
            return 1
        print("generated code is identical to a fresh generation")
        return 0
    res = generate(_config_path(args.config), Path(args.out) if args.out else None, force=args.force)
    what = "generated" if res.regenerated else "up to date (input hash unchanged), nothing written"
    print(f"{res.robot}: {what}: {res.outdir} [{res.input_hash[:16]}]")
    return 0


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

    summary = run_scenario(Path(args.scenario), Path(args.out), force=args.force, steps=args.steps, planner=args.planner)
    for k, v in summary.items():
        print(f"{k}: {v}")
    return 0 if summary["status"] == "ok" else 3


def cmd_verify(args) -> int:
    from .verify.report import run_verify

    scenario = Path(args.scenario) if args.scenario else None
    return run_verify(_config_path(args.config), samples=args.samples, json_path=args.json, scenario=scenario)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tipqp", description="Tip-over-aware QP planning for mobile manipulators: URDF in, C out.")
    sub = p.add_subparsers(dest="command", required=True)

    g = sub.add_parser("generate", help="model files -> generated/<robot>/ (C code, OSQP solver, manifest)")
    g.add_argument("--config", help=f"planner config TOML (default {DEFAULT_CONFIG})")
    g.add_argument("--out", help="folder that receives <robot>/ (default generated/)")
    g.add_argument("--force", action="store_true", help="regenerate even when the input hash is unchanged")
    g.add_argument("--check", action="store_true", help="regenerate into a temporary folder and fail on any difference with generated/")
    g.set_defaults(func=cmd_generate)

    x = sub.add_parser("build-exporter", help="compile the C++ Pinocchio-on-casadi::SX exporter once per install (minutes)")
    x.set_defaults(func=cmd_build_exporter)

    b = sub.add_parser("build", help="compile the C runtime against generated/<robot>/ (CMake)")
    b.add_argument("--config", help=f"planner config TOML (default {DEFAULT_CONFIG})")
    b.add_argument("--sanitize", action="store_true", help="build with AddressSanitizer and UndefinedBehaviorSanitizer")
    b.set_defaults(func=cmd_build)

    r = sub.add_parser("run", help="run a scenario with the compiled planner; writes DIR/log.csv and DIR/figure.png")
    r.add_argument("scenario", help="scenario TOML, e.g. scenarios/fig7.toml")
    r.add_argument("--out", required=True, help="output folder (must not exist unless --force)")
    r.add_argument("--force", action="store_true", help="overwrite an existing output folder")
    r.add_argument("--steps", type=int, help="run only the first N control steps")
    r.add_argument("--planner", choices=["compiled", "reference"], default="compiled", help="compiled C runtime (default) or the Python reference planner")
    r.set_defaults(func=cmd_run)

    v = sub.add_parser("verify", help="cross-check generated C vs CasADi vs Pinocchio vs the paper's formulas")
    v.add_argument("--config", help=f"planner config TOML (default {DEFAULT_CONFIG})")
    v.add_argument("--samples", type=int, default=200, help="random states per check (default 200)")
    v.add_argument("--json", help="also write the results as JSON to this file")
    v.add_argument("--scenario", help="also compare the compiled planner with the Python reference on this scenario's first 100 steps")
    v.set_defaults(func=cmd_verify)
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
