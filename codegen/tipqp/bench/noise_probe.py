"""The machine's own timing tail (runtime/bench/noise_probe.c): a fixed arithmetic loop calibrated
to a step's median, timed as often as the step was. A step whose wall p99 / median matches the
loop's owes its tail to the machine (timer interrupts, the hypervisor), not to its own work; the
instruction counts (callgrind) are the load-free measure of the step itself."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from ..errors import TipqpError


def machine_tail(exe: Path, target_us: float, n: int = 10000) -> dict:
    """Median, p99 and max (us) of n runs of the loop calibrated to a median of target_us."""
    out = subprocess.run([str(exe), repr(float(target_us)), str(int(n))], check=True, capture_output=True, text=True)
    try:
        r = json.loads(out.stdout)
    except json.JSONDecodeError as e:
        raise TipqpError(exe, expected="one JSON object on stdout", found=out.stdout[:200]) from e
    r["p99_over_median"] = r["p99_us"] / r["median_us"]
    return r


def note(tail: dict | None) -> str:
    """The sentence a p99 goal's note gets, '' without a measurement."""
    if not tail:
        return ""
    return (
        f"; a fixed arithmetic loop of the same median ({tail['median_us']:.1f} us, no memory traffic, "
        f"{tail['n']} runs right after) has p99 / median {tail['p99_over_median']:.2f} on this machine"
    )
