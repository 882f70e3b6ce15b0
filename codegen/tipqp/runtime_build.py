"""Find a robot's generated code, refuse it when stale, and compile the runtime against it."""

from __future__ import annotations

from pathlib import Path

from .errors import TipqpError
from .generate.manifest import input_record, read_manifest
from .model.planner_config import PlannerConfig, load_planner_config
from .paths import build_dir, repo_root


def generated_dir(cfg: PlannerConfig) -> Path:
    return repo_root() / "generated" / cfg.robot


def require_fresh(cfg: PlannerConfig) -> dict:
    """The manifest of generated/<robot>/, after checking it was made from the current model files."""
    gdir = generated_dir(cfg)
    man = read_manifest(gdir / "manifest.json")
    regen = f"tipqp generate --config {cfg.file}"
    if man is None:
        raise TipqpError(gdir / "manifest.json", None, "generated code for this robot", "none", hint=f"run `{regen}`")
    want = input_record(cfg)["input_hash"]
    if man.get("input_hash") != want:
        raise TipqpError(
            gdir / "manifest.json", "input_hash", f"{want[:16]} (hash of the current URDF, config, generator and tools)",
            str(man.get("input_hash", ""))[:16] + " (stale generated code)", hint=f"run `{regen}`",
        )
    return man


def runtime_build_dir(cfg: PlannerConfig, sanitize: bool = False) -> Path:
    return build_dir() / (f"runtime-{cfg.robot}" + ("-sanitize" if sanitize else ""))


def build_for_config(config: Path, sanitize: bool = False) -> Path:
    from .build import build_runtime

    cfg = load_planner_config(config)
    require_fresh(cfg)
    return build_runtime(generated_dir(cfg), runtime_build_dir(cfg, sanitize), cfg.robot, sanitize=sanitize)
