"""Typed reads of TOML tables that turn every mistake into a TipqpError naming file and field."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from ..errors import TipqpError


def load_toml(path: Path) -> dict:
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise TipqpError(path, None, "a readable TOML file", exc.strerror or str(exc)) from None
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise TipqpError(path, None, "valid TOML", str(exc)) from None


class Table:
    """A view on one TOML table that remembers where it came from and which keys were read."""

    def __init__(self, data: dict, file: Path, prefix: str = ""):
        if not isinstance(data, dict):
            raise TipqpError(file, prefix or None, "a table", type(data).__name__)
        self.data = data
        self.file = file
        self.prefix = prefix
        self._used: set[str] = set()

    def _name(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default=...):
        if key not in self.data:
            if default is ...:
                raise TipqpError(self.file, self._name(key), "this key to be present", "nothing")
            return default
        self._used.add(key)
        return self.data[key]

    def table(self, key: str, default=...) -> Table:
        value = self.raw(key) if default is ... else self.raw(key, {})
        return Table(value, self.file, self._name(key))

    def tables(self, key: str) -> list[Table]:
        value = self.raw(key)
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise TipqpError(self.file, self._name(key), "an array of tables", value)
        return [Table(v, self.file, f"{self._name(key)}[{i}]") for i, v in enumerate(value)]

    def string(self, key: str, default=..., choices=None) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise TipqpError(self.file, self._name(key), "a string", value)
        if choices is not None and value not in choices:
            raise TipqpError(self.file, self._name(key), "one of " + ", ".join(map(repr, choices)), value)
        return value

    def boolean(self, key: str, default=...) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise TipqpError(self.file, self._name(key), "true or false", value)
        return value

    def number(self, key: str, default=..., *, lo=None, hi=None, lo_open=False, hi_open=False) -> float:
        value = self.raw(key, default)
        return check_number(value, self.file, self._name(key), lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open)

    def integer(self, key: str, default=..., *, lo=None, hi=None) -> int:
        value = self.raw(key, default)
        if (
            isinstance(value, bool)
            or not isinstance(value, int)
            or (lo is not None and value < lo)
            or (hi is not None and value > hi)
        ):
            bounds = [f">= {lo}"] * (lo is not None) + [f"<= {hi}"] * (hi is not None)
            raise TipqpError(
                self.file, self._name(key), " ".join(["an integer"] + [" and ".join(bounds)] * bool(bounds)), value
            )
        return value

    def vector(self, key: str, length: int | None = None, default=..., **bounds) -> list[float]:
        value = self.raw(key, default)
        name = self._name(key)
        if not isinstance(value, list):
            raise TipqpError(self.file, name, "an array of numbers", value)
        if length is not None and len(value) != length:
            raise TipqpError(self.file, name, f"{length} numbers", f"{len(value)} numbers")
        return [check_number(v, self.file, f"{name}[{i}]", **bounds) for i, v in enumerate(value)]

    def strings(self, key: str, default=...) -> list[str]:
        value = self.raw(key, default)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise TipqpError(self.file, self._name(key), "an array of strings", value)
        return value

    def finish(self) -> None:
        """Unknown keys are mistakes (a typo would otherwise be silently ignored)."""
        unknown = sorted(set(self.data) - self._used)
        if unknown:
            raise TipqpError(self.file, self._name(unknown[0]), "a known key", "an unknown key")


def describe(value) -> str:
    """A found value with its TOML type, so the string "0.025" does not read as the number 0.025."""
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, (list, dict)):
        return f"{'an array' if isinstance(value, list) else 'a table'} {value!r}"
    return repr(value)


def check_number(value, file, name, *, lo=None, hi=None, lo_open=False, hi_open=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TipqpError(file, name, "a number", describe(value))
    value = float(value)
    if not math.isfinite(value):
        raise TipqpError(file, name, "a finite number", value)
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise TipqpError(file, name, f"a number {'>' if lo_open else '>='} {lo}", value)
    if hi is not None and (value > hi or (hi_open and value == hi)):
        raise TipqpError(file, name, f"a number {'<' if hi_open else '<='} {hi}", value)
    return value
