"""Pinocchio's C++ double-precision algorithms on the same URDF (pinocchio/pin_bench.cpp),
compiled against the pin wheel like codegen/exporter/, once, cached by a stamp of its sources
and the wheel version (about 1.5 min of compilation)."""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import subprocess
from pathlib import Path

from ..cmake_build import cmake_build, wheel_cmake_dirs

SOURCE_DIR = Path(__file__).resolve().parent / "pinocchio"
BINARY = "tipqp_pin_bench"


def _stamp(prefix: Path) -> str:
    h = hashlib.sha256()
    for name in ("CMakeLists.txt", "pin_bench.cpp"):
        h.update((SOURCE_DIR / name).read_bytes() + b"\0")
    h.update(f"pin={importlib.metadata.version('pin')}\0{prefix}".encode())
    return h.hexdigest()


def pin_bench_binary(build: Path) -> Path:
    build = Path(build)
    prefix, _ = wheel_cmake_dirs()
    binary = build / BINARY
    cmake_build(
        SOURCE_DIR,
        build,
        [f"-DCMAKE_PREFIX_PATH={prefix}"],
        what="the Pinocchio bench",
        where=SOURCE_DIR,
        stamp=_stamp(prefix),
        product=binary,
        announce=f"tipqp bench: compiling the Pinocchio C++ reference bench into {build} (once, ~1.5 min)",
    )
    return binary


def run_pin_bench(binary: Path, urdf: Path, frames: list[str], samples: int) -> dict:
    proc = subprocess.run(
        [str(binary), str(urdf), str(samples), ",".join(frames)], check=True, capture_output=True, text=True
    )
    return json.loads(proc.stdout)
