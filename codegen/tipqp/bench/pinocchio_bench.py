"""Pinocchio's C++ double-precision algorithms on the same URDF (pinocchio/pin_bench.cpp),
compiled against the pin wheel like codegen/exporter/, once, cached by a stamp of its sources
and the wheel version (about 1.5 min of compilation)."""

from __future__ import annotations

import fcntl
import hashlib
import importlib.metadata
import json
import subprocess
import sys
from pathlib import Path

from ..build import run_tool
from ..symbolic.exporter import wheel_dirs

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
    build.mkdir(parents=True, exist_ok=True)
    prefix, _ = wheel_dirs()
    want, stamp, binary = _stamp(prefix), build / "stamp", build / BINARY
    with open(build / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if binary.is_file() and stamp.is_file() and stamp.read_text().strip() == want:
            return binary
        print(f"tipqp bench: compiling the Pinocchio C++ reference bench into {build} (once, ~1.5 min)",
              file=sys.stderr, flush=True)
        stamp.unlink(missing_ok=True)
        run_tool(["cmake", "-S", str(SOURCE_DIR), "-B", str(build), f"-DCMAKE_PREFIX_PATH={prefix}"],
             "cmake configure (Pinocchio bench)", SOURCE_DIR)
        run_tool(["cmake", "--build", str(build)], "compiling the Pinocchio bench", SOURCE_DIR)
        stamp.write_text(want + "\n")
    return binary


def run_pin_bench(binary: Path, urdf: Path, frames: list[str], samples: int) -> dict:
    proc = subprocess.run([str(binary), str(urdf), str(samples), ",".join(frames)], check=True,
                          capture_output=True, text=True)
    return json.loads(proc.stdout)
