"""What the numbers were measured on: CPU, cores, compiler, library versions."""

from __future__ import annotations

import importlib.metadata
import os
import platform
import subprocess


def _cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _version(cmd: list[str]) -> str:
    try:
        return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()[0].strip()
    except (OSError, subprocess.CalledProcessError, IndexError):
        return "unavailable"


def machine() -> dict:
    pkgs = {}
    for d in ("casadi", "pin", "osqp", "daqp", "proxsuite", "numpy"):
        try:
            pkgs[d] = importlib.metadata.version(d)
        except importlib.metadata.PackageNotFoundError:
            pkgs[d] = "not installed"
    return {
        "cpu": _cpu_model(),
        "logical_cores": os.cpu_count(),
        "os": platform.platform(),
        "python": platform.python_version(),
        "gcc": _version(["gcc", "--version"]),
        "cmake": _version(["cmake", "--version"]),
        "packages": pkgs,
        "flags": {
            "generated_and_runtime_c": "-std=c99 -O2 -Wall -Wextra -Werror (OSQP: -O2)",
            "pinocchio_bench_cpp": "-std=c++17 -O2 -DNDEBUG",
        },
    }
