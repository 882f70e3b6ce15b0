"""Why a regenerated file differs from the committed one: floating-point noise or structure.

`tipqp generate --check` names each differing file with one of these diagnoses, so a report from
another machine is read in one look: "noise" means the same code with constants that moved in
their last bits (a kernel- or version-dependent computation crept into the generator: see
docs/architecture.md, "Reproducible numbers"); "structural" means the code itself differs.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

# C and JSON floats as tipqp's generators print them (CasADi: 1.2345678901234567e+00, OSQP's
# "%.20f", repr()); integers are left in the skeleton, since a changed index is structure.
_FLOAT = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?\d+[eE][-+]?\d+")


def _split(text: str) -> tuple[str, list[float]]:
    values = [float(m.group(0)) for m in _FLOAT.finditer(text)]
    return _FLOAT.sub("#", text), values


def _rel(a: float, b: float) -> float:
    scale = max(abs(a), abs(b))
    return 0.0 if scale == 0.0 else abs(a - b) / scale


def diagnose(fresh: Path, committed: Path) -> str:
    """One line: missing, noise (how many constants, largest relative difference) or structural."""
    if not committed.is_file():
        return "new file (not in the committed folder)"
    if not fresh.is_file():
        return "no longer generated (only in the committed folder)"
    if fresh.name == "manifest.json":
        return _manifest_diff(fresh, committed)
    try:
        a, b = fresh.read_text(), committed.read_text()
    except UnicodeDecodeError:
        return "structural: binary contents differ"
    skel_a, va = _split(a)
    skel_b, vb = _split(b)
    if skel_a == skel_b and len(va) == len(vb):
        diffs = [(_rel(x, y), x, y) for x, y in zip(va, vb) if x != y]
        if not diffs:
            return "formatting only: the same code and constants, written differently"
        worst = max(diffs)
        return (
            f"floating-point noise only: {len(diffs)} of {len(va)} constants differ, largest relative "
            f"difference {worst[0]:.2e} ({worst[2]!r} committed, {worst[1]!r} now)"
        )
    la, lb = a.splitlines(), b.splitlines()
    for i, (x, y) in enumerate(zip(la, lb)):
        if _FLOAT.sub("#", x) != _FLOAT.sub("#", y):
            return f"structural: line {i + 1} differs: committed {y.strip()[:80]!r}, now {x.strip()[:80]!r}"
    return f"structural: {len(lb)} lines committed, {len(la)} now"


def _manifest_diff(fresh: Path, committed: Path) -> str:
    try:
        a, b = json.loads(fresh.read_text()), json.loads(committed.read_text())
    except ValueError:
        return "structural: manifest.json is not valid JSON"
    keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    notes = []
    if "tools" in keys:
        ta, tb = a.get("tools") or {}, b.get("tools") or {}
        notes.append(
            "tool versions "
            + ", ".join(f"{n} {tb.get(n)} -> {ta.get(n)}" for n in sorted(set(ta) | set(tb)) if ta.get(n) != tb.get(n))
        )
    return (
        "entries differ: "
        + ", ".join(keys)
        + (f" ({'; '.join(notes)})" if notes else "")
        + " (file hashes follow from the files above)"
    )
