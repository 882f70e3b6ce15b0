"""Numeric CSV files a scenario names (trajectories, load tables): every bad cell is one error line
naming the CSV file, the data row (and its line in the file) and the column."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import TipqpError


@dataclass(frozen=True)
class CsvTable:
    file: Path
    columns: dict[str, np.ndarray]  # header name -> one float per data row
    lines: list[int]  # the file's line number of each data row

    def where(self, row: int, column: str) -> str:
        return f"row {row + 1} (line {self.lines[row]}), column {column!r}"


def resolve_csv(scenario: Path, field: str, value: str) -> Path:
    """A CSV path from the scenario, relative to the scenario's folder, that must be a readable file."""
    p = (scenario.parent / value).resolve()
    if not p.is_file():
        raise TipqpError(scenario, field, "a CSV file (relative to the scenario's folder)", f"{value!r}: no such file")
    return p


def read_csv(path: Path, required: list[str], allowed: list[str] | None = None) -> CsvTable:
    """A header row, then one number per cell. Blank lines and lines starting with '#' are skipped.
    `allowed`: None accepts any further column (a load table may hold several frames' columns)."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise TipqpError(path, None, "a readable UTF-8 CSV file", getattr(exc, "strerror", None) or str(exc)) from None
    header: list[str] | None = None
    cells: list[list[str]] = []
    lines: list[int] = []
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
            continue
        row = [c.strip() for c in row]
        if header is None:
            header = row
            continue
        if len(row) != len(header):
            raise TipqpError(
                path, f"row {len(cells) + 1} (line {lineno})", f"{len(header)} cells (the header's columns)", len(row)
            )
        cells.append(row)
        lines.append(lineno)
    if header is None or not cells:
        raise TipqpError(path, None, "a header row and at least one data row", "no data" if header else "an empty file")
    _check_header(path, header, required, allowed)
    columns: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        col = np.empty(len(cells))
        for i, row in enumerate(cells):
            col[i] = _number(path, row[j], f"row {i + 1} (line {lines[i]}), column {name!r}")
        columns[name] = col
    table = CsvTable(path, columns, lines)
    check_times(table, "t")
    return table


def check_times(table: CsvTable, name: str) -> None:
    t = table.columns[name]
    for i in range(len(t)):
        if t[i] < 0.0 or (i > 0 and not t[i] > t[i - 1]):
            bound = "a time >= 0 s" if i == 0 else f"a time greater than the previous row's {t[i - 1]:g} s"
            raise TipqpError(table.file, table.where(i, name), bound, float(t[i]))


def _check_header(path: Path, header: list[str], required: list[str], allowed: list[str] | None) -> None:
    seen: set[str] = set()
    for j, name in enumerate(header):
        if name in seen:
            raise TipqpError(path, f"header, column {j + 1}", "each column name once", repr(name))
        seen.add(name)
        if allowed is not None and name not in allowed:
            raise TipqpError(path, f"header, column {j + 1}", "one of " + ", ".join(map(repr, allowed)), repr(name))
    for name in required:
        if name not in seen:
            raise TipqpError(path, "header", f"a column {name!r} (columns: {', '.join(required)})", ", ".join(header))


def _number(path: Path, cell: str, where: str) -> float:
    try:
        v = float(cell)
    except ValueError:
        raise TipqpError(path, where, "a number", repr(cell)) from None
    if not math.isfinite(v):
        raise TipqpError(path, where, "a finite number", cell)
    return v
