"""One `## ` section of a Markdown file, replaced or read on its own: the benches that write their
own part of docs/benchmarks.md (daqp_bench, osqp_settings) and `tipqp bench --docs`, which keeps
those parts when it rewrites the rest."""

from __future__ import annotations

import re
from pathlib import Path


def _span(text: str, heading: str) -> tuple[int, int] | None:
    """[start, end) of the section under heading (up to the next `## ` heading), None when absent."""
    start = text.find(heading + "\n")
    if start < 0:
        return None
    nxt = re.search(r"^## ", text[start + len(heading) :], re.M)
    return start, len(text) if nxt is None else start + len(heading) + nxt.start()


def replace_section(path: Path, heading: str, body: str) -> None:
    """body (starting with heading) in place of the file's section, else appended; the rest kept."""
    old = path.read_text() if path.exists() else ""
    span = _span(old, heading)
    if span is None:
        path.write_text(old.rstrip("\n") + "\n\n" + body)
        return
    start, end = span
    path.write_text(old[:start] + body + ("\n" + old[end:] if end < len(old) else ""))


def kept_section(path: Path, heading: str) -> str:
    """The file's section under heading as it is ('' when absent)."""
    old = path.read_text() if path.exists() else ""
    span = _span(old, heading)
    return "" if span is None else old[span[0] : span[1]]
