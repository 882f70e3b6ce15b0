"""Is generated/<robot>/ what the current model files and tools produce, and untouched since?

The one place that answers it, for `tipqp generate` (regenerate or not), `tipqp build`/`run`
(refuse stale or modified code) and `tipqp verify` (the freshness rows).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .manifest import input_record, read_manifest, sha256_file

# What a difference means, from the most to the least serious.
MISSING = "missing"  # no readable manifest
MODIFIED = "modified"  # a file differs from its recorded sha256, is gone, or is not in the manifest
STALE = "stale"  # the URDF, the planner config or the generator changed
TOOLS = "tools"  # only the installed tool versions differ from the manifest's
FRESH = "fresh"


@dataclass
class Freshness:
    state: str
    manifest: dict | None
    record: dict  # the inputs as they are now
    changed_inputs: list[str] = field(default_factory=list)  # "urdf", "planner_config", "generator"
    tool_changes: list[str] = field(default_factory=list)  # "numpy 2.4.6 installed, manifest 2.3.1"
    modified_files: list[str] = field(default_factory=list)
    extra_files: list[str] = field(default_factory=list)

    @property
    def usable(self) -> bool:
        """The code is exactly what its manifest says was generated from the current model files."""
        return self.state in (FRESH, TOOLS)


def _tool_changes(man: dict, record: dict) -> list[str]:
    was, now = man.get("tools") or {}, record["tools"]
    out = []
    for name in sorted(set(was) | set(now)):
        if was.get(name) != now.get(name):
            out.append(f"{name} {now.get(name, 'absent')} installed, {was.get(name, 'absent')} in the manifest")
    return out


def _changed_inputs(man: dict, record: dict) -> list[str]:
    out = []
    for key in ("urdf", "planner_config", "generator"):
        if man.get(key) != record[key]:
            out.append(key)
    return out


def file_problems(gdir: Path, man: dict) -> tuple[list[str], list[str]]:
    """(files whose sha256 differs from the manifest or that are gone, files the manifest does not list)."""
    files = man.get("files") or {}
    modified = [
        rel for rel, digest in sorted(files.items()) if not (gdir / rel).is_file() or sha256_file(gdir / rel) != digest
    ]
    listed = set(files) | {"manifest.json"}
    extra = sorted(
        p.relative_to(gdir).as_posix()
        for p in gdir.rglob("*")
        if (p.is_file() or p.is_symlink()) and p.relative_to(gdir).as_posix() not in listed
    )
    return modified, extra


def check_generated(cfg, gdir: Path) -> Freshness:
    gdir = Path(gdir)
    record = input_record(cfg)
    man = read_manifest(gdir / "manifest.json")
    if not man:
        return Freshness(MISSING, None, record)
    modified, extra = file_problems(gdir, man)
    if modified or extra:
        return Freshness(MODIFIED, man, record, modified_files=modified, extra_files=extra)
    changed = _changed_inputs(man, record)
    tools = _tool_changes(man, record)
    # the recorded inputs are compared too, not only their hash: a hand-edited manifest is not fresh
    if man.get("input_hash") == record["input_hash"] and not changed and not tools:
        return Freshness(FRESH, man, record)
    return Freshness(STALE if changed or not tools else TOOLS, man, record, changed, tools)


_INPUT_WORDS = {"urdf": "the URDF", "planner_config": "the planner config", "generator": "the generator's sources"}


def describe(f: Freshness) -> str:
    """One line saying what is wrong (or which tool versions differ)."""
    if f.state == MISSING:
        return "no generated code for this robot (no readable manifest.json)"
    if f.state == MODIFIED:
        parts = []
        if f.modified_files:
            parts.append(
                "modified since generation: "
                + ", ".join(f.modified_files[:3])
                + (" ..." if len(f.modified_files) > 3 else "")
            )
        if f.extra_files:
            parts.append(
                "not written by tipqp generate: "
                + ", ".join(f.extra_files[:3])
                + (" ..." if len(f.extra_files) > 3 else "")
            )
        return "; ".join(parts)
    if f.state == STALE:
        recorded = (f.manifest or {}).get("input_hash", "")
        hashes = f"manifest {str(recorded)[:16]} != model files {f.record['input_hash'][:16]}"
        if f.changed_inputs:
            return f"{hashes}: " + ", ".join(_INPUT_WORDS[k] for k in f.changed_inputs) + " changed since generation"
        return f"{hashes}: the recorded input hash does not match its inputs"
    if f.state == TOOLS:
        return "generated with other tool versions: " + "; ".join(f.tool_changes)
    return "fresh"
