"""The manifest: what generated code was made from, so staleness is a hash comparison."""

from __future__ import annotations

import hashlib
import json
from importlib import metadata
from pathlib import Path

import tipqp

from ..paths import repo_root

TOOLS = ("casadi", "pin", "osqp", "numpy", "scipy")


def sha256_file(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def generator_sources() -> list[Path]:
    """Every file whose change can change the generated code (not the CLI, runner or checks)."""
    root = repo_root()
    pkg = root / "codegen" / "tipqp"
    files = [f for sub in ("model", "symbolic", "generate") for f in sorted((pkg / sub).rglob("*.py"))]
    files += sorted((root / "codegen" / "exporter").glob("*"))
    return [f for f in files if f.is_file() and "__pycache__" not in f.parts]


def tool_versions() -> dict[str, str]:
    out = {}
    for name in TOOLS:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "absent"
    return out


def rel(path: Path) -> str:
    try:
        return Path(path).resolve().relative_to(repo_root()).as_posix()
    except ValueError:
        return Path(path).resolve().as_posix()


def input_record(cfg) -> dict:
    """The inputs of one robot's generation; its hash names the generated code."""
    h = hashlib.sha256()
    for f in generator_sources():
        h.update(rel(f).encode() + b"\0" + f.read_bytes() + b"\0")
    record = {
        "urdf": {"path": rel(cfg.urdf), "sha256": sha256_file(cfg.urdf)},
        "planner_config": {"path": rel(cfg.file), "sha256": sha256_file(cfg.file)},
        "generator": {"version": tipqp.__version__, "sources_sha256": h.hexdigest()},
        "tools": tool_versions(),
    }
    record["input_hash"] = hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()
    return record


def write_manifest(path: Path, record: dict, functions: dict, qp: dict, files: dict[str, str]) -> None:
    data = dict(record)
    data["functions"] = functions
    data["qp"] = qp
    data["files"] = files
    path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def read_manifest(path: Path) -> dict | None:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
