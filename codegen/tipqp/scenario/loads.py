"""The scenario's [load] table: one force law per load frame of the configuration (N along gravity),
sampled at the control steps' start times into the (n, nload) table the planners read."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import TipqpError
from ..model.fields import Table
from .csv_table import read_csv, resolve_csv

# The keys each law reads; a key of another law is named as such (not as a typo).
LAW_KEYS = {
    "none": (),
    "constant": ("value",),
    "step": ("time", "value", "initial"),
    "ramp": ("rate", "initial"),
    "table": ("times", "values", "csv", "column"),
}
# A step time that is a multiple of dt up to rounding still switches on that step.
STEP_TIME_SLACK = 1e-9


@dataclass(frozen=True)
class LoadLaw:
    law: str
    value: float = 0.0
    initial: float = 0.0
    time: float = 0.0
    rate: float = 0.0
    times: np.ndarray | None = None
    values: np.ndarray | None = None

    def sample(self, t: np.ndarray, dt: float) -> np.ndarray:
        if self.law == "none":
            return np.zeros_like(t)
        if self.law == "constant":
            return np.full_like(t, self.value)
        if self.law == "step":
            return np.where(t >= self.time - STEP_TIME_SLACK * dt, self.value, self.initial)
        if self.law == "ramp":
            r = self.rate * t
            return r + self.initial if self.initial != 0.0 else r
        assert self.times is not None and self.values is not None  # read_law fills both for "table"
        # linear between the samples, the first value before them, the last after
        return np.interp(t, self.times, self.values)


def read_load_laws(ld: Table, frames: list[str], path: Path) -> list[LoadLaw]:
    """`[load]` holds one law for every frame, `[load.frame.<name>]` a law for that frame; a frame
    with no table of its own takes the `[load]` law (none when per-frame tables are given alone)."""
    own: dict[str, LoadLaw] = {}
    if ld.has("frame"):
        ft = ld.table("frame")
        for name in ft.data:
            if name not in frames:
                known = ", ".join(frames) or "none (the configuration has no [[load]])"
                raise TipqpError(
                    path, f"{ft.prefix}.{name}", f"a load frame of the configuration ({known})", repr(name)
                )
            own[name] = read_law(ft.table(name), path, required=True)
        ft.finish()
    common = read_law(ld, path, required=not own)
    ld.finish()
    return [own.get(f, common) for f in frames]


def read_law(t: Table, path: Path, required: bool) -> LoadLaw:
    law = t.string("law", "none" if not required else ..., choices=list(LAW_KEYS))
    for other, keys in LAW_KEYS.items():
        for k in keys:
            if other != law and k not in LAW_KEYS[law] and t.has(k):
                raise TipqpError(
                    path,
                    f"{t.prefix}.{k}" if t.prefix else k,
                    f"only the keys of law {law!r} ({', '.join(LAW_KEYS[law]) or 'no others'})",
                    f"{k!r}, a key of law {other!r}",
                )
    if law == "none":
        return LoadLaw("none")
    if law == "constant":
        return LoadLaw("constant", value=t.number("value"))
    if law == "step":
        return LoadLaw("step", time=t.number("time", lo=0.0), value=t.number("value"), initial=t.number("initial", 0.0))
    if law == "ramp":
        return LoadLaw("ramp", rate=t.number("rate", 0.0), initial=t.number("initial", 0.0))
    return _read_table(t, path)


def _read_table(t: Table, path: Path) -> LoadLaw:
    inline = t.has("times") or t.has("values")
    if inline == t.has("csv"):
        raise TipqpError(
            path, t.prefix, "either `times` and `values` or `csv` for law 'table'", "both" if inline else "neither"
        )
    if inline:
        times = np.array(t.vector("times", None, lo=0.0))
        values = np.array(t.vector("values", len(times)))
        if len(times) == 0:
            raise TipqpError(path, f"{t.prefix}.times", "at least one time", "an empty array")
        for i in range(1, len(times)):
            if not times[i] > times[i - 1]:
                raise TipqpError(
                    path, f"{t.prefix}.times[{i}]", f"a time greater than times[{i - 1}] = {times[i - 1]:g} s", times[i]
                )
        return LoadLaw("table", times=times, values=values)
    csv_path = resolve_csv(path, f"{t.prefix}.csv", t.string("csv"))
    column = t.string("column", "value")
    table = read_csv(csv_path, required=["t", column])
    return LoadLaw("table", times=table.columns["t"], values=table.columns[column])


def load_table(laws: list[LoadLaw], t: np.ndarray, dt: float) -> np.ndarray:
    """(len(t), nload): the force magnitude of each load frame at each step's start time."""
    if all(law.law == "none" for law in laws):
        return np.zeros((len(t), len(laws)))
    return np.stack([law.sample(t, dt) for law in laws], axis=1).reshape(len(t), len(laws))
