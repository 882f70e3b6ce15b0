"""Find a robot's generated code, refuse it when stale, and compile the runtime against it."""

from __future__ import annotations

import sys
from pathlib import Path

from .errors import TipqpError
from .generate.freshness import MISSING, MODIFIED, STALE, TOOLS, check_generated, describe
from .model.planner_config import PlannerConfig, load_planner_config
from .paths import repo_root, work_dir


def generated_dir(cfg: PlannerConfig) -> Path:
    return repo_root() / "generated" / cfg.robot


def require_fresh(cfg: PlannerConfig) -> dict:
    """The manifest of generated/<robot>/, after checking it was made from the current model files
    and that no file was changed or added since. Other tool versions only warn (one line)."""
    gdir = generated_dir(cfg)
    f = check_generated(cfg, gdir)
    regen = f"tipqp generate --config {cfg.file}"
    if f.state == MISSING:
        raise TipqpError(gdir / "manifest.json", None, "generated code for this robot", "none", hint=f"run `{regen}`")
    if f.state == MODIFIED:
        raise TipqpError(
            gdir,
            "files",
            "exactly the files and sha256 sums of manifest.json",
            describe(f),
            hint=f"regenerate with `{regen} --force` (or restore the files)",
        )
    if f.state == STALE:
        raise TipqpError(
            gdir / "manifest.json",
            "input_hash",
            "code generated from the current URDF, config and generator",
            describe(f),
            hint=f"run `{regen}`",
        )
    if f.state == TOOLS:
        print(
            f"tipqp: warning: {gdir}: {describe(f)}; using the generated code as it is "
            f"(`{regen} --force` regenerates with the installed tools; `bash .ci/setup` installs the pinned ones)",
            file=sys.stderr,
        )
    return f.manifest


def runtime_build_dir(cfg: PlannerConfig, sanitize: bool = False) -> Path:
    return work_dir() / (f"runtime-{cfg.robot}" + ("-sanitize" if sanitize else ""))


def build_for_config(config: Path, sanitize: bool = False) -> Path:
    from .build import build_runtime

    cfg = load_planner_config(config)
    require_fresh(cfg)
    return build_runtime(generated_dir(cfg), runtime_build_dir(cfg, sanitize), cfg.robot, sanitize=sanitize)
